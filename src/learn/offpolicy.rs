//! The off-policy training loop shared by the value-based learners and
//! SAC: act, store n-step transitions, replay, update.

use super::hyper::{Prioritized, ValueHyper};
use super::replay::{Batch, NStep, Replay, Sampling, Step, StepEnd};
use super::task::{Task, normaliser, training_seed};
use super::value::{UpdateStats, ValueLearner};
use crate::env::EpisodeSummary;
use crate::policy::export::PolicyGraph;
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

/// A learner's current policy, as a run sees it after each episode: the
/// noise-free network to export (at the end, or as a checkpoint).
pub trait Snapshot {
    /// The greedy network, with the input normalisation `shift` / `scale`.
    fn graph(&self, shift: &[f32], scale: &[f32]) -> PolicyGraph;
    /// Gradient steps taken.
    fn updates(&self) -> u64;
}

impl Snapshot for ValueLearner {
    fn graph(&self, shift: &[f32], scale: &[f32]) -> PolicyGraph {
        let support = self.support().map(|s| s.atoms.as_slice());
        let mut graph = self.network().to_graph(shift, scale, support);
        graph.mask = self.mask().cloned();
        graph
    }

    fn updates(&self) -> u64 {
        ValueLearner::updates(self)
    }
}

/// Counts a run's steps and episodes, and makes each finished episode's
/// record; shared by the off-policy loop and PPO's.
pub struct Progress {
    start: Instant,
    env_steps: u64,
    episodes: u32,
    reward: f64,
    steps: u32,
    loss_sum: f32,
    losses: u32,
}

impl Progress {
    pub fn start() -> Self {
        Progress {
            start: Instant::now(),
            env_steps: 0,
            episodes: 0,
            reward: 0.0,
            steps: 0,
            loss_sum: 0.0,
            losses: 0,
        }
    }

    pub fn env_steps(&self) -> u64 {
        self.env_steps
    }

    pub fn spent(&self, budget: Budget) -> bool {
        budget.spent(self.episodes, self.env_steps)
    }

    pub fn step(&mut self, reward: f64) {
        self.env_steps += 1;
        self.steps += 1;
        self.reward += reward;
    }

    pub fn loss(&mut self, loss: f32) {
        self.loss_sum += loss;
        self.losses += 1;
    }

    /// The record of the episode that just ended; the counters restart.
    pub fn end_episode(&mut self, metrics: Option<EpisodeSummary>) -> EpisodeRecord {
        self.episodes += 1;
        let record = EpisodeRecord {
            episode: self.episodes,
            reward: self.reward,
            steps: self.steps,
            env_steps: self.env_steps,
            wall_s: self.start.elapsed().as_secs_f64(),
            metrics,
            loss: if self.losses > 0 {
                self.loss_sum / self.losses as f32
            } else {
                0.0
            },
        };
        (self.reward, self.steps, self.loss_sum, self.losses) = (0.0, 0, 0.0, 0);
        record
    }
}

/// The replay side of an off-policy run, in one place.
#[derive(Clone, Debug, PartialEq)]
pub struct ReplayLoop {
    pub memory: usize,
    pub batch_size: usize,
    pub n_step: usize,
    pub gamma: f64,
    pub learning_starts: u64,
    pub train_every: u64,
    pub prioritized: Option<Prioritized>,
    /// What switching from a running behaviour to another costs (0: none).
    pub switch_cost: f32,
}

impl ValueHyper {
    pub fn replay_loop(&self) -> ReplayLoop {
        ReplayLoop {
            memory: self.memory,
            batch_size: self.batch_size,
            n_step: self.n_step,
            gamma: self.gamma,
            learning_starts: self.learning_starts,
            train_every: self.train_every,
            prioritized: self.prioritized.clone(),
            switch_cost: self.switch_cost.unwrap_or(0.0) as f32,
        }
    }
}

/// A learner that acts, then learns from replayed transitions.
pub trait OffPolicy: Snapshot {
    /// The behaviour policy's action, `env_steps` into training, with
    /// `running` the behaviour that switching away from costs, if any.
    fn explore(&mut self, obs: &[f32], env_steps: u64, running: Option<usize>) -> usize;
    fn learn(&mut self, batch: &Batch) -> UpdateStats;
}

