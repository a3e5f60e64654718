//! ROS 2 around the decision loop: the command-line conventions of ROS
//! nodes (`args`), the node's parameters (`params`) and how a set is
//! validated (`param_services`), the managed lifecycle (`lifecycle`), the
//! parameter and lifecycle services in the middleware's mapping
//! (`services`), peers of another
//! distribution (`distro`), DDS setup and QoS (`dds`), the behaviour
//! layer's action (`behaviour`), the tick schedule
//! (`ticker`), `/diagnostics` (`diagnostics`), the saved state
//! (`state_file`), the run loop (`node`) and a simulated robot on DDS
//! (`sim_robot`). The messages themselves are in [`crate::msg`].

pub mod args;
pub mod behaviour;
pub mod dds;
pub mod diagnostics;
pub mod distro;
pub mod lifecycle;
pub(crate) mod memory;
pub mod node;
pub mod param_services;
pub mod params;
pub mod services;
pub mod sim_robot;
mod state_file;
pub mod ticker;
