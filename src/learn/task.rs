//! What a learner trains on: Mini's environment, or CartPole to validate
//! the algorithms against public results.

use crate::env::{Env, EpisodeSummary};
use crate::model::{Action, OBS_SIZE};
use crate::policy::mask::ActionMask;

/// One step of a task.
#[derive(Clone, Debug)]
pub struct TaskStep {
    pub obs: Vec<f32>,
    pub reward: f64,
    pub terminated: bool,
    pub truncated: bool,
    /// The behaviour under way ended for a reason of its own
    /// ([`crate::model::Model::hold_ends`]): switching now costs nothing.
    pub ended: bool,
    /// Mini's metrics, on the last step of an episode.
    pub metrics: Option<EpisodeSummary>,
}

/// An episodic task with a vector observation and discrete actions.
pub trait Task {
    fn obs_dim(&self) -> usize;
    fn n_actions(&self) -> usize;
    /// The fixed input normalisation `(x - shift) * scale`, applied inside
    /// the network (and so inside every exported policy).
    fn normalisation(&self) -> (Vec<f32>, Vec<f32>);
    fn reset(&mut self, seed: Option<u64>) -> Vec<f32>;
    fn step(&mut self, action: usize) -> TaskStep;
    /// Which actions can do anything in an observation, for learners that
    /// mask; `None`: every action always can.
    fn action_mask(&self) -> Option<ActionMask> {
        None
    }
}

/// The task's fixed input normalisation as a function.
pub fn normaliser(task: &dyn Task) -> impl Fn(&[f32]) -> Vec<f32> + use<> {
    let (shift, scale) = task.normalisation();
    move |obs: &[f32]| {
        obs.iter()
            .zip(&shift)
            .zip(&scale)
            .map(|((x, s), k)| (x - s) * k)
            .collect()
    }
}

/// The seed of a run's first training episode: training draws from its own
/// world stream, apart from the evaluation seeds (`sim --seed`), which
/// restart the stream per episode.
pub fn training_seed(seed: u64) -> u64 {
    seed ^ 0x7472_6169_6e69_6e67
}

/// Mini's virtual environment as a [`Task`]; one task step is `repeat`
/// environment steps of the same action (1: the article's per-step task).
pub struct MiniTask {
    pub env: Env,
    pub repeat: u32,
}

/// Raw observation units to about [0, 1]: motivations /100, agenda kind /2,
/// priority /3.
pub const MINI_SCALE: [f32; OBS_SIZE] = [
    0.01,
    0.01,
    0.01,
    0.01,
    0.01,
    0.01,
    0.01,
    1.0,
    1.0,
    0.5,
    1.0 / 3.0,
];

impl Task for MiniTask {
    fn obs_dim(&self) -> usize {
        OBS_SIZE
    }

    fn n_actions(&self) -> usize {
        Action::COUNT
    }

    fn normalisation(&self) -> (Vec<f32>, Vec<f32>) {
        (vec![0.0; OBS_SIZE], MINI_SCALE.to_vec())
    }

    fn reset(&mut self, seed: Option<u64>) -> Vec<f32> {
        self.env.reset(seed).to_vec()
    }

    fn action_mask(&self) -> Option<ActionMask> {
        Some(ActionMask::for_policy(self.env.model()))
    }

    fn step(&mut self, action: usize) -> TaskStep {
        let action = Action::from_index(action).expect("the learner picks one of the ten actions");
        let mut reward = 0.0;
        let mut before = self.env.observation();
        let mut ended = false;
        for _ in 0..self.repeat.max(1) {
            let s = self
                .env
                .step(action)
                .expect("the learner resets finished episodes");
            // Summed undiscounted over the hold, as frame skipping does.
            reward += s.reward;
            if s.terminated || s.truncated {
                return TaskStep {
                    obs: s.observation.to_vec(),
                    reward,
                    terminated: s.terminated,
                    truncated: s.truncated,
                    ended: false,
                    metrics: s.info.episode,
                };
            }
            // As on the robot: a behaviour ends early for a reason a person
            // accepts, and the policy decides again.
            if self.env.model().hold_ends(&before, &s.observation, action) {
                ended = true;
                break;
            }
            before = s.observation;
        }
        TaskStep {
            obs: self.env.observation().to_vec(),
            reward,
            terminated: false,
            truncated: false,
            ended,
            metrics: None,
        }
    }
}
