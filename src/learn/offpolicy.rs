//! The off-policy training loop shared by the value-based learners:
//! act, store n-step transitions, replay, update.

use super::hyper::ValueHyper;
use super::replay::{Batch, NStep, Replay, Sampling, StepEnd};
use super::task::Task;
use super::value::ValueLearner;
use crate::env::EpisodeSummary;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// When to stop: after so many episodes and/or environment steps.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Budget {
    pub episodes: Option<u32>,
    pub env_steps: Option<u64>,
}

impl Budget {
    fn spent(&self, episodes: u32, env_steps: u64) -> bool {
        self.episodes.is_some_and(|e| episodes >= e)
            || self.env_steps.is_some_and(|s| env_steps >= s)
    }
}

/// One finished training episode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EpisodeRecord {
    /// 1-based.
    pub episode: u32,
    pub reward: f64,
    pub steps: u32,
    /// Environment steps since training began.
    pub env_steps: u64,
    pub wall_s: f64,
    /// Mini's four metrics (absent for other tasks).
    pub metrics: Option<EpisodeSummary>,
    /// Mean loss of the episode's updates (0 before learning starts).
    pub loss: f32,
}

/// Trains until the budget is spent or `stop` is raised (then the episode
/// under way is dropped and what was learnt so far is returned).
pub fn train_value(
    task: &mut dyn Task,
    hp: &ValueHyper,
    seed: u64,
    budget: Budget,
    stop: &AtomicBool,
    mut on_episode: impl FnMut(&EpisodeRecord),
) -> ValueLearner {
    let start = Instant::now();
    let (shift, scale) = task.normalisation();
    let normalise = |obs: &[f32]| -> Vec<f32> {
        obs.iter()
            .zip(&shift)
            .zip(&scale)
            .map(|((x, s), k)| (x - s) * k)
            .collect()
    };
    let dim = task.obs_dim();
    let mut learner = ValueLearner::new(hp, dim, task.n_actions(), seed);
    let sampling = match &hp.prioritized {
        Some(p) => Sampling::Prioritized {
            alpha: p.alpha,
            eps: p.eps,
        },
        None => Sampling::Uniform,
    };
    let mut replay = Replay::new(hp.memory, dim, sampling);
    let mut replay_rng = ChaCha8Rng::seed_from_u64(seed);
    replay_rng.set_stream(3);
    let mut nstep = NStep::new(hp.n_step, hp.gamma as f32);
    let mut completed = Vec::new();
    let mut batch = Batch::default();
    let mut env_steps = 0u64;
    let mut episodes = 0u32;

    // Training episodes draw from their own world stream, apart from the
    // evaluation seeds (`sim --seed`), which restart the stream per episode.
    let mut obs = normalise(&task.reset(Some(seed ^ 0x7472_6169_6e69_6e67)));
    while !budget.spent(episodes, env_steps) && !stop.load(Ordering::Relaxed) {
        let (mut reward, mut steps, mut loss_sum, mut losses) = (0.0, 0u32, 0.0f32, 0u32);
        let metrics = loop {
            let action = learner.act(&obs, hp.epsilon.at(env_steps));
            let s = task.step(action);
            let next = normalise(&s.obs);
            env_steps += 1;
            steps += 1;
            reward += s.reward;
            let end = StepEnd::of(s.terminated, s.truncated);
            nstep.push(&obs, action, s.reward as f32, &next, end, &mut completed);
            for t in completed.drain(..) {
                replay.push(&t);
            }
            if env_steps >= hp.learning_starts
                && env_steps % hp.train_every == 0
                && replay.len() >= hp.batch_size
            {
                let beta = hp
                    .prioritized
                    .as_ref()
                    .map_or(1.0, |p| p.beta.at(env_steps));
                replay.sample(hp.batch_size, beta, &mut replay_rng, &mut batch);
                let stats = learner.update(&batch);
                replay.update_priorities(&batch.indices, &stats.errors);
                loss_sum += stats.loss;
                losses += 1;
            }
            obs = next;
            if s.terminated || s.truncated || stop.load(Ordering::Relaxed) {
                break (s.terminated || s.truncated).then_some(s.metrics);
            }
        };
        let Some(metrics) = metrics else { break };
        episodes += 1;
        on_episode(&EpisodeRecord {
            episode: episodes,
            reward,
            steps,
            env_steps,
            wall_s: start.elapsed().as_secs_f64(),
            metrics,
            loss: if losses > 0 {
                loss_sum / losses as f32
            } else {
                0.0
            },
        });
        obs = normalise(&task.reset(None));
    }
    learner
}
