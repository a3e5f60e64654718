//! `mini-decision node`: the decision loop on ROS 2 (ros2-client over
//! RustDDS, on tokio). It subscribes to the sensor and agenda topics, ticks
//! the shared [`DecisionLoop`] every period with the wall clock, publishes
//! the action when it changes and the state every tick, serves its
//! parameters (policy swaps included) and reports diagnostics.

use super::args::RosArgs;
use super::msg;
use super::params::NodeConfig;
use crate::decision::{DecisionLoop, Input, SavedState, TickOutput, ValuePolicy};
use crate::model::{Model, ModelConfig};
use crate::policy::onnx::OnnxPolicy;
use anyhow::{Context as _, Result};
use futures::StreamExt;
use ros2_client::log::LogLevel;
use ros2_client::qos::{Durability, History, QosProfile, WhenFull};
use ros2_client::rosout::RosoutRaw;
use ros2_client::{
    Context, MessageTypeName, Name, Node, NodeName, NodeOptions, ParameterValue, Publisher,
    Subscription,
};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant, SystemTime};
use tokio::sync::mpsc;

pub const NODE_NAME: &str = "mini_decision";

/// Nanoseconds since the Unix epoch (the clock of header stamps).
pub fn now_ns() -> i64 {
    SystemTime::now()
        .duration_since(SystemTime::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as i64)
}

/// Reads and validates a policy file named by the `policy_path` parameters:
/// empty means the embedded policy; anything else must lie under
/// `models_dir`.
pub fn load_policy(cfg: &NodeConfig, path: &str) -> Result<OnnxPolicy, String> {
    if path.is_empty() {
        return OnnxPolicy::shipped().map_err(|e| e.to_string());
    }
    let dir = Path::new(&cfg.models_dir);
    let file = if Path::new(path).is_absolute() {
        PathBuf::from(path)
    } else {
        dir.join(path)
    };
    let dir_abs = dir
        .canonicalize()
        .map_err(|e| format!("models_dir {}: {e}", dir.display()))?;
    let file_abs = file
        .canonicalize()
        .map_err(|e| format!("policy {}: {e}", file.display()))?;
    if !file_abs.starts_with(&dir_abs) {
        return Err(format!(
            "policy {}: only files under models_dir {} are accepted",
            file.display(),
            dir_abs.display()
        ));
    }
    OnnxPolicy::load(&file_abs).map_err(|e| e.to_string())
}

/// Changes from the parameter services, applied by the loop between ticks.
enum Change {
    Policy(Box<OnnxPolicy>),
    Shadow(Option<Box<OnnxPolicy>>),
    /// Any other live parameter: the loop re-reads the shared config.
    Config,
}

/// Parameters that only take effect at start.
const READ_ONLY: &[&str] = &["models_dir", "model_config", "state_file"];

fn to_param(v: &serde_yaml::Value) -> ParameterValue {
    match v {
        serde_yaml::Value::Bool(b) => ParameterValue::Boolean(*b),
        serde_yaml::Value::Number(n) if n.is_i64() => {
            ParameterValue::Integer(n.as_i64().unwrap_or(0))
        }
        serde_yaml::Value::Number(n) => ParameterValue::Double(n.as_f64().unwrap_or(f64::NAN)),
        serde_yaml::Value::String(s) => ParameterValue::String(s.clone()),
        _ => ParameterValue::NotSet,
    }
}

fn to_yaml(v: &ParameterValue) -> Option<serde_yaml::Value> {
    Some(match v {
        ParameterValue::Boolean(b) => (*b).into(),
        ParameterValue::Integer(i) => (*i).into(),
        ParameterValue::Double(d) => (*d).into(),
        ParameterValue::String(s) => s.clone().into(),
        _ => return None,
    })
}

/// `cfg` with one parameter changed, validated.
fn with_param(cfg: &NodeConfig, name: &str, value: &ParameterValue) -> Result<NodeConfig, String> {
    let v = to_yaml(value).ok_or_else(|| format!("{name}: unsupported value type"))?;
    cfg.with_param(name, v).map_err(|e| e.to_string())
}

