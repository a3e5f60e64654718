//! Proximal Policy Optimisation (Schulman et al. 2017), in CleanRL's shape:
//! collect `rollout_steps` with the current stochastic policy, estimate
//! advantages with GAE, then run `epochs` passes of shuffled minibatches of
//! the clipped surrogate (actor, with an entropy bonus) and the squared
//! error to the returns (critic). Actor and critic are separate MLPs with
//! their own Adam, as Table 5 gives each a learning rate.

use super::hyper::PpoHyper;
use super::nets::{QNet, QNetSpec, adam, learner_setup, sample_index, tensor2, to_vec};
use super::offpolicy::{Budget, EpisodeRecord, Progress, Snapshot};
use super::task::{Task, normaliser, training_seed};
use super::value::softmax;
use crate::policy::export::PolicyGraph;
use burn::module::Module;
use burn::optim::{GradientsParams, ModuleOptimizer};
use burn::tensor::activation::log_softmax;
use burn::tensor::{Device, Int, Tensor, TensorData};
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use std::sync::atomic::{AtomicBool, Ordering};

/// What the current policy did for `rollout_steps` steps.
#[derive(Default)]
struct Rollout {
    obs: Vec<f32>,
    actions: Vec<usize>,
    log_probs: Vec<f32>,
    /// With `gamma * V(s')` added where a time limit cut the episode, so a
    /// truncation is not mistaken for a death.
    rewards: Vec<f32>,
    values: Vec<f32>,
    /// The episode ended after this step (either way).
    ends: Vec<bool>,
}

impl Rollout {
    fn len(&self) -> usize {
        self.actions.len()
    }

    fn clear(&mut self) {
        *self = Rollout::default();
    }

    /// GAE(lambda) advantages and the critic's targets (advantage + value).
    fn advantages(&self, last_value: f32, gamma: f32, lambda: f32) -> (Vec<f32>, Vec<f32>) {
        let n = self.len();
        let mut adv = vec![0.0f32; n];
        let mut running = 0.0f32;
        for t in (0..n).rev() {
            let (next_value, live) = if self.ends[t] {
                (0.0, 0.0)
            } else if t + 1 < n {
                (self.values[t + 1], 1.0)
            } else {
                (last_value, 1.0)
            };
            let delta = self.rewards[t] + gamma * next_value * live - self.values[t];
            running = delta + gamma * lambda * live * running;
            adv[t] = running;
        }
        let returns = adv.iter().zip(&self.values).map(|(a, v)| a + v).collect();
        (adv, returns)
    }
}

pub struct PpoLearner {
    hp: PpoHyper,
    train_dev: Device,
    dev: Device,
    /// Logits per action.
    actor: QNet,
    /// One output: the state's value.
    critic: QNet,
    actor_optim: ModuleOptimizer,
    critic_optim: ModuleOptimizer,
    /// Gradient-free copies, refreshed after every update.
    actor_eval: QNet,
    critic_eval: QNet,
    rng: ChaCha8Rng,
    updates: u64,
    inputs: usize,
}

impl PpoLearner {
    pub fn new(hp: &PpoHyper, inputs: usize, actions: usize, seed: u64) -> Self {
        let (dev, train_dev, mut rng) = learner_setup(seed);
        let spec = |actions| QNetSpec {
            inputs,
            hidden: hp.hidden.clone(),
            actions,
            atoms: 1,
            dueling: false,
            noisy: None,
        };
        let actor = QNet::new(&spec(actions), &mut rng, &train_dev);
        let critic = QNet::new(&spec(1), &mut rng, &train_dev);
        PpoLearner {
            actor_eval: actor.valid(),
            critic_eval: critic.valid(),
            actor,
            critic,
            actor_optim: adam(hp.adam_eps, Some(hp.max_grad_norm)),
            critic_optim: adam(hp.adam_eps, Some(hp.max_grad_norm)),
            rng,
            updates: 0,
            inputs,
            hp: hp.clone(),
            train_dev,
            dev,
        }
    }

