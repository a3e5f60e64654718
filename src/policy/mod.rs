//! Policies: what chooses the action from an observation.

mod baselines;
pub mod export;
pub mod onnx;

pub use baselines::{Always, Heuristic, RandomPolicy};

use crate::model::{Action, Model, Observation};
use std::str::FromStr;

/// The index of the largest value, the first on ties (the greedy action).
pub fn greedy(values: &[f32]) -> usize {
    let mut best = 0;
    for (i, &v) in values.iter().enumerate() {
        if v > values[best] {
            best = i;
        }
    }
    best
}

/// Chooses an action from the 11-variable observation, as a policy file does.
pub trait Policy {
    fn act(&mut self, obs: &Observation) -> Action;
    /// A short description for logs and reports.
    fn describe(&self) -> String;
}

/// A baseline named on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Baseline {
    Random,
    Heuristic,
    Always(Action),
}

#[derive(Debug, thiserror::Error)]
pub enum BaselineError {
    #[error("unknown baseline `{0}` (expected random, heuristic or always:<action>)")]
    Unknown(String),
    #[error(transparent)]
    Action(#[from] crate::model::UnknownAction),
}

impl FromStr for Baseline {
    type Err = BaselineError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim() {
            "random" => Ok(Baseline::Random),
            "heuristic" => Ok(Baseline::Heuristic),
            other => match other.strip_prefix("always:") {
                Some(a) => Ok(Baseline::Always(a.parse()?)),
                None => Err(BaselineError::Unknown(s.to_string())),
            },
        }
    }
}

impl Baseline {
    /// Builds the policy; `seed` drives the random one.
    pub fn build(self, model: &Model, seed: u64) -> Box<dyn Policy + Send> {
        match self {
            Baseline::Random => Box::new(RandomPolicy::new(seed)),
            Baseline::Heuristic => Box::new(Heuristic::new(model)),
            Baseline::Always(a) => Box::new(Always(a)),
        }
    }
}
