//! Policies: what chooses the action from an observation; and the planner,
//! which chooses from the simulator's true state.

pub mod aside;
mod baselines;
pub mod export;
pub mod held;
pub mod mask;
pub mod onnx;
pub mod planner;
pub mod re_export;

pub use aside::{ALL_ALLOWED, Allowed, Aside};
pub use baselines::{Always, Heuristic, RandomPolicy};
pub use held::Held;
pub use onnx::PolicyError;
pub use planner::{Planner, PlannerConfig};

use crate::env::Env;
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

/// What a policy that pays `cost` to switch does with its decision while
/// `running` runs, among the `allowed` actions (those the behaviour layer
/// can run now, [`aside`]): the greedy allowed action once the running
/// one's value is raised by the cost (the switch-cost MDP's choice,
/// decision 0033). The decision as it is when it is allowed and nothing
/// allowed runs, there is no cost or no values; a decision without values
/// that is not allowed gives `wait`.
pub fn committed(
    decision: &Decision,
    running: Option<Action>,
    cost: f32,
    allowed: &Allowed,
) -> Action {
    let running = running.filter(|r| allowed[r.index()] && cost > 0.0);
    if allowed[decision.action.index()] && running.is_none() {
        return decision.action;
    }
    let Some(mut v) = decision.values else {
        return if allowed[decision.action.index()] {
            decision.action
        } else {
            Action::Wait
        };
    };
    if let Some(r) = running {
        v[r.index()] += cost;
    }
    for a in Action::ALL {
        if !allowed[a.index()] {
            v[a.index()] = f32::NEG_INFINITY;
        }
    }
    match Action::ALL[greedy(&v)] {
        a if allowed[a.index()] => a,
        _ => Action::Wait,
    }
}

/// What a policy decides from: the 11-variable observation, and in the
/// simulator the whole environment (only the [`Planner`] reads it; on the
/// robot there is none).
#[derive(Clone, Copy)]
pub struct Situation<'a> {
    pub observation: &'a Observation,
    pub env: Option<&'a Env>,
    /// The actions the behaviour layer can run now: a policy that can
    /// reason about the others (the heuristic) chooses among these, and
    /// every decision is made among them ([`committed`]).
    pub allowed: Allowed,
}

impl<'a> Situation<'a> {
    /// What the robot has: the observation alone.
    pub fn observed(observation: &'a Observation) -> Self {
        Self::observed_among(observation, ALL_ALLOWED)
    }

    /// The observation, with only the `allowed` actions to choose from.
    pub fn observed_among(observation: &'a Observation, allowed: Allowed) -> Self {
        Situation {
            observation,
            env: None,
            allowed,
        }
    }
}

/// A policy's choice, and the action values it is the greedy choice of
/// where the policy has values (an ONNX file).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Decision {
    pub action: Action,
    pub values: Option<[f32; Action::COUNT]>,
}

impl Decision {
    pub fn action(action: Action) -> Self {
        Decision {
            action,
            values: None,
        }
    }

    /// Whether it can be trusted: values, if any, all finite.
    pub fn is_finite(&self) -> bool {
        self.values.is_none_or(|v| v.iter().all(|x| x.is_finite()))
    }
}

/// Whatever chooses Mini's action: a baseline, the planner, an ONNX policy
/// file or a test double. The simulator, the evaluation, the decision loop
/// (node and replay) and the trainer's probes all take this one trait.
pub trait Policy: Send {
    /// The policy's one name, in reports, logs and messages (`policy_id`): a
    /// built-in is named as `--baseline` spells it (`heuristic`, `random`,
    /// `always:<action>`, `planner`); a policy file by its id, the first 12
    /// hex digits of the file's SHA-256.
    fn name(&self) -> &str;

    /// The next action. An error means this policy could not decide (a
    /// failed inference, or the planner without a simulator); the caller
    /// chooses what happens instead.
    fn decide(&mut self, situation: Situation<'_>) -> Result<Decision, PolicyError>;

    /// How many ticks each of its decisions is meant to run (1: decide
    /// every tick). A policy trained with an action repeat says so in its
    /// file; the decision loop then holds its decisions ([`Held`] in the
    /// simulator).
    fn hold_steps(&self) -> u32 {
        1
    }

    /// What leaving a running behaviour costs in its values (0: nothing). A
    /// policy trained with a switching cost says so in its file; wherever it
    /// runs, the running behaviour goes on unless another action is better
    /// by that much ([`committed`]).
    fn switch_cost(&self) -> f32 {
        0.0
    }

    /// The action for an observation where no fallback is wanted (the
    /// simulator, probes): a policy that cannot decide, or whose values are
    /// not finite, waits, the action that needs nothing and harms least.
    fn act(&mut self, observation: &Observation) -> Action {
        self.decide(Situation::observed(observation))
            .ok()
            .filter(Decision::is_finite)
            .map_or(Action::Wait, |d| d.action)
    }
}

impl<P: Policy + ?Sized> Policy for &mut P {
    fn name(&self) -> &str {
        (**self).name()
    }

    fn decide(&mut self, situation: Situation<'_>) -> Result<Decision, PolicyError> {
        (**self).decide(situation)
    }

    fn hold_steps(&self) -> u32 {
        (**self).hold_steps()
    }

    fn switch_cost(&self) -> f32 {
        (**self).switch_cost()
    }
}

impl<P: Policy + ?Sized> Policy for Box<P> {
    fn name(&self) -> &str {
        (**self).name()
    }

    fn decide(&mut self, situation: Situation<'_>) -> Result<Decision, PolicyError> {
        (**self).decide(situation)
    }

    fn hold_steps(&self) -> u32 {
        (**self).hold_steps()
    }

    fn switch_cost(&self) -> f32 {
        (**self).switch_cost()
    }
}

/// A baseline named on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Baseline {
    Random,
    Heuristic,
    Always(Action),
    /// Lookahead on the simulator ([`Planner`]), an upper bound.
    Planner,
}

#[derive(Debug, thiserror::Error)]
pub enum BaselineError {
    #[error("unknown baseline `{0}` (expected random, heuristic, planner or always:<action>)")]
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
            "planner" => Ok(Baseline::Planner),
            other => match other.strip_prefix("always:") {
                Some(a) => Ok(Baseline::Always(a.parse()?)),
                None => Err(BaselineError::Unknown(s.to_string())),
            },
        }
    }
}

impl Baseline {
    /// Builds the policy; `seed` drives the random policy and the planner's
    /// sampled futures. The planner gets the embedded `config/planner.yaml`;
    /// [`Planner::new`] takes another configuration.
    pub fn build(self, model: &Model, seed: u64) -> Box<dyn Policy> {
        match self.policy(model, seed) {
            Some(p) => Box::new(p),
            None => Box::new(Planner::new(PlannerConfig::default(), seed)),
        }
    }

    /// The observation policy; `None` for the planner, which needs the
    /// simulator.
    pub fn policy(self, model: &Model, seed: u64) -> Option<Box<dyn Policy>> {
        Some(match self {
            Baseline::Random => Box::new(RandomPolicy::new(seed)),
            Baseline::Heuristic => Box::new(Heuristic::new(model)),
            Baseline::Always(a) => Box::new(Always::new(a)),
            Baseline::Planner => return None,
        })
    }
}