/// What the command line asks of the node.
#[derive(Clone, Debug)]
pub struct RunOptions {
    pub config: NodeConfig,
    pub ros: RosArgs,
    /// ROS_DOMAIN_ID (0 when unset).
    pub domain_id: u16,
    pub discovery: DiscoveryRange,
    /// Stop after this many ticks (tests, demos); run until a signal
    /// otherwise.
    pub max_ticks: Option<u64>,
    /// Print a one-line status every tick.
    pub status_line: bool,
    /// Record every input and output (the black-box recorder).
    pub record: Option<crate::bag::recorder::RecorderConfig>,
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

pub fn sensor_qos() -> QosProfile {
    QosProfile::subscription_default().history(History::KeepLast { depth: 5 })
}

pub fn latched_qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::TransientLocal)
        .history(History::KeepLast { depth: 1 })
}

pub fn reliable_qos(depth: usize) -> QosProfile {
    QosProfile::publisher_default().history(History::KeepLast { depth })
}

/// A topic's remapped, parsed ROS name.
fn ros_name(ros: &RosArgs, namespace: &str, name: &str) -> Result<Name> {
    let full = ros.remap(name, namespace);
    Name::parse(&full).map_err(|e| anyhow::anyhow!("topic {full}: {e:?}"))
}

/// Subscribes to `name` (remapped) of type `pkg/msg/Type`.
pub fn subscribe<D: serde::de::DeserializeOwned + 'static>(
    node: &mut Node,
    name: &Name,
    ty: (&str, &str),
    qos: QosProfile,
) -> Result<Subscription<D>> {
    let topic = node
        .create_topic(name, MessageTypeName::new(ty.0, ty.1), &qos)
        .map_err(|e| anyhow::anyhow!("topic {name:?}: {e:?}"))?;
    node.create_subscription(&topic, Some(qos))
        .map_err(|e| anyhow::anyhow!("subscribing to {name:?}: {e:?}"))
}

/// Advertises `name` (remapped) of type `pkg/msg/Type`.
pub fn advertise<D: Serialize>(
    node: &mut Node,
    name: &Name,
    ty: (&str, &str),
    qos: QosProfile,
) -> Result<Publisher<D>> {
    let topic = node
        .create_topic(name, MessageTypeName::new(ty.0, ty.1), &qos)
        .map_err(|e| anyhow::anyhow!("topic {name:?}: {e:?}"))?;
    node.create_publisher(&topic, Some(qos))
        .map_err(|e| anyhow::anyhow!("publishing {name:?}: {e:?}"))
}

pub const FACES_TYPE: (&str, &str) = ("vision_msgs", "Detection2DArray");
pub const LIGHT_TYPE: (&str, &str) = ("sensor_msgs", "Illuminance");
pub const TOUCH_TYPE: (&str, &str) = ("mini_decision_msgs", "Touch");
pub const AGENDA_TYPE: (&str, &str) = ("mini_decision_msgs", "AgendaEvent");
pub const ACTION_TYPE: (&str, &str) = ("mini_decision_msgs", "ActionCommand");
pub const STATE_TYPE: (&str, &str) = ("mini_decision_msgs", "DecisionState");
pub const DIAGNOSTICS_TYPE: (&str, &str) = ("diagnostic_msgs", "DiagnosticArray");

/// Tick latencies, for p50/p99 in diagnostics.
#[derive(Default)]
struct Latencies {
    recent: Vec<u32>,
    next: usize,
}

impl Latencies {
    fn record(&mut self, d: Duration) {
        let us = d.as_micros().min(u128::from(u32::MAX)) as u32;
        if self.recent.len() < 1024 {
            self.recent.push(us);
        } else {
            self.recent[self.next] = us;
            self.next = (self.next + 1) % 1024;
        }
    }

    fn percentile(&self, p: f64) -> u32 {
        let mut v = self.recent.clone();
        v.sort_unstable();
        v.get(((v.len() as f64 - 1.0) * p).round() as usize)
            .copied()
            .unwrap_or(0)
    }
}

