//! Subcommands and the options they share.

mod bag;
mod compare;
mod frontier;
mod node;
mod policy;
mod sim;
mod train;

use anyhow::Result;
use clap::{Args, Parser, Subcommand};
use mini_decision::model::{Model, ModelConfig};
use mini_decision::world::SimConfig;
use std::path::PathBuf;
use std::sync::Arc;

#[derive(Parser)]
#[command(
    name = "mini-decision",
    version,
    about = "Decision-making for the Mini social robot"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run episodes in the simulated world and print the article's metrics.
    Sim(sim::SimArgs),
    /// Train one algorithm on the simulated world and export its policy.
    Train(train::TrainArgs),
    /// The article's comparison: a sweep of train runs, aggregated into
    /// Figures 5-8, table.md and results.json.
    Compare(compare::CompareArgs),
    /// Run the ROS 2 node (accepts --ros-args as `ros2 run` passes them).
    Node(node::NodeArgs),
    /// Write a synthetic ROS 2 session (MCAP) from the simulated world.
    SynthBag(bag::SynthArgs),
    /// Run the node's decision loop on a bag, with bag time as the clock.
    Replay(bag::ReplayArgs),
    /// Work with ONNX policy files.
    #[command(subcommand)]
    Policy(policy::PolicyCommand),
    /// Tabulate and draw `sim --json` runs as changes per minute against
    /// physiological well-being.
    Frontier(frontier::FrontierArgs),
    /// Print the SHA-256 of the model configuration that policies record.
    ConfigHash(ModelArgs),
}

/// Where the model's numbers come from.
#[derive(Args, Clone)]
pub struct ModelArgs {
    /// Model configuration (default: the embedded config/model.yaml).
    #[arg(long, value_name = "FILE")]
    pub model_config: Option<PathBuf>,
}

impl ModelArgs {
    pub fn load(&self) -> Result<Arc<Model>> {
        let cfg = match &self.model_config {
            Some(path) => ModelConfig::from_file(path)?,
            None => ModelConfig::default(),
        };
        Ok(Arc::new(Model::new(cfg)))
    }
}

/// Where the simulated world's numbers come from.
#[derive(Args, Clone)]
pub struct SimWorldArgs {
    /// Simulated-world configuration (default: the embedded config/sim.yaml).
    #[arg(long, value_name = "FILE")]
    pub sim_config: Option<PathBuf>,
}

impl SimWorldArgs {
    pub fn load(&self, model: &Model) -> Result<SimConfig> {
        Ok(match &self.sim_config {
            Some(path) => SimConfig::from_file(path, model)?,
            None => SimConfig::from_yaml(
                mini_decision::world::sim::DEFAULT_SIM_YAML,
                "embedded config/sim.yaml",
                model,
            )?,
        })
    }
}

/// Printing commands end quietly when their reader goes away (`... | head`),
/// as Unix tools do, instead of panicking on the broken pipe. Not the node:
/// a closed log pipe must not stop the robot deciding.
fn die_on_broken_pipe() {
    #[cfg(unix)]
    // SAFETY: called once at start-up, before any thread is spawned.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

pub fn run() -> Result<()> {
    let (own, ros) = mini_decision::ros::args::RosArgs::split(std::env::args());
    let command = Cli::parse_from(own).command;
    if !matches!(command, Command::Node(_)) {
        die_on_broken_pipe();
    }
    match command {
        Command::Node(args) => node::run(&args, &ros),
        Command::SynthBag(args) => bag::synth_bag(&args),
        Command::Replay(args) => bag::replay_bag(&args),
        Command::Sim(args) => sim::run(&args),
        Command::Train(args) => train::run(&args),
        Command::Compare(args) => compare::run(&args),
        Command::Policy(cmd) => policy::run(&cmd),
        Command::Frontier(args) => frontier::run(&args),
        Command::ConfigHash(args) => {
            println!("{}", args.load()?.config_sha256());
            Ok(())
        }
    }
}
