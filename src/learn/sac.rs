//! Soft Actor-Critic for discrete actions (Christodoulou 2019), in
//! CleanRL's shape. With a finite action set every expectation over the
//! policy is an exact sum, not a sample:
//! - critics: twin Q-nets regress `r + gamma (1 - done) V'(s')`, where
//!   `V'(s') = sum_a pi(a|s') (min Q'(s', a) - alpha log pi(a|s'))` on the
//!   Polyak-averaged target critics;
//! - actor: minimises `sum_a pi(a|s) (alpha log pi(a|s) - min Q(s, a))`;
//! - temperature: `log alpha` is learned so that the policy's entropy stays
//!   near a positive target, a fraction of the largest entropy log |A|.
//!
//! Replay and the training loop are the value-based learners' (offpolicy.rs).

use super::hyper::SacHyper;
use super::nets::{QNet, QNetSpec, adam, learner_setup, sample_index, tensor2, to_vec};
use super::offpolicy::{Budget, EpisodeRecord, OffPolicy, ReplayLoop, Snapshot, train_off_policy};
use super::replay::Batch;
use super::task::Task;
use super::value::{UpdateStats, softmax};
use crate::policy::export::PolicyGraph;
use burn::module::{Module, Param};
use burn::optim::{GradientsParams, ModuleOptimizer};
use burn::tensor::activation::log_softmax;
use burn::tensor::{Device, Int, Tensor, TensorData};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use std::sync::atomic::AtomicBool;

/// The two critics, trained together by one optimiser.
#[derive(Module, Debug)]
pub struct Critics {
    pub q1: QNet,
    pub q2: QNet,
}

impl Critics {
    /// `min(Q1, Q2)`, `[n, actions]`, on the host.
    fn min_q(&self, x: Tensor<2>) -> Vec<f32> {
        let q1 = to_vec(self.q1.forward(x.clone(), None));
        let q2 = to_vec(self.q2.forward(x, None));
        q1.into_iter().zip(q2).map(|(a, b)| a.min(b)).collect()
    }

    fn soft_update(self, online: &Critics, tau: f32) -> Critics {
        Critics {
            q1: self.q1.soft_update(&online.q1, tau),
            q2: self.q2.soft_update(&online.q2, tau),
        }
    }
}

/// The learned temperature, as `log alpha` (always positive alpha).
#[derive(Module, Debug)]
pub struct Temperature {
    pub log_alpha: Param<Tensor<1>>,
}

pub struct SacLearner {
    hp: SacHyper,
    train_dev: Device,
    dev: Device,
    actor: QNet,
    critics: Critics,
    temperature: Temperature,
    actor_optim: ModuleOptimizer,
    critic_optim: ModuleOptimizer,
    alpha_optim: ModuleOptimizer,
    /// Gradient-free copies: the acting actor, the critics the actor's loss
    /// reads, and the Polyak-averaged targets.
    actor_eval: QNet,
    critics_eval: Critics,
    target: Critics,
    target_entropy: f32,
    rng: ChaCha8Rng,
    updates: u64,
    inputs: usize,
    actions: usize,
}

impl SacLearner {
    pub fn new(hp: &SacHyper, inputs: usize, actions: usize, seed: u64) -> Self {
        let (dev, train_dev, mut rng) = learner_setup(seed);
        let spec = QNetSpec {
            inputs,
            hidden: hp.hidden.clone(),
            actions,
            atoms: 1,
            dueling: false,
            noisy: None,
        };
        let actor = QNet::new(&spec, &mut rng, &train_dev);
        let critics = Critics {
            q1: QNet::new(&spec, &mut rng, &train_dev),
            q2: QNet::new(&spec, &mut rng, &train_dev),
        };
        let temperature = Temperature {
            log_alpha: Param::from_data(
                TensorData::new(vec![hp.initial_alpha.ln() as f32], [1]),
                &train_dev,
            ),
        };
        let clip = Some(hp.max_grad_norm);
        SacLearner {
            actor_eval: actor.valid(),
            critics_eval: critics.valid(),
            target: critics.valid(),
            actor,
            critics,
            temperature,
            actor_optim: adam(hp.adam_eps, clip),
            critic_optim: adam(hp.adam_eps, clip),
            alpha_optim: adam(hp.adam_eps, None),
            target_entropy: (hp.target_entropy_fraction * (actions as f64).ln()) as f32,
            rng,
            updates: 0,
            inputs,
            actions,
            hp: hp.clone(),
            train_dev,
            dev,
        }
    }

    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// The actor, whose logits are the exported `action_values`.
    pub fn network(&self) -> &QNet {
        &self.actor_eval
    }

    pub fn alpha(&self) -> f32 {
        to_vec(self.temperature.log_alpha.val())[0].exp()
    }

    /// Action logits `[n, actions]` of normalised observations.
    pub fn logits(&self, obs: &[f32]) -> Vec<f32> {
        let n = obs.len() / self.inputs;
        to_vec(
            self.actor_eval
                .forward(tensor2(obs, n, self.inputs, &self.dev), None),
        )
    }

    /// `pi(.|s)` and `log pi(.|s)` rows `[n, actions]`, on the host.
    fn policy(&self, x: Tensor<2>) -> (Vec<f32>, Vec<f32>) {
        let n = x.dims()[0];
        let log_p = to_vec(log_softmax(
            self.actor_eval.forward(x, None).reshape([n, self.actions]),
            1,
        ));
        (log_p.iter().map(|l| l.exp()).collect(), log_p)
    }

