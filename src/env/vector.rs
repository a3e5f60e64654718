//! Many environments stepped in one call, for training throughput.
//!
//! Autoreset happens in the same step: when copy `i` ends, its final
//! observation goes to `final_observations` and `observations` holds the
//! first observation of its next episode (the random stream continues).

use super::{Env, EnvError, EnvOptions, EpisodeSummary};
use crate::model::{Action, Model, OBS_SIZE, Observation};
use crate::world::SimConfig;
use crate::world::sim::Init;
use std::sync::Arc;

/// The results of one vectorised step, reused between calls.
#[derive(Clone, Debug, Default)]
pub struct VecStep {
    /// `n x 11`, row-major.
    pub observations: Vec<f32>,
    pub rewards: Vec<f64>,
    pub terminated: Vec<bool>,
    pub truncated: Vec<bool>,
    /// `n x 11`; the rows of copies that ended this step hold their last
    /// observation, the others are unspecified.
    pub final_observations: Vec<f32>,
    /// The metrics of the episodes that ended this step.
    pub episodes: Vec<Option<EpisodeSummary>>,
}

#[derive(Clone, Debug)]
pub struct VecEnv {
    envs: Vec<Env>,
}

impl VecEnv {
    pub fn new(n: usize, model: Arc<Model>, sim: SimConfig, options: EnvOptions) -> Self {
        VecEnv {
            envs: (0..n)
                .map(|_| Env::new(model.clone(), sim.clone(), options))
                .collect(),
        }
    }

    pub fn len(&self) -> usize {
        self.envs.len()
    }

    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }

    pub fn envs(&self) -> &[Env] {
        &self.envs
    }

    /// Resets every copy; copy `i` is seeded with `seed + i`, so it follows
    /// the same trajectory as a scalar [`Env`] reset with that seed.
    pub fn reset(&mut self, seed: Option<u64>, out: &mut VecStep) {
        let n = self.envs.len();
        out.observations.resize(n * OBS_SIZE, 0.0);
        for (i, env) in self.envs.iter_mut().enumerate() {
            let obs = env.reset(seed.map(|s| s.wrapping_add(i as u64)));
            out.observations[i * OBS_SIZE..(i + 1) * OBS_SIZE].copy_from_slice(&obs);
        }
    }

    /// [`VecEnv::reset`] with this initial state, which the autoresets that
    /// follow keep.
    pub fn reset_with(&mut self, seed: Option<u64>, init: Init, out: &mut VecStep) {
        for env in &mut self.envs {
            env.options.init = init;
        }
        self.reset(seed, out);
    }

    /// Steps copy `i` with `actions[i]`. Fails before the first reset.
    ///
    /// # Panics
    /// If `actions.len()` differs from the number of copies.
    pub fn step(&mut self, actions: &[Action], out: &mut VecStep) -> Result<(), EnvError> {
        let n = self.envs.len();
        assert_eq!(actions.len(), n, "one action per environment");
        out.observations.resize(n * OBS_SIZE, 0.0);
        out.final_observations.resize(n * OBS_SIZE, 0.0);
        out.rewards.resize(n, 0.0);
        out.terminated.resize(n, false);
        out.truncated.resize(n, false);
        out.episodes.resize(n, None);
        for (i, (env, &action)) in self.envs.iter_mut().zip(actions).enumerate() {
            let s = env.step(action)?;
            let row = i * OBS_SIZE..(i + 1) * OBS_SIZE;
            let obs: Observation = if s.terminated || s.truncated {
                out.final_observations[row.clone()].copy_from_slice(&s.observation);
                env.reset(None)
            } else {
                s.observation
            };
            out.observations[row].copy_from_slice(&obs);
            out.rewards[i] = s.reward;
            out.terminated[i] = s.terminated;
            out.truncated[i] = s.truncated;
            out.episodes[i] = s.info.episode;
        }
        Ok(())
    }
}