    /// Gradient steps taken (minibatches).
    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// The actor, whose logits are the exported `action_values`.
    pub fn network(&self) -> &QNet {
        &self.actor_eval
    }

    /// Action logits `[n, actions]` of normalised observations.
    pub fn logits(&self, obs: &[f32]) -> Vec<f32> {
        let n = obs.len() / self.inputs;
        to_vec(
            self.actor_eval
                .forward(tensor2(obs, n, self.inputs, &self.dev), None),
        )
    }

    fn value(&self, obs: &[f32]) -> f32 {
        to_vec(
            self.critic_eval
                .forward(tensor2(obs, 1, self.inputs, &self.dev), None),
        )[0]
    }

    /// Samples an action from the policy; returns it with its log-probability.
    fn sample(&mut self, obs: &[f32]) -> (usize, f32) {
        let p = softmax(&self.logits(obs));
        let action = sample_index(&p, &mut self.rng);
        (action, p[action].max(f32::MIN_POSITIVE).ln())
    }

    /// `epochs` passes of minibatches over one rollout; the mean actor loss.
    fn update(&mut self, rollout: &Rollout, last_value: f32) -> f32 {
        let hp = &self.hp;
        let (adv, returns) = rollout.advantages(last_value, hp.gamma as f32, hp.gae_lambda as f32);
        let n = rollout.len();
        let mut order: Vec<usize> = (0..n).collect();
        let (mut loss_sum, mut count) = (0.0f32, 0u32);
        for _ in 0..hp.epochs {
            order.shuffle(&mut self.rng);
            for mb in order.chunks(hp.minibatch_size) {
                let m = mb.len();
                let pick = |v: &[f32]| mb.iter().map(|&i| v[i]).collect::<Vec<f32>>();
                let obs: Vec<f32> = mb
                    .iter()
                    .flat_map(|&i| &rollout.obs[i * self.inputs..(i + 1) * self.inputs])
                    .copied()
                    .collect();
                let mut mb_adv = pick(&adv);
                if hp.normalize_advantages && m > 1 {
                    let mean = mb_adv.iter().sum::<f32>() / m as f32;
                    let var =
                        mb_adv.iter().map(|a| (a - mean).powi(2)).sum::<f32>() / (m - 1) as f32;
                    let sd = var.sqrt() + 1e-8;
                    mb_adv.iter_mut().for_each(|a| *a = (*a - mean) / sd);
                }
                let tensor1 =
                    |v: Vec<f32>| Tensor::<1>::from_data(TensorData::new(v, [m]), &self.train_dev);
                let x = tensor2(&obs, m, self.inputs, &self.train_dev);

                // Actor: the clipped surrogate, minus the entropy bonus.
                let actions = self.actor.actions();
                let log_p =
                    log_softmax(self.actor.forward(x.clone(), None).reshape([m, actions]), 1);
                let index: Vec<i64> = mb.iter().map(|&i| rollout.actions[i] as i64).collect();
                let index =
                    Tensor::<2, Int>::from_data(TensorData::new(index, [m, 1]), &self.train_dev);
                let new_log_p = log_p.clone().gather(1, index).reshape([m]);
                let ratio = (new_log_p - tensor1(pick(&rollout.log_probs))).exp();
                let a = tensor1(mb_adv);
                let clipped = ratio.clone().clamp(1.0 - hp.clip, 1.0 + hp.clip) * a.clone();
                let surrogate = (ratio * a).min_pair(clipped).mean();
                let entropy = (log_p.clone().exp() * log_p).sum_dim(1).mean().neg();
                let actor_loss = surrogate.neg() - entropy.mul_scalar(hp.entropy_coef);
                loss_sum += to_vec(actor_loss.clone().detach())[0];
                count += 1;
                let grads = GradientsParams::from_grads(actor_loss.backward(), &self.actor);
                self.actor = self
                    .actor_optim
                    .step(hp.learning_rate, self.actor.clone(), grads);

                // Critic: half the squared error to the GAE returns.
                let v = self.critic.forward(x, None).reshape([m]);
                let err = v - tensor1(pick(&returns));
                let critic_loss = err.clone().mul(err).mean().mul_scalar(0.5);
                let grads = GradientsParams::from_grads(critic_loss.backward(), &self.critic);
                self.critic =
                    self.critic_optim
                        .step(hp.critic_learning_rate, self.critic.clone(), grads);
                self.updates += 1;
            }
        }
        self.actor_eval = self.actor.valid();
        self.critic_eval = self.critic.valid();
        loss_sum / count.max(1) as f32
    }
}

