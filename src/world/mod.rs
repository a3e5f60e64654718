//! World sources: where a step's [`Perception`] comes from.
//!
//! The simulator draws it from seeded randomness; the robot (the ROS 2 node
//! and bag replay) builds it from sensor topics. The model does not know
//! which one it is stepping with.

pub mod sim;

use crate::model::{Action, Model, Perception, State};

pub use sim::{SimConfig, SimWorld};

/// A source of what happens in the world while the robot acts.
pub trait World {
    /// What happened during the step in which the robot performs `action`
    /// from `state` (the state before the step).
    fn perceive(&mut self, model: &Model, state: &State, action: Action) -> Perception;
}
