//! ROS 2: the messages the node speaks and their `.msg` schemas.

pub mod msg;
pub mod schema;