impl Snapshot for PpoLearner {
    fn graph(&self, shift: &[f32], scale: &[f32]) -> PolicyGraph {
        self.network().to_graph(shift, scale, None)
    }

    fn updates(&self) -> u64 {
        PpoLearner::updates(self)
    }
}

/// Trains until the budget is spent or `stop` is raised; the episode under
/// way then, and its unfinished rollout, are dropped.
pub fn train_ppo(
    task: &mut dyn Task,
    hp: &PpoHyper,
    seed: u64,
    budget: Budget,
    stop: &AtomicBool,
    mut on_episode: impl FnMut(&EpisodeRecord, &dyn Snapshot),
) -> PpoLearner {
    let normalise = normaliser(task);
    let mut learner = PpoLearner::new(hp, task.obs_dim(), task.n_actions(), seed);
    let mut progress = Progress::start();
    let mut rollout = Rollout::default();
    let gamma = hp.gamma as f32;
    let mut obs = normalise(&task.reset(Some(training_seed(seed))));
    'training: loop {
        rollout.clear();
        while rollout.len() < hp.rollout_steps {
            if progress.spent(budget) || stop.load(Ordering::Relaxed) {
                break 'training;
            }
            let (action, log_prob) = learner.sample(&obs);
            let value = learner.value(&obs);
            let s = task.step(action);
            let next = normalise(&s.obs);
            progress.step(s.reward);
            let bootstrap = if s.truncated && !s.terminated {
                gamma * learner.value(&next)
            } else {
                0.0
            };
            rollout.obs.extend_from_slice(&obs);
            rollout.actions.push(action);
            rollout.log_probs.push(log_prob);
            rollout.rewards.push(s.reward as f32 + bootstrap);
            rollout.values.push(value);
            rollout.ends.push(s.terminated || s.truncated);
            obs = next;
            if s.terminated || s.truncated {
                on_episode(&progress.end_episode(s.metrics), &learner);
                obs = normalise(&task.reset(None));
            }
        }
        let last_value = learner.value(&obs);
        let loss = learner.update(&rollout, last_value);
        progress.loss(loss);
    }
    learner
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gae_by_hand() {
        // Three steps, the episode ends after the second: no bootstrap there.
        let r = Rollout {
            obs: vec![],
            actions: vec![0, 0, 0],
            log_probs: vec![0.0; 3],
            rewards: vec![1.0, 2.0, 3.0],
            values: vec![0.5, 0.25, 1.0],
            ends: vec![false, true, false],
        };
        let (g, l) = (0.9f32, 0.8f32);
        let (adv, ret) = r.advantages(2.0, g, l);
        let d2 = 3.0 + g * 2.0 - 1.0;
        let d1 = 2.0 - 0.25;
        let d0 = 1.0 + g * 0.25 - 0.5;
        let want = [d0 + g * l * d1, d1, d2];
        for (a, w) in adv.iter().zip(want) {
            assert!((a - w).abs() < 1e-6, "{adv:?} vs {want:?}");
        }
        assert!((ret[1] - (d1 + 0.25)).abs() < 1e-6);
    }
}