struct Outputs {
    action: Publisher<msg::ActionCommand>,
    state: Publisher<msg::DecisionState>,
    diagnostics: Publisher<msg::DiagnosticArray>,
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
    let cfg = opts.config.clone();
    let model_config = if cfg.model_config.is_empty() {
        ModelConfig::default()
    } else {
        ModelConfig::from_file(Path::new(&cfg.model_config))?
    };
    let model_hash = model_config.sha256();
    let model = Model::new(model_config);
    let policy = load_policy(&cfg, &cfg.policy_path).map_err(anyhow::Error::msg)?;
    if let Some(w) = policy.model_mismatch(&model) {
        tracing::warn!("{w}");
    }
    let shadow = if cfg.shadow_policy_path.is_empty() {
        None
    } else {
        Some(load_policy(&cfg, &cfg.shadow_policy_path).map_err(anyhow::Error::msg)?)
    };

    let shared = Arc::new(Mutex::new(cfg.clone()));
    let (tx, mut changes) = mpsc::unbounded_channel::<Change>();
    let mut options = NodeOptions::new().enable_rosout(true);
    for (name, value) in cfg.flat() {
        options = options.declare_parameter(&name, to_param(&value));
    }
    let validate_cfg = shared.clone();
    let set_cfg = shared.clone();
    // Declaration validates the initial values too; read-only parameters are
    // refused only once the node runs.
    let running = Arc::new(std::sync::atomic::AtomicBool::new(false));
    let is_running = running.clone();
    let set_running = running.clone();
    options = options
        .parameter_validator(Box::new(move |name, value| {
            let started = is_running.load(std::sync::atomic::Ordering::SeqCst);
            if started && (READ_ONLY.contains(&name) || name.starts_with("topics.")) {
                return Err(format!(
                    "{name} is read at start only; restart the node to change it"
                ));
            }
            let cfg = validate_cfg.lock().expect("config lock");
            with_param(&cfg, name, value).map(|_| ())
        }))
        .parameter_set_action(Box::new(move |name, value| {
            if !set_running.load(std::sync::atomic::Ordering::SeqCst) {
                return Ok(()); // the declared initial values
            }
            let mut cfg = set_cfg.lock().expect("config lock");
            let next = with_param(&cfg, name, value)?;
            // Load (and so validate) a policy here: a refusal keeps both the
            // parameter and the running policy as they were.
            let change = match name {
                "policy_path" => Change::Policy(Box::new(load_policy(&next, &next.policy_path)?)),
                "shadow_policy_path" if next.shadow_policy_path.is_empty() => Change::Shadow(None),
                "shadow_policy_path" => Change::Shadow(Some(Box::new(load_policy(
                    &next,
                    &next.shadow_policy_path,
                )?))),
                _ => Change::Config,
            };
            *cfg = next;
            tx.send(change)
                .map_err(|_| "the node is shutting down".to_string())
        }));

    let context = context(opts.domain_id, opts.discovery)?;
    let mut node = context
        .new_node(
            NodeName::new(&namespace, &node_name)
                .map_err(|e| anyhow::anyhow!("node name {namespace}/{node_name}: {e:?}"))?,
            options,
        )
        .map_err(|e| anyhow::anyhow!("creating the node: {e:?}"))?;
    running.store(true, std::sync::atomic::Ordering::SeqCst);
    let spinner = node
        .spinner()
        .map_err(|e| anyhow::anyhow!("spinner: {e:?}"))?;
    let spin = tokio::spawn(async move {
        if let Err(e) = spinner.spin().await {
            tracing::error!("ROS spinner stopped: {e:?}");
        }
    });
    let log = node.logging_handle();
    let say = |level: LogLevel, text: &str| {
        match level {
            LogLevel::Fatal | LogLevel::Error => tracing::error!("{text}"),
            LogLevel::Warn => tracing::warn!("{text}"),
            LogLevel::Info => tracing::info!("{text}"),
            LogLevel::Debug => tracing::debug!("{text}"),
        }
        log.rosout_raw(
            ros2_client::builtin_interfaces::Time::now(),
            level,
            &node_name,
            text,
            file!(),
            "run",
            line!(),
        );
    };

