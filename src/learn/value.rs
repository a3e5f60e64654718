//! The value-based learners: DQN (Mnih et al. 2015), Double DQN (van Hasselt
//! et al. 2016), Dueling DQN (Wang et al. 2016), C51 (Bellemare et al. 2017)
//! and Rainbow (Hessel et al. 2018).
//!
//! Rainbow *is* DQN with six components switched on, so one learner carries
//! them all and the preset says which are on: double (target action chosen
//! by the online net), dueling (V + A - mean A), distributional (C51's
//! categorical returns and cross-entropy loss), noisy nets (exploration by
//! learned noise), prioritized replay and n-step returns (handled by the
//! replay side, see `replay.rs`). The update reads top to bottom:
//! next-state targets on the host, then the loss on the online net.
//!
//! A switching cost `c` (decision 0033) changes the MDP to one whose state
//! holds the running behaviour `r` and whose reward earns `c` a step for
//! keeping it (or for any action once it ended for a reason of its own):
//! leaving costs `c`, and as a bonus rather than a charge it never makes
//! ending the episode pay. Its values factor as `Q(s, r, a) = Q0(s, a) +
//! c [a = r]`, where `Q0` bootstraps from `max_b Q0(s', b) + c [b = a]`: the
//! net learns `Q0` from the 11 inputs alone, and a decision adds `c` to the
//! running action's value. The inputs and the policy file's contract stay
//! as they are.

use super::distributional::Support;
use super::hyper::{Loss, TargetUpdate, ValueHyper};
use super::nets::{Noise, QNet, QNetSpec, adam, learner_setup, tensor2, to_vec};
use super::replay::Batch;
use crate::policy::greedy as argmax;
use crate::policy::mask::ActionMask;
use burn::module::Module;
use burn::optim::{GradientsParams, ModuleOptimizer};
use burn::tensor::activation::log_softmax;
use burn::tensor::{Device, Int, Tensor, TensorData};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;

/// What one update measured.
#[derive(Clone, Debug, Default)]
pub struct UpdateStats {
    pub loss: f32,
    /// New priorities for the sampled transitions (|TD error| or the
    /// distributional cross-entropy).
    pub errors: Vec<f32>,
}

pub struct ValueLearner {
    hp: ValueHyper,
    /// The device with autodiff, where the online net trains.
    train_dev: Device,
    /// The plain device, for the target and acting copies.
    dev: Device,
    online: QNet,
    target: QNet,
    /// A gradient-free copy of `online`, refreshed after every update.
    actor: QNet,
    /// The running average of `actor` that is the greedy policy, when
    /// `policy_average` asks for one.
    average: Option<QNet>,
    optim: ModuleOptimizer,
    support: Option<Support>,
    /// The online net's current noise (noisy nets only).
    noise: Option<Noise>,
    rng: ChaCha8Rng,
    updates: u64,
    inputs: usize,
    mask: Option<Masking>,
}

/// An action mask over the learner's normalised inputs.
struct Masking {
    mask: ActionMask,
    shift: Vec<f32>,
    scale: Vec<f32>,
}

impl Masking {
    fn allowed(&self, obs: &[f32]) -> Vec<bool> {
        self.mask.allowed(&self.raw(obs))
    }

    fn greedy(&self, obs: &[f32], values: &[f32]) -> usize {
        self.mask.greedy(&self.raw(obs), values)
    }

    /// Back from `(x - shift) * scale` to raw units.
    fn raw(&self, obs: &[f32]) -> Vec<f32> {
        obs.iter()
            .zip(&self.shift)
            .zip(&self.scale)
            .map(|((x, s), k)| x / k + s)
            .collect()
    }
}

impl ValueLearner {
    pub fn new(hp: &ValueHyper, inputs: usize, actions: usize, seed: u64) -> Self {
        let (dev, train_dev, mut rng) = learner_setup(seed);
        let spec = QNetSpec {
            inputs,
            hidden: hp.hidden.clone(),
            actions,
            atoms: hp.distributional.as_ref().map_or(1, |d| d.atoms),
            dueling: hp.dueling,
            noisy: hp.noisy,
        };
        let online = QNet::new(&spec, &mut rng, &train_dev);
        let actor = online.valid();
        let optim = adam(hp.adam_eps, Some(hp.max_grad_norm));
        let noise = online.is_noisy().then(|| online.sample_noise(&mut rng));
        ValueLearner {
            support: hp
                .distributional
                .as_ref()
                .map(|d| Support::new(d.v_min, d.v_max, d.atoms)),
            target: online.valid(),
            average: hp.policy_average.map(|_| online.valid()),
            actor,
            online,
            optim,
            noise,
            rng,
            updates: 0,
            inputs,
            mask: None,
            hp: hp.clone(),
            train_dev,
            dev,
        }
    }

    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// Masks actions from now on: exploration, the greedy action and the
    /// bootstrap target see only those `mask` allows; the inputs are
    /// normalised by `(x - shift) * scale`.
    pub fn set_mask(&mut self, mask: ActionMask, shift: &[f32], scale: &[f32]) {
        self.mask = Some(Masking {
            mask,
            shift: shift.to_vec(),
            scale: scale.to_vec(),
        });
    }