    fn update(&mut self, batch: &Batch) -> UpdateStats {
        let (b, na) = (batch.len(), self.actions);
        let alpha = self.alpha();

        // 1. Critic targets, exact expectation over the next policy.
        let next = tensor2(&batch.next_obs, b, self.inputs, &self.dev);
        let (p_next, logp_next) = self.policy(next.clone());
        let q_next = self.target.min_q(next);
        let target: Vec<f32> = (0..b)
            .map(|i| {
                let row = i * na..(i + 1) * na;
                let v: f32 = row
                    .map(|k| p_next[k] * (q_next[k] - alpha * logp_next[k]))
                    .sum();
                batch.rewards[i] + batch.discounts[i] * v
            })
            .collect();

        // 2. Both critics on the taken actions.
        let x = tensor2(&batch.obs, b, self.inputs, &self.train_dev);
        let index: Vec<i64> = batch.actions.iter().map(|&a| a as i64).collect();
        let index = Tensor::<2, Int>::from_data(TensorData::new(index, [b, 1]), &self.train_dev);
        let y = Tensor::<1>::from_data(TensorData::new(target.clone(), [b]), &self.train_dev);
        let td = |q: &QNet| {
            let chosen = q
                .forward(x.clone(), None)
                .reshape([b, na])
                .gather(1, index.clone())
                .reshape([b]);
            chosen - y.clone()
        };
        let (e1, e2) = (td(&self.critics.q1), td(&self.critics.q2));
        let errors = to_vec(e1.clone().abs().detach());
        let critic_loss = (e1.clone().mul(e1) + e2.clone().mul(e2))
            .mean()
            .mul_scalar(0.5);
        let loss_value = to_vec(critic_loss.clone().detach())[0];
        let grads = GradientsParams::from_grads(critic_loss.backward(), &self.critics);
        self.critics =
            self.critic_optim
                .step(self.hp.critic_learning_rate, self.critics.clone(), grads);
        self.critics_eval = self.critics.valid();

        // 3. The actor against the updated critics (constants here).
        let q = Tensor::<2>::from_data(
            TensorData::new(
                self.critics_eval
                    .min_q(tensor2(&batch.obs, b, self.inputs, &self.dev)),
                [b, na],
            ),
            &self.train_dev,
        );
        let log_p = log_softmax(self.actor.forward(x, None).reshape([b, na]), 1);
        let p = log_p.clone().exp();
        let actor_loss = (p * (log_p.mul_scalar(alpha) - q)).sum_dim(1).mean();
        let grads = GradientsParams::from_grads(actor_loss.backward(), &self.actor);
        self.actor = self
            .actor_optim
            .step(self.hp.learning_rate, self.actor.clone(), grads);
        self.actor_eval = self.actor.valid();

        // 4. The temperature: raise alpha while the entropy is below target.
        let (p_now, logp_now) = self.policy(tensor2(&batch.obs, b, self.inputs, &self.dev));
        let entropy = -p_now.iter().zip(&logp_now).map(|(p, l)| p * l).sum::<f32>() / b as f32;
        let alpha_loss = self
            .temperature
            .log_alpha
            .val()
            .mul_scalar(entropy - self.target_entropy)
            .sum();
        let grads = GradientsParams::from_grads(alpha_loss.backward(), &self.temperature);
        self.temperature =
            self.alpha_optim
                .step(self.hp.alpha_learning_rate, self.temperature.clone(), grads);

        // 5. Targets follow the critics.
        let target = std::mem::replace(&mut self.target, self.critics_eval.clone());
        self.target = target.soft_update(&self.critics_eval, self.hp.tau as f32);
        self.updates += 1;
        UpdateStats {
            loss: loss_value,
            errors,
        }
    }
}

impl OffPolicy for SacLearner {
    /// Uniformly random before learning starts, then a sample of the policy.
    fn explore(&mut self, obs: &[f32], env_steps: u64, _running: Option<usize>) -> usize {
        if env_steps < self.hp.learning_starts {
            return self.rng.random_range(0..self.actions);
        }
        sample_index(&softmax(&self.logits(obs)), &mut self.rng)
    }

    fn learn(&mut self, batch: &Batch) -> UpdateStats {
        self.update(batch)
    }
}

impl SacHyper {
    pub fn replay_loop(&self) -> ReplayLoop {
        ReplayLoop {
            memory: self.memory,
            batch_size: self.batch_size,
            n_step: 1,
            gamma: self.gamma,
            learning_starts: self.learning_starts,
            train_every: self.train_every,
            prioritized: None,
            // Discrete SAC here reproduces the comparison; commitment is
            // the value learners'.
            switch_cost: 0.0,
        }
    }
}

impl Snapshot for SacLearner {
    fn graph(&self, shift: &[f32], scale: &[f32]) -> PolicyGraph {
        self.network().to_graph(shift, scale, None)
    }

    fn updates(&self) -> u64 {
        SacLearner::updates(self)
    }
}

pub fn train_sac(
    task: &mut dyn Task,
    hp: &SacHyper,
    seed: u64,
    budget: Budget,
    stop: &AtomicBool,
    on_episode: impl FnMut(&EpisodeRecord, &dyn Snapshot),
) -> SacLearner {
    let mut learner = SacLearner::new(hp, task.obs_dim(), task.n_actions(), seed);
    train_off_policy(
        task,
        &hp.replay_loop(),
        &mut learner,
        seed,
        budget,
        stop,
        on_episode,
    );
    learner
}