    let t = &cfg.topics;
    let name = |n: &str| ros_name(&opts.ros, &namespace, n);
    let faces =
        subscribe::<msg::Detection2DArray>(&mut node, &name(&t.faces)?, FACES_TYPE, sensor_qos())?;
    let light =
        subscribe::<msg::Illuminance>(&mut node, &name(&t.light)?, LIGHT_TYPE, sensor_qos())?;
    let touch = subscribe::<msg::Touch>(&mut node, &name(&t.touch)?, TOUCH_TYPE, sensor_qos())?;
    // Agenda events must not be lost: reliable, with a queue.
    let agenda =
        subscribe::<msg::AgendaEvent>(&mut node, &name(&t.agenda)?, AGENDA_TYPE, reliable_qos(32))?;
    let out = Outputs {
        action: advertise(&mut node, &name(&t.action)?, ACTION_TYPE, latched_qos())?,
        state: advertise(&mut node, &name(&t.state)?, STATE_TYPE, reliable_qos(10))?,
        diagnostics: advertise(
            &mut node,
            &name("/diagnostics")?,
            DIAGNOSTICS_TYPE,
            reliable_qos(10),
        )?,
    };

    let mut lp = DecisionLoop::new(model, Box::new(policy), cfg.inputs(), Some(cfg.deadline()));
    lp.set_shadow(shadow.map(|s| Box::new(s) as Box<dyn ValuePolicy>));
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

    let mut recorder = match &opts.record {
        Some(rc) => Some(
            crate::bag::recorder::Recorder::new(
                rc.clone(),
                cfg.topics.clone(),
                &lp.snapshot(&model_hash),
            )
            .map_err(anyhow::Error::from)?,
        ),
        None => None,
    };
    let topics = cfg.topics.clone();
    let mut faces_s = std::pin::pin!(faces.async_stream());
    let mut light_s = std::pin::pin!(light.async_stream());
    let mut touch_s = std::pin::pin!(touch.async_stream());
    let mut agenda_s = std::pin::pin!(agenda.async_stream());
    let mut shutdown = std::pin::pin!(shutdown);
    let mut live = Live {
        ticker: Ticker::new(cfg.tick_period()),
        diag_every: Duration::from_secs_f64(cfg.diagnostics_period_s),
        save_every: cfg.save_every_ticks as u64,
    };
    let mut last_diag = Instant::now();
    let mut gaps = Gaps::default();
    let mut latencies = Latencies::default();
    let mut summary = RunSummary::default();

