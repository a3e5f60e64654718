//! `mini-decision node`: the decision loop on ROS 2 (ros2-client over
//! RustDDS, on tokio). It subscribes to the sensor and agenda topics, ticks
//! the shared [`DecisionLoop`] every period with the wall clock, publishes
//! the action when it changes and the state every tick, serves its
//! parameters (policy swaps included) and reports diagnostics. Each of
//! those lives in a module of its own; this one is the loop that joins them.

use super::args::RosArgs;
use super::behaviour::BehaviourClient;
use super::dds::{self, DiscoveryRange};
use super::distro;
use super::lifecycle::{self, Lifecycle};
use super::param_services::{self, Change};
use super::params::NodeConfig;
use super::services::{self, LifecycleServices, ParameterServices, Replies};
use super::state_file::{Saver, restore};
use crate::bag::recorder::{Recorder, RecorderConfig};
use crate::clock::wall_ns;
use crate::decision::DecisionLoop;
use crate::model::{Model, ModelConfig};
use crate::policy::Policy;
use anyhow::Result;
use futures::StreamExt;
use ros2_client::NodeName;
use ros2_client::log::LogLevel;
use ros2_client::rosout::RosoutRaw;
use serde::Serialize;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;
use tokio::sync::mpsc;

mod io;
mod policies;
mod running;
mod transitions;

use io::{Outputs, distro_warnings, input_stream, subscribe_clock, subscribe_inputs};
use policies::{PolicyWatch, load_policies};
use running::{Health, Persist, Ros, Running, Schedule};

pub const NODE_NAME: &str = "mini_decision";

/// What the command line asks of the node.
#[derive(Clone, Debug)]
pub struct RunOptions {
    pub config: NodeConfig,
    pub ros: RosArgs,
    /// ROS_DOMAIN_ID (0 when unset).
    pub domain_id: u16,
    pub discovery: DiscoveryRange,
    /// `RMW_IMPLEMENTATION`: the middleware whose request/reply mapping the
    /// services speak.
    pub rmw_implementation: Option<String>,
    /// Stop after this many ticks (tests, demos); run until a signal
    /// otherwise.
    pub max_ticks: Option<u64>,
    /// Print a one-line status every tick.
    pub status_line: bool,
    /// Record every input and output (the black-box recorder).
    pub record: Option<RecorderConfig>,
}

/// What a run did, for the caller's report.
#[derive(Clone, Debug, Default, Serialize)]
pub struct RunSummary {
    pub ticks: u64,
    pub ticks_skipped: u64,
    pub policy_faults: u64,
    pub inputs_rejected: u64,
    pub commands: u64,
    pub policy_id: String,
}