impl OffPolicy for ValueLearner {
    fn explore(&mut self, obs: &[f32], env_steps: u64, running: Option<usize>) -> usize {
        let epsilon = self.hyper().epsilon.at(env_steps);
        self.act(obs, epsilon, running)
    }

    fn learn(&mut self, batch: &Batch) -> UpdateStats {
        self.update(batch)
    }
}

/// Trains a value-based learner (the DQN family, C51, Rainbow).
pub fn train_value(
    task: &mut dyn Task,
    hp: &ValueHyper,
    seed: u64,
    budget: Budget,
    stop: &AtomicBool,
    on_episode: impl FnMut(&EpisodeRecord, &dyn Snapshot),
) -> ValueLearner {
    let mut learner = ValueLearner::new(hp, task.obs_dim(), task.n_actions(), seed);
    if hp.action_mask {
        let (shift, scale) = task.normalisation();
        let mask = task
            .action_mask()
            .expect("action_mask needs a task with an action mask (Mini's has one)");
        learner.set_mask(mask, &shift, &scale);
    }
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

/// Trains until the budget is spent or `stop` is raised (then the episode
/// under way is dropped and what was learnt so far stays in `learner`).
pub fn train_off_policy(
    task: &mut dyn Task,
    lp: &ReplayLoop,
    learner: &mut dyn OffPolicy,
    seed: u64,
    budget: Budget,
    stop: &AtomicBool,
    mut on_episode: impl FnMut(&EpisodeRecord, &dyn Snapshot),
) {
    let normalise = normaliser(task);
    let sampling = match &lp.prioritized {
        Some(p) => Sampling::Prioritized {
            alpha: p.alpha,
            eps: p.eps,
        },
        None => Sampling::Uniform,
    };
    let mut replay = Replay::new(lp.memory, task.obs_dim(), sampling);
    let mut replay_rng = ChaCha8Rng::seed_from_u64(seed);
    replay_rng.set_stream(3);
    let mut nstep = NStep::new(lp.n_step, lp.gamma as f32);
    let mut completed = Vec::new();
    let mut batch = Batch::default();
    let mut progress = Progress::start();

    let mut obs = normalise(&task.reset(Some(training_seed(seed))));
    // The behaviour under way, when switching has a cost: none at the start
    // of an episode, nor after a behaviour ended for a reason of its own.
    let mut running: Option<usize> = None;
    while !progress.spent(budget) && !stop.load(Ordering::Relaxed) {
        let metrics = loop {
            let action = learner.explore(&obs, progress.env_steps(), running);
            // Keeping what runs (or acting once it ended) earns the cost.
            let commit = match running {
                Some(r) if r != action => 0.0,
                _ => lp.switch_cost,
            };
            let s = task.step(action);
            let next = normalise(&s.obs);
            progress.step(s.reward);
            let env_steps = progress.env_steps();
            running = (lp.switch_cost > 0.0 && !s.ended).then_some(action);
            let step = Step {
                obs: &obs,
                action,
                reward: s.reward as f32,
                commit,
                next_obs: &next,
                running,
                end: StepEnd::of(s.terminated, s.truncated),
            };
            nstep.push(step, &mut completed);
            for t in completed.drain(..) {
                replay.push(&t);
            }
            if env_steps >= lp.learning_starts
                && env_steps % lp.train_every == 0
                && replay.len() >= lp.batch_size
            {
                let beta = lp
                    .prioritized
                    .as_ref()
                    .map_or(1.0, |p| p.beta.at(env_steps));
                replay.sample(lp.batch_size, beta, &mut replay_rng, &mut batch);
                let stats = learner.learn(&batch);
                replay.update_priorities(&batch.indices, &stats.errors);
                progress.loss(stats.loss);
            }
            obs = next;
            if s.terminated || s.truncated || stop.load(Ordering::Relaxed) {
                break (s.terminated || s.truncated).then_some(s.metrics);
            }
        };
        let Some(metrics) = metrics else { break };
        on_episode(&progress.end_episode(metrics), &*learner);
        obs = normalise(&task.reset(None));
        running = None;
    }
}