    loop {
        tokio::select! {
            _ = &mut shutdown => break,
            Some(r) = faces_s.next() => receive(&mut lp, recorder.as_mut(), &topics, &mut gaps, r.map(|(m, i)| (Input::Faces(m), i))),
            Some(r) = light_s.next() => receive(&mut lp, recorder.as_mut(), &topics, &mut gaps, r.map(|(m, i)| (Input::Light(m), i))),
            Some(r) = touch_s.next() => receive(&mut lp, recorder.as_mut(), &topics, &mut gaps, r.map(|(m, i)| (Input::Touch(m), i))),
            Some(r) = agenda_s.next() => receive(&mut lp, recorder.as_mut(), &topics, &mut gaps, r.map(|(m, i)| (Input::Agenda(m), i))),
            Some(change) = changes.recv() => apply(change, &mut lp, &mut live, &shared, &say),
            skipped = live.ticker.tick() => {
                // A change accepted before this tick applies to it, whichever
                // branch select! polled first.
                while let Ok(change) = changes.try_recv() {
                    apply(change, &mut lp, &mut live, &shared, &say);
                }
                if skipped > 0 {
                    lp.skipped(skipped);
                }
                let started = Instant::now();
                let tick_ns = now_ns();
                let tick = lp.tick(tick_ns);
                latencies.record(started.elapsed());
                publish(&out, &tick, &mut summary);
                if let Some(r) = recorder.as_mut() {
                    let written = tick
                        .command
                        .as_ref()
                        .map_or(Ok(()), |c| r.write(&topics.action, tick_ns, tick_ns, c))
                        .and_then(|()| r.write(&topics.state, tick_ns, tick_ns, &tick.state))
                        .and_then(|()| r.set_state(lp.snapshot(&model_hash)));
                    if let Err(e) = written {
                        say(LogLevel::Error, &format!("recording: {e}"));
                    }
                }
                if let Some(f) = &tick.fault {
                    say(LogLevel::Warn, &format!("tick {}: heuristic decided ({f})", tick.state.tick));
                }
                if opts.status_line {
                    eprint!(
                        "\rtick {:>7}  {:<16} phys {:5.1}  social {:5.1}  faults {}  rejected {}   ",
                        tick.state.tick, tick.state.action_name, tick.state.physiological_wellbeing,
                        tick.state.social_wellbeing, tick.state.policy_faults, tick.state.inputs_rejected
                    );
                }
                if lp.tick_count() % live.save_every == 0 {
                    save(&lp, &state_path, &model_hash, &say);
                }
                if last_diag.elapsed() >= live.diag_every {
                    last_diag = Instant::now();
                    release_freed_memory();
                    let d = diagnostics(&node_name, &lp, &latencies, &gaps, &tick);
                    if let Err(e) = out.diagnostics.publish(d) {
                        tracing::warn!("diagnostics not published: {e:?}");
                    }
                }
                if opts.max_ticks.is_some_and(|m| lp.counters.ticks >= m) {
                    break;
                }
            }
        }
    }
    if opts.status_line {
        eprintln!();
    }
    save(&lp, &state_path, &model_hash, &say);
    say(
        LogLevel::Info,
        &format!("stopped after {} ticks", lp.counters.ticks),
    );
    summary.ticks = lp.counters.ticks;
    summary.ticks_skipped = lp.counters.ticks_skipped;
    summary.policy_faults = lp.counters.policy_faults;
    summary.inputs_rejected = lp.inputs.rejected.total();
    summary.policy_id = lp.policy_id().to_string();
    // Let the spinner finish (it holds the parameter services) before the
    // DDS participant goes, so that peers are told we left.
    drop(node); // tells the spinner to stop
    // Half a second, so that the node is gone within a second of a signal.
    let _ = tokio::time::timeout(Duration::from_millis(500), spin).await;
    Ok(summary)
}

/// What the live parameters set in the loop itself.
struct Live {
    ticker: Ticker,
    diag_every: Duration,
    save_every: u64,
}

/// Applies a change from the parameter services, between ticks.
fn apply(
    change: Change,
    lp: &mut DecisionLoop,
    live: &mut Live,
    shared: &Mutex<NodeConfig>,
    say: &impl Fn(LogLevel, &str),
) {
    match change {
        Change::Policy(p) => {
            let (new_id, old) = (p.id().to_string(), lp.set_policy(p));
            say(
                LogLevel::Info,
                &format!("policy swapped: {} -> {new_id}", old.id()),
            );
            drop(old);
            release_freed_memory();
        }
        Change::Shadow(p) => {
            let id = p
                .as_ref()
                .map_or("none".to_string(), |p| p.id().to_string());
            lp.set_shadow(p.map(|p| p as Box<dyn ValuePolicy>));
            say(LogLevel::Info, &format!("shadow policy: {id}"));
            release_freed_memory();
        }
        Change::Config => {
            let cfg = shared.lock().expect("config lock").clone();
            lp.inputs.set_config(cfg.inputs());
            lp.set_deadline(Some(cfg.deadline()));
            live.diag_every = Duration::from_secs_f64(cfg.diagnostics_period_s);
            live.save_every = cfg.save_every_ticks as u64;
            if cfg.tick_period() != live.ticker.period() {
                // The next tick one new period from now: not at once, which
                // would run two ticks back to back when the change is
                // applied at the start of a tick.
                let next = tokio::time::Instant::now() + cfg.tick_period();
                live.ticker = Ticker::starting(next, cfg.tick_period());
            }
        }
    }
}

/// Hands the heap pages that are free back to the kernel. glibc keeps
/// them otherwise, in each thread's arena: what loading a policy frees of
/// tract's optimisation scratch, what DDS discovery churns through. About
/// 3 MB of the idle node's 10 MB of anonymous memory (measured with
/// `malloc_trim` called from gdb); it walks a few small heaps, so once per
/// diagnostics period costs nothing that matters.
fn release_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: malloc_trim only reads and updates glibc's own allocator state.
    unsafe {
        libc::malloc_trim(0);
    }
}

