//! ROS 2: the messages the node speaks and their `.msg` schemas, the
//! command-line conventions of ROS nodes, the node's parameters, and the
//! node itself.

pub mod args;
pub mod cdr;
pub mod msg;
pub mod node;
pub mod params;
pub mod schema;
pub mod sim_robot;