    pub fn mask(&self) -> Option<&ActionMask> {
        self.mask.as_ref().map(|m| &m.mask)
    }

    pub fn hyper(&self) -> &ValueHyper {
        &self.hp
    }

    pub fn support(&self) -> Option<&Support> {
        self.support.as_ref()
    }

    /// The trained network, noise-free (for export and evaluation): the
    /// running average of the online weights if there is one.
    pub fn network(&self) -> &QNet {
        self.average.as_ref().unwrap_or(&self.actor)
    }

    /// Expected action values `[n, actions]` of `obs` (normalised, row-major),
    /// without noise: what an exported policy computes.
    pub fn q_values(&self, obs: &[f32]) -> Vec<f32> {
        let n = obs.len() / self.inputs;
        expected_values(
            self.network(),
            None,
            self.support.as_ref(),
            tensor2(obs, n, self.inputs, &self.dev),
        )
    }

    /// The behaviour policy: epsilon-greedy on the (noisy, with noisy nets)
    /// action values, the `running` one raised by the switching cost.
    pub fn act(&mut self, obs: &[f32], epsilon: f64, running: Option<usize>) -> usize {
        let actions = self.actor.actions();
        if self.rng.random_bool(epsilon.clamp(0.0, 1.0)) {
            let Some(m) = &self.mask else {
                return self.rng.random_range(0..actions);
            };
            let ok = m.allowed(obs);
            let allowed: Vec<usize> = (0..actions).filter(|&a| ok[a]).collect();
            return allowed[self.rng.random_range(0..allowed.len())];
        }
        let x = tensor2(obs, 1, self.inputs, &self.dev);
        let mut values =
            expected_values(&self.actor, self.noise.as_ref(), self.support.as_ref(), x);
        if let Some(r) = running {
            values[r] += self.switch_cost();
        }
        match &self.mask {
            Some(m) => m.greedy(obs, &values),
            None => argmax(&values),
        }
    }

    /// What leaving a running behaviour costs (0 without a switching cost).
    pub fn switch_cost(&self) -> f32 {
        self.hp.switch_cost.unwrap_or(0.0) as f32
    }

