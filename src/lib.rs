//! mini-decision: the decision-making brain of the Mini social robot.
//!
//! - [`model`]: the motivational model (pure data and arithmetic);
//! - [`world`]: where a step's perception comes from (the simulator here,
//!   the robot's sensors in the node);
//! - [`env`]: the virtual environment, scalar and vectorised;
//! - [`policy`]: what chooses the action (baselines; learned policies later).

pub mod env;
pub mod eval;
pub mod model;
pub mod policy;
pub mod world;