/// Runs the node until `shutdown` resolves (or `max_ticks`).
pub async fn run(
    opts: RunOptions,
    shutdown: impl std::future::Future<Output = ()>,
) -> Result<RunSummary> {
    let node_name = opts
        .ros
        .node_name
        .clone()
        .unwrap_or_else(|| NODE_NAME.into());
    let namespace = opts.ros.namespace.clone().unwrap_or_else(|| "/".into());
    let mut cfg = opts.config.clone();
    let (model, model_hash) = load_model(&cfg)?;
    // A policy file that fails at start is refused loudly, and the node
    // decides with the embedded policy: a restart would fail the same way,
    // and a robot without decisions is worse than one on the shipped policy.
    let loaded = load_policies(&mut cfg, "start")?;
    if let Some(w) = loaded.policy.model_mismatch(&model) {
        tracing::warn!("{w}");
    }
    let (policy, shadow) = (loaded.policy, loaded.shadow);
    let alarm = loaded.policy_refused;
    let shadow_refused = loaded.shadow_refused;

    let shared = Arc::new(Mutex::new(cfg.clone()));
    let (tx, mut changes) = mpsc::unbounded_channel::<Change>();
    let running = Arc::new(AtomicBool::new(false));
    let restoring = Arc::new(AtomicBool::new(false));
    let options = param_services::declare(&shared, tx, &running, &restoring);

    let context = dds::context(opts.domain_id, opts.discovery)?;
    let mut distro_warnings = distro_warnings(&context)?;
    let mut node = context
        .new_node(
            NodeName::new(&namespace, &node_name)
                .map_err(|e| anyhow::anyhow!("node name {namespace}/{node_name}: {e:?}"))?,
            options,
        )
        .map_err(|e| anyhow::anyhow!("creating the node: {e:?}"))?;
    running.store(true, Ordering::SeqCst);
    let spin = spin(&mut node)?;
    let log = node.logging_handle();
    let say = |level: LogLevel, text: &str| rosout(&log, &node_name, level, text);

    let name = |n: &str| dds::ros_name(&opts.ros, &namespace, n);
    // Resolved in the node's namespace and remapped once: the names on the
    // graph, and in recordings.
    let topics = cfg.topics.map(|n| opts.ros.remap(n, &namespace));
    let inputs = subscribe_inputs(&mut node, &topics)?;
    let feedback = !cfg.behaviour_action.is_empty();
    let out = Outputs::advertise(&mut node, &topics, &name("/diagnostics")?, feedback)?;
    let clock = match cfg.use_sim_time {
        true => Some(subscribe_clock(&mut node, &name("/clock")?)?),
        false => None,
    };

    let (mapping, unknown_rmw) = services::mapping_for(opts.rmw_implementation.as_deref());
    let (lifecycle_sv, transition_events) = LifecycleServices::new(&mut node, mapping)?;
    let parameter_sv = ParameterServices::new(&mut node, mapping)?;
    let replies = Replies::new(context.domain_participant(), &node, mapping);
    let behaviour = match feedback {
        true => Some(BehaviourClient::new(
            &mut node,
            context.domain_participant(),
            &opts.ros.remap(&cfg.behaviour_action, &namespace),
            mapping,
        )?),
        false => None,
    };

    let mut lp = DecisionLoop::new(model, Box::new(policy), cfg.inputs(), Some(cfg.deadline()));
    lp.set_shadow(shadow.map(|s| Box::new(s) as Box<dyn Policy>));
    lp.set_tick_period(Duration::from_secs_f64(cfg.tick_period_s));
    lp.set_feedback(feedback);
    lp.inputs.feedback.set_unavailable(&cfg.unavailable());
    let state_path = cfg.state_path();
    restore(&mut lp, &state_path, &model_hash, &say);
    say(
        LogLevel::Info,
        &format!(
            "{} started: policy {}, tick {} s, domain {} ({:?} discovery), state {}",
            node.fully_qualified_name(),
            lp.policy_id(),
            cfg.tick_period_s,
            opts.domain_id,
            opts.discovery,
            state_path.display()
        ),
    );

    for refused in alarm.iter().chain(&shadow_refused) {
        say(LogLevel::Error, refused);
    }
    if let Some(w) = unknown_rmw {
        say(LogLevel::Warn, &w);
    }
    if let Some(w) = distro::env_mismatch(std::env::var("ROS_DISTRO").ok().as_deref()) {
        say(LogLevel::Warn, &w);
    }

    let recorder = match &opts.record {
        Some(rc) => Some(
            Recorder::new(rc.clone(), topics.clone(), &lp.snapshot(&model_hash))
                .map_err(anyhow::Error::from)?,
        ),
        None => None,
    };
    let mut inputs = input_stream(&inputs);
    let mut clock_s = match &clock {
        Some(c) => c.async_stream().boxed_local(),
        None => futures::stream::pending().boxed_local(),
    };
    let mut shutdown = std::pin::pin!(shutdown);
    let mut r = Running {
        lp,
        life: Lifecycle::Unconfigured,
        ros: Ros {
            node: &node,
            node_name: &node_name,
            say: &say,
            out,
            transition_events,
            topics,
            safe_sent: None,
            status_line: opts.status_line,
            behaviour,
        },
        schedule: Schedule::new(&cfg),
        policy: PolicyWatch::started(restoring, alarm, shared),
        persist: Persist {
            saver: Saver::spawn(state_path),
            model_hash,
            recorder,
        },
        health: Health::default(),
    };
    if cfg.autostart {
        for ask in ["configure", "activate"] {
            r.change_state(&lifecycle::Transition {
                id: 0,
                label: ask.into(),
            })
            .map_err(anyhow::Error::msg)?;
        }
    } else {
        say(
            LogLevel::Info,
            "unconfigured (autostart false): waiting for `ros2 lifecycle set` configure, \
             then activate",
        );
    }
    let sv = &lifecycle_sv;
    let mut lifecycle_requests = sv.requests();
    let mut parameters = Box::pin(parameter_sv.serve(&node, &replies));
    // Lifecycle replies on their way: a reply to a new client may wait for
    // its reader to match, and no tick waits with it.
    let mut replying = futures::stream::FuturesUnordered::new();
    loop {
        tokio::select! {
            _ = &mut shutdown => break,
            () = &mut parameters => unreachable!("the parameter services answer for ever"),
            Some(req) = lifecycle_requests.next() => {
                replying.push(r.answer_lifecycle(sv, &replies, req));
                if r.life == Lifecycle::Finalized {
                    break;
                }
            }
            Some(()) = replying.next() => {}
            Some(w) = distro_warnings.next() => (r.ros.say)(LogLevel::Warn, &w),
            Some(m) = inputs.next() => r.receive(m),
            Some(change) = changes.recv() => r.apply(change),
            skipped = r.schedule.ticker.tick(), if r.schedule.sim_time.is_none() && r.life == Lifecycle::Active => {
                r.tick(&mut changes, skipped, wall_ns());
                if opts.max_ticks.is_some_and(|m| r.lp.counters.ticks >= m) {
                    break;
                }
            }
            Some(c) = clock_s.next() => match c {
                Ok((c, _)) => {
                    r.clock(&mut changes, c.clock.as_nanos());
                    if opts.max_ticks.is_some_and(|m| r.lp.counters.ticks >= m) {
                        break;
                    }
                }
                Err(e) => tracing::debug!("undecodable /clock sample: {e:?}"),
            },
        }
    }
    // A shutdown transition has no hurry; a signal must end the node
    // within a second.
    let linger = if r.life == Lifecycle::Finalized {
        Duration::from_secs(1)
    } else {
        Duration::from_millis(250)
    };
    // A shutdown transition's reply goes out; a signal does not wait for
    // replies (the node must be gone within a second).
    if r.life == Lifecycle::Finalized {
        while replying.next().await.is_some() {}
    }
    drop(replying);
    let summary = r.stop().await;
    drop(parameters);
    leave(node, spin, linger).await;
    Ok(summary)
}