/// The node's tick schedule: tokio's interval with
/// `MissedTickBehavior::Skip`, so that a late tick runs once and the
/// schedule moves to the next slot (never a burst of catch-up ticks); the
/// gap between two ticks that ran says how many were skipped.
pub struct Ticker {
    interval: tokio::time::Interval,
    last: Option<tokio::time::Instant>,
}

impl Ticker {
    /// A schedule whose first tick is now.
    pub fn new(period: Duration) -> Self {
        Self::starting(tokio::time::Instant::now(), period)
    }

    /// A schedule whose first tick is at `start`.
    pub fn starting(start: tokio::time::Instant, period: Duration) -> Self {
        let mut interval = tokio::time::interval_at(start, period);
        interval.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
        Ticker {
            interval,
            last: None,
        }
    }

    pub fn period(&self) -> Duration {
        self.interval.period()
    }

    /// Waits for the next slot; returns how many slots were skipped
    /// since the previous tick.
    pub async fn tick(&mut self) -> u64 {
        let at = self.interval.tick().await;
        let skipped = self.last.map_or(0, |prev| {
            let behind = (at - prev).as_secs_f64() / self.period().as_secs_f64();
            (behind.round() as u64).saturating_sub(1)
        });
        self.last = Some(at);
        skipped
    }
}

/// Samples the node never decoded, per input topic: gaps in each writer's
/// sequence numbers. A flood overwrites the reader's history (depth 5 for
/// the sensors) faster than the loop takes from it; best-effort samples
/// also go missing on the network; an undecodable sample leaves a gap too.
#[derive(Default)]
struct Gaps {
    last: std::collections::HashMap<(usize, ros2_client::Gid), i64>,
    missed: [u64; 4],
}

impl Gaps {
    fn see(&mut self, input: &Input, info: &ros2_client::MessageInfo) {
        let topic = input.stream();
        // A restarted writer has a new GID, so a new entry. Best-effort
        // samples can arrive reordered: a late one fills no gap (it was
        // counted as missed) and does not move the mark back.
        let seq = info.sequence_number();
        let last = self
            .last
            .entry((topic, info.publisher_gid()))
            .or_insert(seq - 1);
        if seq > *last {
            self.missed[topic] += (seq - *last - 1) as u64;
            *last = seq;
        }
    }
}

fn receive<E: std::fmt::Debug>(
    lp: &mut DecisionLoop,
    recorder: Option<&mut crate::bag::recorder::Recorder>,
    topics: &super::params::Topics,
    gaps: &mut Gaps,
    r: Result<(Input, ros2_client::MessageInfo), E>,
) {
    let now = now_ns();
    match r {
        Ok((input, info)) => {
            gaps.see(&input, &info);
            // Recorded as received, whether the loop accepts it or not.
            if let Some(rec) = recorder {
                let written = match &input {
                    Input::Faces(m) => rec.write(&topics.faces, now, m.header.stamp.as_nanos(), m),
                    Input::Light(m) => rec.write(&topics.light, now, m.header.stamp.as_nanos(), m),
                    Input::Touch(m) => rec.write(&topics.touch, now, m.header.stamp.as_nanos(), m),
                    Input::Agenda(m) => {
                        rec.write(&topics.agenda, now, m.header.stamp.as_nanos(), m)
                    }
                };
                if let Err(e) = written {
                    tracing::error!("recording: {e}");
                }
            }
            if let Err(why) = lp.inputs.receive(now, &input) {
                tracing::debug!("input dropped: {why:?}");
            }
        }
        Err(e) => {
            tracing::debug!("undecodable message: {e:?}");
            lp.inputs.undecodable();
        }
    }
}

