//! Learning: the article's algorithms trained in Rust on CPU.

pub mod algo;
pub mod cartpole;
pub mod distributional;
pub mod hyper;
pub mod metrics_csv;
pub mod nets;
pub mod offpolicy;
pub mod ppo;
pub mod replay;
pub mod run;
pub mod sac;
pub mod schedule;
pub mod task;
pub mod validate;
pub mod value;