    /// One gradient step on a sampled batch.
    pub fn update(&mut self, batch: &Batch) -> UpdateStats {
        let b = batch.len();
        let actions = self.online.actions();
        let atoms = self.online.atoms();
        // Fresh noise for this step, online and target alike.
        let target_noise = self
            .noise
            .as_ref()
            .map(|_| self.target.sample_noise(&mut self.rng));
        if self.noise.is_some() {
            self.noise = Some(self.online.sample_noise(&mut self.rng));
        }

        // 1. The action to bootstrap from: argmax of the online net (double)
        //    or of the target net, on the next states.
        let next = tensor2(&batch.next_obs, b, self.inputs, &self.dev);
        let target_logits = to_vec(self.target.forward(next.clone(), target_noise.as_ref()));
        let target_q = expected_values_from(&target_logits, b, actions, self.support.as_ref());
        let chooser_q = if self.hp.double {
            expected_values(
                &self.actor,
                self.noise.as_ref(),
                self.support.as_ref(),
                next,
            )
        } else {
            target_q.clone()
        };
        // Staying with the behaviour still running at s' saves the cost.
        let cost = self.switch_cost();
        let mut chooser_q = chooser_q;
        for (i, r) in batch.running.iter().enumerate() {
            if let Some(r) = r {
                chooser_q[i * actions + r] += cost;
            }
        }
        let next_actions: Vec<usize> = match &self.mask {
            None => chooser_q.chunks(actions).map(argmax).collect(),
            Some(m) => chooser_q
                .chunks(actions)
                .zip(batch.next_obs.chunks(self.inputs))
                .map(|(q, next)| m.greedy(next, q))
                .collect(),
        };
        // What the bootstrap action earns for commitment, discounted like
        // its value: nothing for leaving the running behaviour.
        let rewards: Vec<f32> = (0..b)
            .map(|i| match batch.running[i] {
                Some(r) if r != next_actions[i] => batch.rewards[i],
                _ => batch.rewards[i] + batch.discounts[i] * cost,
            })
            .collect();

        // 2. The target: r + gamma^n Q'(s', a*), or its projected distribution.
        let target: Vec<f32> = match &self.support {
            None => (0..b)
                .map(|i| rewards[i] + batch.discounts[i] * target_q[i * actions + next_actions[i]])
                .collect(),
            Some(support) => {
                let mut m = vec![0.0; b * atoms];
                for i in 0..b {
                    let row = &target_logits[(i * actions + next_actions[i]) * atoms..][..atoms];
                    let p = softmax(row);
                    support.project(
                        rewards[i],
                        batch.discounts[i],
                        &p,
                        &mut m[i * atoms..(i + 1) * atoms],
                    );
                }
                m
            }
        };

        // 3. The loss on the chosen actions, weighted for prioritized replay.
        let obs = tensor2(&batch.obs, b, self.inputs, &self.train_dev);
        let logits = self.online.forward(obs, self.noise.as_ref());
        let index: Vec<i64> = batch
            .actions
            .iter()
            .flat_map(|&a| std::iter::repeat_n(a as i64, atoms))
            .collect();
        let index =
            Tensor::<3, Int>::from_data(TensorData::new(index, [b, 1, atoms]), &self.train_dev);
        let chosen = logits.gather(1, index).reshape([b, atoms]);
        let weights =
            Tensor::<1>::from_data(TensorData::new(batch.weights.clone(), [b]), &self.train_dev);
        let target = tensor2(&target, b, atoms, &self.train_dev);
        // Per-sample losses, and the new priorities: |TD error| for scalar
        // heads, the cross-entropy for distributional ones.
        let (per_sample, errors): (Tensor<1>, Vec<f32>) = match self.support {
            None => {
                let td = (chosen - target).reshape([b]);
                let abs = td.clone().abs();
                let errors = to_vec(abs.clone().detach());
                let per_sample = match self.hp.loss {
                    Loss::Mse => td.clone().mul(td).mul_scalar(0.5),
                    Loss::Huber => {
                        // Delta 1: 0.5 q^2 + (|td| - q), q = min(|td|, 1).
                        let quad = abs.clone().clamp_max(1.0);
                        let linear = abs - quad.clone();
                        quad.clone().mul(quad).mul_scalar(0.5) + linear
                    }
                };
                (per_sample, errors)
            }
            Some(_) => {
                let ce = (target * log_softmax(chosen, 1))
                    .sum_dim(1)
                    .reshape([b])
                    .neg();
                let errors = to_vec(ce.clone().detach());
                (ce, errors)
            }
        };
        let loss = (per_sample * weights).mean();
        let loss_value = to_vec(loss.clone().detach())[0];
        let grads = GradientsParams::from_grads(loss.backward(), &self.online);
        self.online = self.optim.step(
            self.hp.learning_rate_at(self.updates),
            self.online.clone(),
            grads,
        );
        self.actor = self.online.valid();

        // 4. The target network: Polyak averaging or a periodic hard copy.
        self.updates += 1;
        match self.hp.target_update {
            TargetUpdate::Polyak(tau) => {
                let target = std::mem::replace(&mut self.target, self.actor.clone());
                self.target = target.soft_update(&self.actor, tau as f32);
            }
            TargetUpdate::CopyEvery(n) if self.updates % n == 0 => {
                self.target = self.actor.clone();
            }
            TargetUpdate::CopyEvery(_) => {}
        }
        if let (Some(tau), Some(average)) = (self.hp.policy_average, self.average.take()) {
            self.average = Some(average.soft_update(&self.actor, tau as f32));
        }
        UpdateStats {
            loss: loss_value,
            errors,
        }
    }
}

/// Expected values per action from a net's output `[n, actions, atoms]`.
fn expected_values(
    net: &QNet,
    noise: Option<&Noise>,
    support: Option<&Support>,
    x: Tensor<2>,
) -> Vec<f32> {
    let n = x.dims()[0];
    expected_values_from(&to_vec(net.forward(x, noise)), n, net.actions(), support)
}

fn expected_values_from(
    out: &[f32],
    n: usize,
    actions: usize,
    support: Option<&Support>,
) -> Vec<f32> {
    match support {
        None => out.to_vec(),
        Some(s) => {
            let z = s.len();
            (0..n * actions)
                .map(|k| {
                    let p = softmax(&out[k * z..(k + 1) * z]);
                    p.iter()
                        .zip(&s.atoms)
                        .map(|(p, v)| f64::from(*p) * f64::from(*v))
                        .sum::<f64>() as f32
                })
                .collect()
        }
    }
}

pub fn softmax(x: &[f32]) -> Vec<f32> {
    let m = x.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let e: Vec<f32> = x.iter().map(|v| (v - m).exp()).collect();
    let s: f32 = e.iter().sum();
    e.into_iter().map(|v| v / s).collect()
}