fn publish(out: &Outputs, tick: &TickOutput, summary: &mut RunSummary) {
    if let Some(cmd) = &tick.command {
        summary.commands += 1;
        if let Err(e) = out.action.publish(cmd.clone()) {
            tracing::warn!("action command not published: {e:?}");
        }
    }
    if let Err(e) = out.state.publish(tick.state.clone()) {
        tracing::warn!("decision state not published: {e:?}");
    }
}

fn diagnostics(
    node_name: &str,
    lp: &DecisionLoop,
    lat: &Latencies,
    gaps: &Gaps,
    tick: &TickOutput,
) -> msg::DiagnosticArray {
    let s = &tick.state;
    let level = if s.face_stale || s.light_stale || tick.fault.is_some() {
        msg::DiagnosticStatus::WARN
    } else {
        msg::DiagnosticStatus::OK
    };
    let kv = |k: &str, v: String| msg::KeyValue {
        key: k.into(),
        value: v,
    };
    let r = &lp.inputs.rejected;
    let message = match (s.face_stale, s.light_stale, tick.fault.is_some()) {
        (false, false, false) => "deciding".to_string(),
        (face, light, fault) => format!(
            "deciding;{}{}{}",
            if face { " faces stale" } else { "" },
            if light { " light stale" } else { "" },
            if fault { " policy fault this tick" } else { "" }
        ),
    };
    msg::DiagnosticArray {
        header: s.header.clone(),
        status: vec![msg::DiagnosticStatus {
            level,
            name: format!("{node_name}: decision loop"),
            message,
            hardware_id: "mini".into(),
            values: vec![
                kv("tick", s.tick.to_string()),
                kv("action", s.action_name.clone()),
                kv("active_policy", lp.policy_id().to_string()),
                kv("shadow_policy", lp.shadow_id().unwrap_or("").to_string()),
                kv(
                    "shadow_agreement",
                    lp.shadow_agreement()
                        .map_or(String::new(), |a| format!("{a:.3}")),
                ),
                kv("face_stale", s.face_stale.to_string()),
                kv("light_stale", s.light_stale.to_string()),
                kv("ticks_skipped", lp.counters.ticks_skipped.to_string()),
                kv("policy_faults", lp.counters.policy_faults.to_string()),
                kv("tick_latency_p50_us", lat.percentile(0.5).to_string()),
                kv("tick_latency_p99_us", lat.percentile(0.99).to_string()),
                kv("inputs_accepted", lp.inputs.accepted.to_string()),
                kv("rejected_undecodable", r.undecodable.to_string()),
                kv("rejected_bad_value", r.bad_value.to_string()),
                kv("rejected_unknown_constant", r.unknown_constant.to_string()),
                kv("rejected_future_stamp", r.future_stamp.to_string()),
                kv("rejected_out_of_order", r.out_of_order.to_string()),
                kv("rejected_queue_full", r.queue_full.to_string()),
                kv("stamp_clock_steps", lp.inputs.clock_steps.to_string()),
                kv("missed_faces", gaps.missed[0].to_string()),
                kv("missed_light", gaps.missed[1].to_string()),
                kv("missed_touch", gaps.missed[2].to_string()),
                kv("missed_agenda", gaps.missed[3].to_string()),
                kv(
                    "deficit_limit_ticks",
                    lp.counters.deficit_limit_ticks.to_string(),
                ),
            ],
        }],
    }
}

fn restore(lp: &mut DecisionLoop, path: &Path, model_hash: &str, say: &impl Fn(LogLevel, &str)) {
    match SavedState::load(path) {
        Ok(saved) => {
            if saved.model_config_sha256 != model_hash {
                say(
                    LogLevel::Warn,
                    &format!(
                        "state {} was saved under another model configuration; restoring it anyway",
                        path.display()
                    ),
                );
            }
            lp.restore(&saved);
            say(
                LogLevel::Info,
                &format!(
                    "restored state of tick {} from {}",
                    saved.tick,
                    path.display()
                ),
            );
        }
        Err(crate::decision::StateFileError::Io { source, .. })
            if source.kind() == std::io::ErrorKind::NotFound =>
        {
            say(
                LogLevel::Warn,
                &format!("no saved state at {}: fresh start", path.display()),
            );
        }
        Err(e) => say(LogLevel::Warn, &format!("{e}: fresh start")),
    }
}