/// Runs the node's spinner (it serves the parameter services) in a task.
fn spin(node: &mut ros2_client::Node) -> Result<tokio::task::JoinHandle<()>> {
    let spinner = node
        .spinner()
        .map_err(|e| anyhow::anyhow!("spinner: {e:?}"))?;
    Ok(tokio::spawn(async move {
        if let Err(e) = spinner.spin().await {
            tracing::error!("ROS spinner stopped: {e:?}");
        }
    }))
}

/// Logs `text` to the terminal and to `/rosout`.
fn rosout(log: &impl RosoutRaw, node_name: &str, level: LogLevel, text: &str) {
    match level {
        LogLevel::Fatal | LogLevel::Error => tracing::error!("{text}"),
        LogLevel::Warn => tracing::warn!("{text}"),
        LogLevel::Info => tracing::info!("{text}"),
        LogLevel::Debug => tracing::debug!("{text}"),
    }
    log.rosout_raw(
        ros2_client::builtin_interfaces::Time::now(),
        level,
        node_name,
        text,
        file!(),
        "run",
        line!(),
    );
}

/// Leaves the graph once the last command is out: `linger` for DDS to
/// deliver it, then the spinner finishes (it holds the parameter services)
/// before the participant goes, so that peers are told we left.
async fn leave(node: ros2_client::Node, spin: tokio::task::JoinHandle<()>, linger: Duration) {
    tokio::time::sleep(linger).await;
    drop(node); // tells the spinner to stop
    // Half a second, so that the node is gone within a second of a signal.
    let _ = tokio::time::timeout(Duration::from_millis(500), spin).await;
}

/// The model the node runs (`model_config`, else the embedded one) and its
/// configuration's hash.
fn load_model(cfg: &NodeConfig) -> Result<(Model, String)> {
    let config = if cfg.model_config.is_empty() {
        ModelConfig::default()
    } else {
        ModelConfig::from_file(Path::new(&cfg.model_config))?
    };
    let hash = config.sha256();
    Ok((Model::new(config), hash))
}
