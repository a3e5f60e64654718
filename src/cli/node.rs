//! `mini-decision node`: the ROS 2 node, optionally with a simulated robot.

use super::SimWorldArgs;
use anyhow::Result;
use clap::Args;
use mini_decision::model::{Model, ModelConfig};
use mini_decision::ros::args::RosArgs;
use mini_decision::ros::dds::{self, DiscoveryRange};
use mini_decision::ros::node::{self, NODE_NAME, RunOptions};
use mini_decision::ros::params::NodeConfig;
use mini_decision::ros::sim_robot;
use std::path::Path;

#[derive(Args)]
pub struct NodeArgs {
    /// Also run a simulated Mini that publishes the sensor and agenda
    /// topics over DDS, driven by the node's own decisions.
    #[arg(long)]
    simulated_robot: bool,
    /// Run this many times faster than real time (divides tick_period_s).
    #[arg(long, default_value_t = 1.0, value_name = "X")]
    speed: f64,
    /// Stop after this many ticks (default: run until SIGINT or SIGTERM).
    #[arg(long, value_name = "N")]
    ticks: Option<u64>,
    /// Seed of the simulated robot's world.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Print a live one-line status (default with --simulated-robot).
    #[arg(long)]
    status: bool,
    /// Record every input and output to MCAP files in DIR (the black box:
    /// rotated every 64 MB or 10 minutes, flushed every second).
    #[arg(long, value_name = "DIR")]
    record: Option<std::path::PathBuf>,
    #[command(flatten)]
    sim: SimWorldArgs,
}

/// Resolves on SIGINT or SIGTERM.
async fn signalled() {
    use tokio::signal::unix::{SignalKind, signal};
    let mut term = signal(SignalKind::terminate()).expect("SIGTERM handler");
    tokio::select! {
        _ = tokio::signal::ctrl_c() => {}
        _ = term.recv() => {}
    }
}

pub fn run(args: &NodeArgs, ros_args: &[String]) -> Result<()> {
    let ros = RosArgs::parse(ros_args, NODE_NAME)?;
    // Logs go to stderr (and, from the node, to /rosout); RUST_LOG or
    // `--ros-args --log-level` set the level. Quiet by default, on what no
    // user can act on: RustDDS below warn; its warnings on each datagram
    // over 1500 bytes (IP fragments them; a node with services sends such
    // discovery data) and on each one shorter than an RTPS header (Cyclone
    // DDS sends one as a participant closes: every `ros2` command);
    // ros2-client's copy of each /rosout line (logged here already);
    // ros2-client's check of ROS_DISTRO, which warns when it is unset (the
    // node checks it itself, `distro::env_mismatch`).
    let level = ros.log_level.clone().unwrap_or_else(|| "info".into());
    let filter = tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| {
        tracing_subscriber::EnvFilter::new(format!(
            "{level},rustdds=warn,rustdds::network::udp_sender=error,\
             rustdds::rtps::message_receiver=error,ros2_client=warn,ros2_client::rosout=off,\
             ros2_client::distributions=off"
        ))
    });
    // Colour only on a terminal: journald and log files get plain text.
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .try_init();
    if std::env::var("ROS_SECURITY_ENABLE").is_ok_and(|v| v.trim().eq_ignore_ascii_case("true")) {
        anyhow::bail!(
            "ROS_SECURITY_ENABLE=true: ROS 2 security (SROS2) is not supported by this node \
             (ros2-client is built without its security feature); unset it to run unsecured"
        );
    }
    let node_name = ros.node_name.clone().unwrap_or_else(|| NODE_NAME.into());
    let namespace = ros.namespace.clone().unwrap_or_else(|| "/".into());
    let fqn = format!("{}/{node_name}", namespace.trim_end_matches('/'));
    let mut config = NodeConfig::load(&ros.params_files, &ros.params, &fqn)?;
    anyhow::ensure!(
        args.speed.is_finite() && args.speed > 0.0,
        "--speed must be a positive number"
    );
    config.tick_period_s /= args.speed;
    config.face_timeout_s /= args.speed;
    config.light_timeout_s /= args.speed;
    config
        .validate()
        .map_err(|e| anyhow::anyhow!("with --speed {}: {e}", args.speed))?;
    let domain_id = dds::domain_id_from_env()?;
    let opts = RunOptions {
        config: config.clone(),
        ros: ros.clone(),
        domain_id,
        discovery: DiscoveryRange::from_env()?,
        rmw_implementation: std::env::var("RMW_IMPLEMENTATION").ok(),
        max_ticks: args.ticks,
        status_line: args.status || args.simulated_robot,
        record: args
            .record
            .clone()
            .map(|dir| mini_decision::bag::recorder::RecorderConfig {
                dir,
                max_bytes: 64 << 20,
                max_age: std::time::Duration::from_secs(600),
            }),
    };
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    rt.block_on(async {
        let (stop_tx, stop_rx) = tokio::sync::watch::channel(false);
        let stopped = |mut rx: tokio::sync::watch::Receiver<bool>| async move {
            let _ = rx.wait_for(|s| *s).await;
        };
        let robot = if args.simulated_robot {
            let model_cfg = if config.model_config.is_empty() {
                ModelConfig::default()
            } else {
                ModelConfig::from_file(Path::new(&config.model_config))?
            };
            let model = Model::new(model_cfg);
            let sim = args.sim.load(&model)?;
            let robot = sim_robot::run(
                domain_id,
                &ros,
                &config,
                sim,
                model,
                args.seed,
                stopped(stop_rx.clone()),
            );
            Some(robot)
        } else {
            None
        };
        let node = async {
            let r = node::run(opts, async {
                tokio::select! {
                    _ = signalled() => {}
                    _ = stopped(stop_rx.clone()) => {}
                }
            })
            .await;
            let _ = stop_tx.send(true);
            r
        };
        let summary = match robot {
            Some(robot) => {
                let (n, r) = tokio::join!(node, robot);
                r?;
                n?
            }
            None => node.await?,
        };
        println!("{}", serde_json::to_string(&summary)?);
        Ok(())
    })
}