fn save(lp: &DecisionLoop, path: &Path, model_hash: &str, say: &impl Fn(LogLevel, &str)) {
    if let Err(e) = lp.snapshot(model_hash).save(path) {
        say(LogLevel::Error, &format!("state not saved: {e}"));
    }
}

/// How far discovery reaches, from `ROS_AUTOMATIC_DISCOVERY_RANGE` (Iron and
/// later) or `ROS_LOCALHOST_ONLY=1` (Humble).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DiscoveryRange {
    /// Every interface (ROS's default, `SUBNET`).
    Subnet,
    /// Only the loopback interface. `OFF` is treated so too: RustDDS cannot
    /// disable discovery, and loopback is the nearest it offers.
    Localhost,
}

impl DiscoveryRange {
    pub fn from_env() -> Result<DiscoveryRange> {
        Self::parse(
            std::env::var("ROS_AUTOMATIC_DISCOVERY_RANGE")
                .ok()
                .as_deref(),
            std::env::var("ROS_LOCALHOST_ONLY").ok().as_deref(),
        )
    }

    /// The range the two variables give; the newer one wins when set.
    pub fn parse(range: Option<&str>, localhost_only: Option<&str>) -> Result<DiscoveryRange> {
        match range.unwrap_or("").trim().to_ascii_uppercase().as_str() {
            "LOCALHOST" | "OFF" => return Ok(DiscoveryRange::Localhost),
            "SUBNET" | "SYSTEM_DEFAULT" => return Ok(DiscoveryRange::Subnet),
            "" => {}
            other => anyhow::bail!(
                "ROS_AUTOMATIC_DISCOVERY_RANGE={other} is not one of SUBNET, LOCALHOST, OFF, SYSTEM_DEFAULT"
            ),
        }
        Ok(match localhost_only.map(str::trim) {
            Some("1") => DiscoveryRange::Localhost,
            _ => DiscoveryRange::Subnet,
        })
    }
}

/// A DDS participant on `domain_id`, its discovery limited as `range` says.
pub fn context(domain_id: u16, range: DiscoveryRange) -> Result<Context> {
    use ros2_client::dds::rustdds::DomainParticipantBuilder;
    let mut b = DomainParticipantBuilder::new(domain_id);
    if range == DiscoveryRange::Localhost {
        b = b.with_only_networks([std::net::IpAddr::from([127, 0, 0, 1])]);
    }
    let dp = b
        .build()
        .map_err(|e| anyhow::anyhow!("DDS participant (domain {domain_id}): {e:?}"))?;
    Context::from_domain_participant(dp)
        .map_err(|e| anyhow::anyhow!("ROS context (domain {domain_id}): {e:?}"))
}

/// Reads `ROS_DOMAIN_ID` as ROS does (unset or empty: 0).
pub fn domain_id_from_env() -> Result<u16> {
    match std::env::var("ROS_DOMAIN_ID") {
        Ok(v) if !v.trim().is_empty() => {
            let id: u16 = v
                .trim()
                .parse()
                .with_context(|| format!("ROS_DOMAIN_ID={v} is not a number"))?;
            anyhow::ensure!(id <= 232, "ROS_DOMAIN_ID={id} is out of range (0..232)");
            Ok(id)
        }
        _ => Ok(0),
    }
}

#[cfg(test)]
mod tests {
    use super::DiscoveryRange::{self, *};

    #[test]
    fn discovery_range_follows_the_ros_variables() {
        let p = |r, l| DiscoveryRange::parse(r, l).unwrap();
        assert_eq!(p(None, None), Subnet);
        assert_eq!(p(None, Some("1")), Localhost);
        assert_eq!(p(None, Some("0")), Subnet);
        assert_eq!(p(Some("localhost"), None), Localhost);
        assert_eq!(p(Some("OFF"), None), Localhost);
        assert_eq!(
            p(Some("SUBNET"), Some("1")),
            Subnet,
            "the newer variable wins"
        );
        assert_eq!(p(Some(""), Some("1")), Localhost);
        assert!(DiscoveryRange::parse(Some("galaxy"), None).is_err());
    }
}
