//! The virtual environment: the model stepped against the simulated world,
//! with a Gymnasium-style `reset(seed)` / `step(action)` API.

mod behaviour;
mod metrics;
mod vector;

pub use behaviour::{BehaviourSummary, Behaviours};
pub use metrics::{End, EpisodeStats, EpisodeSummary, MeanSummary, social_wellbeing};
pub use vector::{VecEnv, VecStep};

use crate::model::{Action, Derived, Model, Observation, Process, State};
use crate::world::sim::Init;
use crate::world::{SimConfig, SimWorld, World};
use std::sync::Arc;

/// The article's episode length.
pub const DEFAULT_MAX_STEPS: u32 = 3000;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EnvOptions {
    /// Steps after which an episode is truncated.
    pub max_steps: u32,
    pub init: Init,
}

impl Default for EnvOptions {
    fn default() -> Self {
        EnvOptions {
            max_steps: DEFAULT_MAX_STEPS,
            init: Init::Random,
        }
    }
}

/// Metric parts of one step (Gymnasium's `info`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepInfo {
    /// Physiological well-being after the step (Eq. 6).
    pub phys_wb: f64,
    pub social_reward: f64,
    pub social_available: f64,
    pub dominant: Process,
    pub effect_applied: bool,
    pub dominant_reduced: bool,
    /// The process whose deficit reached the limit, when the robot died.
    pub death: Option<Process>,
    /// The finished episode's metrics, on its last step.
    pub episode: Option<EpisodeSummary>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step {
    pub observation: Observation,
    pub reward: f64,
    /// A deficit reached the limit: the robot "passed away".
    pub terminated: bool,
    /// The step limit was reached.
    pub truncated: bool,
    pub info: StepInfo,
}

#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum EnvError {
    #[error("the episode is over: call reset() before step()")]
    EpisodeOver,
}

/// One simulated robot.
#[derive(Clone, Debug)]
pub struct Env {
    model: Arc<Model>,
    world: SimWorld,
    options: EnvOptions,
    state: State,
    derived: Derived,
    stats: EpisodeStats,
    steps: u32,
    over: bool,
}

impl Env {
    /// A new environment; call [`Env::reset`] before stepping it.
    pub fn new(model: Arc<Model>, sim: SimConfig, options: EnvOptions) -> Self {
        let state = model.ideal_state();
        let derived = model.derive(&state);
        let stats = EpisodeStats::new(model.config().step_seconds);
        Env {
            world: SimWorld::new(sim, 0),
            model,
            options,
            state,
            derived,
            stats,
            steps: 0,
            over: true,
        }
    }

    /// With the embedded default configurations.
    pub fn with_defaults(options: EnvOptions) -> Self {
        Env::new(Arc::new(Model::default()), SimConfig::default(), options)
    }

    /// Starts an episode. A seed restarts the random stream; `None` continues
    /// it (as Gymnasium's `reset(seed=None)`).
    pub fn reset(&mut self, seed: Option<u64>) -> Observation {
        self.state = self.world.reset(&self.model, self.options.init, seed);
        self.derived = self.model.derive(&self.state);
        self.stats = EpisodeStats::new(self.model.config().step_seconds);
        self.steps = 0;
        self.over = false;
        self.observation()
    }

    /// [`Env::reset`] with this initial state, which later resets keep
    /// (Gymnasium's `reset(options={"init": ...})`).
    pub fn reset_with(&mut self, seed: Option<u64>, init: Init) -> Observation {
        self.options.init = init;
        self.reset(seed)
    }

    /// The behaviours of the episode so far (or of the one just ended).
    pub fn behaviours(&self) -> &Behaviours {
        &self.stats.behaviours
    }

    pub fn step(&mut self, action: Action) -> Result<Step, EnvError> {
        self.step_as(action, action)
    }

    /// A step in which the robot was asked for `commanded` and performed
    /// `performed` (its behaviour layer refused or aborted the command): the
    /// model and the world see what was performed, the behaviour metrics
    /// what was commanded, as the node's do.
    pub fn step_as(&mut self, commanded: Action, performed: Action) -> Result<Step, EnvError> {
        if self.over {
            return Err(EnvError::EpisodeOver);
        }
        let perception = self.world.perceive(&self.model, &self.state, performed);
        let t = (self.model).step(&mut self.state, &mut self.derived, performed, &perception);
        self.steps += 1;
        self.stats.record(commanded, &t);
        let terminated = t.death.is_some();
        let truncated = !terminated && self.steps >= self.options.max_steps;
        self.over = terminated || truncated;
        let episode = self.over.then(|| self.stats.summary(t.death));
        Ok(Step {
            observation: self.observation(),
            reward: t.reward,
            terminated,
            truncated,
            info: StepInfo {
                phys_wb: t.phys_wb,
                social_reward: t.social_reward,
                social_available: t.social_available,
                dominant: self.derived.dominant,
                effect_applied: t.effect_applied,
                dominant_reduced: t.dominant_reduced,
                death: t.death,
                episode,
            },
        })
    }

    /// Restarts the world's random stream mid-episode (see
    /// [`SimWorld::reseed`]); a planner steps reseeded clones to sample futures.
    pub fn reseed_world(&mut self, seed: u64) {
        self.world.reseed(seed);
    }

    pub fn observation(&self) -> Observation {
        self.model.observe(&self.state, &self.derived)
    }

    pub fn model(&self) -> &Arc<Model> {
        &self.model
    }

    pub fn options(&self) -> EnvOptions {
        self.options
    }

    pub fn state(&self) -> &State {
        &self.state
    }

    pub fn derived(&self) -> &Derived {
        &self.derived
    }

    /// Steps taken in the current episode.
    pub fn steps(&self) -> u32 {
        self.steps
    }

    pub fn is_over(&self) -> bool {
        self.over
    }
}
