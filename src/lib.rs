//! mini-decision: the decision-making brain of the Mini social robot.
//!
//! From the bottom up (`tests/it/layers.rs` checks that no module uses one
//! above it):
//! - [`config`]: reading configuration files (strict YAML, bounded, errors
//!   that name the key);
//! - [`model`]: the motivational model (pure data and arithmetic);
//! - [`msg`]: the ROS 2 messages, their CDR encoding and `.msg` schemas, the
//!   topic names (no DDS);
//! - [`clock`], [`files`]: the wall clock; the one atomic file write;
//! - [`world`]: where a step's perception comes from (the simulator here,
//!   the robot's sensors in the node);
//! - [`env`](mod@env): the virtual environment, scalar and vectorised;
//! - [`policy`]: what chooses the action (baselines, ONNX policies and their
//!   export, the planner that plans on the simulator itself);
//! - [`eval`]: whole episodes of a policy, scores, policy selection;
//! - [`figure`]: figures as PNG (their font, the picture of a session);
//! - [`learn`]: the training algorithms and training runs;
//! - [`compare`]: the article's comparison (the sweep, aggregation, figures);
//! - [`decision`]: the decision loop the node and replay share;
//! - [`bag`]: ROS 2 bags (MCAP), the black-box recorder, replay;
//! - [`ros`]: the node on DDS (parameters, QoS, schedule, diagnostics,
//!   saved state) and a simulated robot.
//!
//! Errors: the core layers (model, msg, world, env, policy, eval, decision, bag)
//! return typed errors (`thiserror`); the jobs above them (learn's runs,
//! compare, ros, the CLI) use `anyhow` with context.
//!
//! ```
//! use mini_decision::env::{Env, EnvOptions};
//! use mini_decision::policy::{Heuristic, Policy};
//!
//! let mut env = Env::with_defaults(EnvOptions::default());
//! let mut policy = Heuristic::new(env.model());
//! let mut obs = env.reset(Some(42));
//! loop {
//!     let step = env.step(policy.act(&obs)).unwrap();
//!     obs = step.observation;
//!     if let Some(episode) = step.info.episode {
//!         assert!(episode.physiological_wellbeing > 90.0);
//!         break;
//!     }
//! }
//! ```

// Without features only the light core is built (model, world, env), for
// the Python package; `robot` adds what runs on the robot (messages,
// decisions, policies, bags, the node), `full` the learning stack.
#[cfg(feature = "robot")]
pub mod bag;
#[cfg(feature = "robot")]
pub mod clock;
#[cfg(feature = "full")]
pub mod compare;
pub mod config;
#[cfg(feature = "robot")]
pub mod decision;
pub mod env;
#[cfg(feature = "full")]
pub mod eval;
#[cfg(feature = "full")]
pub mod figure;
pub mod files;
#[cfg(feature = "full")]
pub mod learn;
pub mod model;
#[cfg(feature = "robot")]
pub mod msg;
#[cfg(feature = "robot")]
pub mod policy;
#[cfg(feature = "robot")]
pub mod ros;
pub mod world;
