//! `mini-decision node`: the decision loop on ROS 2 (ros2-client over
//! RustDDS, on tokio). It subscribes to the sensor and agenda topics, ticks
//! the shared [`DecisionLoop`] every period with the wall clock, publishes
//! the action when it changes and the state every tick, serves its
//! parameters (policy swaps included) and reports diagnostics. Each of
//! those lives in a module of its own; this one is the loop that joins them.

use super::args::RosArgs;
use super::dds::{
    self, DiscoveryRange, advertise, command_qos, reliable_qos, sensor_qos, subscribe,
};
use super::diagnostics::{Gaps, Latencies, diagnostics};
use super::distro;
use super::lifecycle::{self, Lifecycle};
use super::param_services::{self, Change, load_policy};
use super::params::NodeConfig;
use super::services::{self, LifecycleRequest, LifecycleServices, ParameterServices, Replies};
use super::state_file::{restore, save};
use super::ticker::{SimTick, SimTicker, Ticker};
use crate::bag::recorder::{Recorder, RecorderConfig};
use crate::clock::wall_ns;
use crate::decision::{DecisionLoop, Input, TickOutput, ValuePolicy};
use crate::model::{Model, ModelConfig};
use crate::msg::{self, Topics};
use crate::policy::onnx::OnnxPolicy;
use anyhow::Result;
use futures::StreamExt;
use ros2_client::log::LogLevel;
use ros2_client::rosout::RosoutRaw;
use ros2_client::{NodeName, Publisher};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tokio::sync::mpsc;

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

type Sub<T> = ros2_client::Subscription<T>;
type InputSubscriptions = (
    Sub<msg::Detection2DArray>,
    Sub<msg::Illuminance>,
    Sub<msg::Touch>,
    Sub<msg::AgendaEvent>,
);

/// The four input subscriptions (`t`: resolved and remapped names).
fn subscribe_inputs(node: &mut ros2_client::Node, t: &Topics) -> Result<InputSubscriptions> {
    let name = dds::parse_name;
    Ok((
        subscribe(node, &name(&t.faces)?, msg::FACES_TYPE, sensor_qos())?,
        subscribe(node, &name(&t.light)?, msg::LIGHT_TYPE, sensor_qos())?,
        // A press is an event, not a reading: touch and agenda events must
        // not be lost (reliable, with a queue).
        subscribe(node, &name(&t.touch)?, msg::TOUCH_TYPE, reliable_qos(32))?,
        subscribe(node, &name(&t.agenda)?, msg::AGENDA_TYPE, reliable_qos(32))?,
    ))
}

struct Outputs {
    action: Publisher<msg::ActionCommand>,
    state: Publisher<msg::DecisionState>,
    diagnostics: Publisher<msg::DiagnosticArray>,
}

impl Outputs {
    /// `t`: resolved and remapped names.
    fn advertise(
        node: &mut ros2_client::Node,
        t: &Topics,
        diagnostics: &ros2_client::Name,
    ) -> Result<Outputs> {
        let name = dds::parse_name;
        Ok(Outputs {
            // Latched: a behaviour layer that joins late gets the command.
            action: advertise(node, &name(&t.action)?, msg::ACTION_TYPE, command_qos())?,
            state: advertise(node, &name(&t.state)?, msg::STATE_TYPE, reliable_qos(10))?,
            diagnostics: advertise(node, diagnostics, msg::DIAGNOSTICS_TYPE, reliable_qos(10))?,
        })
    }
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
    let model_config = if cfg.model_config.is_empty() {
        ModelConfig::default()
    } else {
        ModelConfig::from_file(Path::new(&cfg.model_config))?
    };
    let model_hash = model_config.sha256();
    let model = Model::new(model_config);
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
    let discovery_ours =
        dds::dds_reader::<distro::layouts::Ours>(&context, distro::TOPIC, distro::TYPE)?;
    let discovery_other =
        dds::dds_reader::<distro::layouts::Other>(&context, distro::TOPIC, distro::TYPE)?;
    let mut node = context
        .new_node(
            NodeName::new(&namespace, &node_name)
                .map_err(|e| anyhow::anyhow!("node name {namespace}/{node_name}: {e:?}"))?,
            options,
        )
        .map_err(|e| anyhow::anyhow!("creating the node: {e:?}"))?;
    running.store(true, Ordering::SeqCst);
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

    let name = |n: &str| dds::ros_name(&opts.ros, &namespace, n);
    // Resolved in the node's namespace and remapped once: the names on the
    // graph, and in recordings.
    let topics = cfg.topics.map(|n| opts.ros.remap(n, &namespace));
    let (faces, light, touch, agenda) = subscribe_inputs(&mut node, &topics)?;
    let out = Outputs::advertise(&mut node, &topics, &name("/diagnostics")?)?;
    // Simulated time: ticks follow /clock (rclcpp's clock QoS: best effort,
    // the latest sample).
    let clock = if cfg.use_sim_time {
        let qos = dds::sensor_qos().history(ros2_client::qos::History::KeepLast { depth: 1 });
        Some(subscribe::<msg::Clock>(
            &mut node,
            &name("/clock")?,
            msg::CLOCK_TYPE,
            qos,
        )?)
    } else {
        None
    };

    let (mapping, unknown_rmw) = services::mapping_for(opts.rmw_implementation.as_deref());
    let (lifecycle_sv, transition_events) = LifecycleServices::new(&mut node, mapping)?;
    let parameter_sv = ParameterServices::new(&mut node, mapping)?;
    let replies = Replies::new(context.domain_participant(), &node);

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

    for refused in alarm.iter().chain(&shadow_refused) {
        say(LogLevel::Error, refused);
    }
    if let Some(w) = unknown_rmw {
        say(LogLevel::Warn, &w);
    }

    let recorder = match &opts.record {
        Some(rc) => Some(
            Recorder::new(rc.clone(), topics.clone(), &lp.snapshot(&model_hash))
                .map_err(anyhow::Error::from)?,
        ),
        None => None,
    };
    let mut faces_s = std::pin::pin!(faces.async_stream());
    let mut light_s = std::pin::pin!(light.async_stream());
    let mut touch_s = std::pin::pin!(touch.async_stream());
    let mut agenda_s = std::pin::pin!(agenda.async_stream());
    let mut discovery_ours = discovery_ours.async_sample_stream();
    let mut discovery_other = discovery_other.async_sample_stream();
    let mut distros = distro::DistroWatch::default();
    let mut clock_s = match &clock {
        Some(c) => c.async_stream().boxed_local(),
        None => futures::stream::pending().boxed_local(),
    };
    let mut shutdown = std::pin::pin!(shutdown);
    let mut r = Running {
        live: Live {
            ticker: Ticker::new(cfg.tick_period()),
            diag_every: Duration::from_secs_f64(cfg.diagnostics_period_s),
            save_every: cfg.save_every_ticks as u64,
        },
        lp,
        life: Lifecycle::Unconfigured,
        loaded_at_start: true,
        transition_events,
        sim_time: cfg.use_sim_time.then(|| SimTicker::new(cfg.tick_period())),
        node: &node,
        restoring,
        alarm,
        probation: None,
        recorder,
        topics,
        out,
        shared,
        state_path,
        model_hash,
        node_name: &node_name,
        status_line: opts.status_line,
        say: &say,
        last_diag: Instant::now(),
        gaps: Gaps::default(),
        latencies: Latencies::default(),
        summary: RunSummary::default(),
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
    loop {
        tokio::select! {
            _ = &mut shutdown => break,
            () = &mut parameters => unreachable!("the parameter services answer for ever"),
            Some(req) = lifecycle_requests.next() => {
                r.answer_lifecycle(sv, &replies, req).await;
                if r.life == Lifecycle::Finalized {
                    break;
                }
            }
            Some(Ok(e)) = discovery_ours.next() => {
                let who = prefix(e.sample_info().writer_guid());
                if let Some(w) = distros.ours(who, e.value()) {
                    (r.say)(LogLevel::Warn, &w);
                }
            }
            Some(Ok(e)) = discovery_other.next() => {
                let who = prefix(e.sample_info().writer_guid());
                if let Some(w) = distros.other(who, e.value()) {
                    (r.say)(LogLevel::Warn, &w);
                }
            }
            Some(m) = faces_s.next() => r.receive(m.map(|(m, i)| (Input::Faces(m), i))),
            Some(m) = light_s.next() => r.receive(m.map(|(m, i)| (Input::Light(m), i))),
            Some(m) = touch_s.next() => r.receive(m.map(|(m, i)| (Input::Touch(m), i))),
            Some(m) = agenda_s.next() => r.receive(m.map(|(m, i)| (Input::Agenda(m), i))),
            Some(change) = changes.recv() => r.apply(change),
            skipped = r.live.ticker.tick(), if r.sim_time.is_none() && r.life == Lifecycle::Active => {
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
    // The safe command was just published: give DDS time to deliver it (a
    // lost packet is repaired after a heartbeat) before the participant
    // closes. A signal must end the node within a second; a shutdown
    // transition has no such hurry.
    let linger = if r.life == Lifecycle::Finalized {
        Duration::from_secs(1)
    } else {
        Duration::from_millis(250)
    };
    let summary = r.finish();
    drop(parameters);
    tokio::time::sleep(linger).await;
    // Let the spinner finish (it holds the parameter services) before the
    // DDS participant goes, so that peers are told we left.
    drop(node); // tells the spinner to stop
    // Half a second, so that the node is gone within a second of a signal.
    let _ = tokio::time::timeout(Duration::from_millis(500), spin).await;
    Ok(summary)
}

/// The policies a configuration names, loaded and validated.
struct Loaded {
    policy: OnnxPolicy,
    shadow: Option<OnnxPolicy>,
    policy_refused: Option<String>,
    shadow_refused: Option<String>,
}

/// Loads the policies `cfg` names, at `when` (start, configure). A refused
/// file leaves the embedded policy (or no shadow), its path is cleared in
/// `cfg`, and the reason is returned; only the embedded policy failing is
/// an error.
fn load_policies(cfg: &mut NodeConfig, when: &str) -> Result<Loaded> {
    let mut policy_refused = None;
    let policy = match load_policy(cfg, &cfg.policy_path) {
        Ok(p) => p,
        Err(e) if !cfg.policy_path.is_empty() => {
            policy_refused = Some(format!(
                "policy_path {} refused at {when}: {e:#}; deciding with the embedded policy \
                 until a valid policy_path is set",
                cfg.policy_path
            ));
            cfg.policy_path.clear();
            load_policy(cfg, "")?
        }
        Err(e) => return Err(e),
    };
    let mut shadow_refused = None;
    let shadow = if cfg.shadow_policy_path.is_empty() {
        None
    } else {
        match load_policy(cfg, &cfg.shadow_policy_path) {
            Ok(p) => Some(p),
            Err(e) => {
                shadow_refused = Some(format!(
                    "shadow_policy_path {} refused at {when}: {e:#}; running without a shadow",
                    cfg.shadow_policy_path
                ));
                cfg.shadow_policy_path.clear();
                None
            }
        }
    };
    Ok(Loaded {
        policy,
        shadow,
        policy_refused,
        shadow_refused,
    })
}

/// A participant's GUID prefix.
fn prefix(writer: ros2_client::dds::rustdds::GUID) -> [u8; 12] {
    let mut p = [0; 12];
    p.copy_from_slice(&writer.to_bytes()[..12]);
    p
}

/// The running node's loop state: everything a tick, a sample or a
/// parameter change touches.
struct Running<'a> {
    lp: DecisionLoop,
    /// The lifecycle state: only an active node ticks and commands.
    life: Lifecycle,
    /// The policy was loaded (and validated) at start: the first configure
    /// uses it rather than loading it again.
    loaded_at_start: bool,
    transition_events: Publisher<lifecycle::TransitionEvent>,
    /// The schedule in simulated time (`use_sim_time`); the wall clock's
    /// `live.ticker` otherwise.
    sim_time: Option<SimTicker>,
    node: &'a ros2_client::Node,
    /// Set while the loop puts `policy_path` back after a rollback.
    restoring: Arc<AtomicBool>,
    /// A policy problem that /diagnostics reports as an error until a valid
    /// policy is swapped in.
    alarm: Option<String>,
    /// The policy swapped in last, while on probation.
    probation: Option<Probation>,
    live: Live,
    recorder: Option<Recorder>,
    topics: Topics,
    out: Outputs,
    shared: Arc<Mutex<NodeConfig>>,
    state_path: PathBuf,
    model_hash: String,
    node_name: &'a str,
    status_line: bool,
    say: &'a dyn Fn(LogLevel, &str),
    last_diag: Instant,
    gaps: Gaps,
    latencies: Latencies,
    summary: RunSummary,
}

impl Running<'_> {
    /// The receive time of a message: ROS time, simulated or the wall clock.
    fn now(&self) -> i64 {
        self.sim_time
            .as_ref()
            .map_or_else(wall_ns, SimTicker::receive_ns)
    }

    /// A `/clock` sample: the simulated time moves, and a tick runs when
    /// one is due.
    fn clock(&mut self, changes: &mut mpsc::UnboundedReceiver<Change>, ns: i64) {
        let Some(sim) = self.sim_time.as_mut() else {
            return;
        };
        match sim.advance(ns) {
            SimTick::Wait => {}
            SimTick::Tick { .. } if self.life != Lifecycle::Active => {}
            SimTick::Tick { skipped } => self.tick(changes, skipped, ns),
            SimTick::JumpedBack { by_ns } => {
                self.lp.inputs.clock_went_back(ns);
                (self.say)(
                    LogLevel::Warn,
                    &format!(
                        "/clock went back {:.3} s: the tick schedule restarts from the new time",
                        by_ns as f64 / 1e9
                    ),
                );
            }
        }
    }

    /// One tick at `tick_ns`, after `skipped` slots the clock passed.
    fn tick(&mut self, changes: &mut mpsc::UnboundedReceiver<Change>, skipped: u64, tick_ns: i64) {
        // A change accepted before this tick applies to it, whichever branch
        // select! polled first.
        while let Ok(change) = changes.try_recv() {
            self.apply(change);
        }
        self.hold_sim_time_mode();
        let say = self.say;
        if skipped > 0 {
            self.lp.skipped(skipped);
        }
        let started = Instant::now();
        let tick = self.lp.tick(tick_ns);
        self.latencies.record(started.elapsed());
        self.judge_probation(tick.state.fallback);
        publish(&self.out, &tick, &mut self.summary);
        if let Some(rec) = self.recorder.as_mut() {
            let topics = &self.topics;
            let written = tick
                .command
                .as_ref()
                .map_or(Ok(()), |c| rec.write(&topics.action, tick_ns, tick_ns, c))
                .and_then(|()| rec.write(&topics.state, tick_ns, tick_ns, &tick.state))
                .and_then(|()| rec.set_state(self.lp.snapshot(&self.model_hash)));
            if let Err(e) = written {
                say(LogLevel::Error, &format!("recording: {e}"));
            }
        }
        if let Some(f) = &tick.fault {
            say(
                LogLevel::Warn,
                &format!("tick {}: heuristic decided ({f})", tick.state.tick),
            );
        }
        if self.status_line {
            let s = &tick.state;
            eprint!(
                "\rtick {:>7}  {:<16} phys {:5.1}  social {:5.1}  faults {}  rejected {}   ",
                s.tick,
                s.action_name,
                s.physiological_wellbeing,
                s.social_wellbeing,
                s.policy_faults,
                s.inputs_rejected
            );
        }
        if self.lp.tick_count() % self.live.save_every == 0 {
            save(&self.lp, &self.state_path, &self.model_hash, &say);
        }
        if self.last_diag.elapsed() >= self.live.diag_every {
            self.last_diag = Instant::now();
            super::memory::release_freed();
            let d = diagnostics(
                self.node_name,
                &self.lp,
                &self.latencies,
                &self.gaps,
                &tick,
                self.alarm.as_deref(),
            );
            if let Err(e) = self.out.diagnostics.publish(d) {
                tracing::warn!("diagnostics not published: {e:?}");
            }
        }
    }

    /// One sample from a subscription (or the reason it did not decode).
    fn receive<E: std::fmt::Debug>(&mut self, r: Result<(Input, ros2_client::MessageInfo), E>) {
        let now = self.now();
        match r {
            Ok((input, info)) => {
                self.gaps.see(&input, &info);
                // Recorded as received, whether the loop accepts it or not.
                if let Some(rec) = self.recorder.as_mut() {
                    let t = &self.topics;
                    let written = match &input {
                        Input::Faces(m) => rec.write(&t.faces, now, m.header.stamp.as_nanos(), m),
                        Input::Light(m) => rec.write(&t.light, now, m.header.stamp.as_nanos(), m),
                        Input::Touch(m) => rec.write(&t.touch, now, m.header.stamp.as_nanos(), m),
                        Input::Agenda(m) => rec.write(&t.agenda, now, m.header.stamp.as_nanos(), m),
                    };
                    if let Err(e) = written {
                        tracing::error!("recording: {e}");
                    }
                }
                if let Err(why) = self.lp.inputs.receive(now, &input) {
                    tracing::debug!("input dropped: {why:?}");
                }
            }
            Err(e) => {
                tracing::debug!("undecodable message: {e:?}");
                self.lp.inputs.undecodable();
            }
        }
    }

    /// Applies a change from the parameter services, between ticks.
    fn apply(&mut self, change: Change) {
        let (lp, live, say) = (&mut self.lp, &mut self.live, self.say);
        match change {
            Change::Policy {
                policy,
                previous_path,
            } => {
                let (new_id, old) = (policy.id().to_string(), lp.set_policy(policy));
                say(
                    LogLevel::Info,
                    &format!("policy swapped: {} -> {new_id}", old.id()),
                );
                self.alarm = None;
                let cfg = self.shared.lock().expect("config lock").clone();
                let ticks = (cfg.policy_probation_s / cfg.tick_period_s).ceil() as u64;
                self.probation = (ticks > 0).then(|| Probation {
                    previous: old,
                    previous_path,
                    ticks_left: ticks,
                    ticks: 0,
                    fallbacks: 0,
                    max_rate: cfg.policy_max_fallback_rate,
                });
                super::memory::release_freed();
            }
            Change::Shadow(p) => {
                let id = p
                    .as_ref()
                    .map_or("none".to_string(), |p| p.id().to_string());
                lp.set_shadow(p.map(|p| p as Box<dyn ValuePolicy>));
                say(LogLevel::Info, &format!("shadow policy: {id}"));
                super::memory::release_freed();
            }
            Change::Config => {
                let cfg = self.shared.lock().expect("config lock").clone();
                lp.inputs.set_config(cfg.inputs());
                lp.set_deadline(Some(cfg.deadline()));
                live.diag_every = Duration::from_secs_f64(cfg.diagnostics_period_s);
                live.save_every = cfg.save_every_ticks as u64;
                if let Some(sim) = self.sim_time.as_mut() {
                    if cfg.tick_period() != sim.period() {
                        sim.set_period(cfg.tick_period());
                    }
                } else if cfg.tick_period() != live.ticker.period() {
                    // The next tick one new period from now: not at once,
                    // which would run two ticks back to back when the change
                    // is applied at the start of a tick.
                    let next = tokio::time::Instant::now() + cfg.tick_period();
                    live.ticker = Ticker::starting(next, cfg.tick_period());
                }
            }
        }
    }

    /// `use_sim_time` is read at start: a live change (which ros2-client's
    /// parameter store takes without asking the node) is put back.
    fn hold_sim_time_mode(&mut self) {
        let started = self.sim_time.is_some();
        let asked = self.node.get_parameter("use_sim_time");
        if asked.is_none() || asked == Some(ros2_client::ParameterValue::Boolean(started)) {
            return;
        }
        let _ = self.node.set_parameter(
            "use_sim_time",
            ros2_client::ParameterValue::Boolean(started),
        );
        (self.say)(
            LogLevel::Warn,
            &format!(
                "use_sim_time is read at start only: put back to {started}; restart the node \
                 to change it"
            ),
        );
    }

    /// Counts a tick of the policy on probation; puts the previous policy
    /// back when too many of its ticks fell back.
    fn judge_probation(&mut self, fallback: bool) {
        let Some(p) = self.probation.as_mut() else {
            return;
        };
        p.ticks += 1;
        p.fallbacks += u64::from(fallback);
        p.ticks_left = p.ticks_left.saturating_sub(1);
        let faulting =
            p.ticks >= Probation::MIN_TICKS && p.fallbacks as f64 > p.max_rate * p.ticks as f64;
        if !faulting {
            if p.ticks_left == 0 {
                self.probation = None; // passed: the previous policy goes
                super::memory::release_freed();
            }
            return;
        }
        let p = self.probation.take().expect("on probation");
        let faulty = self.lp.set_policy(p.previous);
        let why = format!(
            "policy {} rolled back to {} ({}): {} of its first {} ticks fell back to the \
             heuristic, more than policy_max_fallback_rate {}",
            faulty.id(),
            self.lp.policy_id(),
            if p.previous_path.is_empty() {
                "the embedded policy"
            } else {
                &p.previous_path
            },
            p.fallbacks,
            p.ticks,
            p.max_rate
        );
        // The parameter names the policy that decides again.
        self.restoring.store(true, Ordering::SeqCst);
        let put_back = self.node.set_parameter(
            "policy_path",
            ros2_client::ParameterValue::String(p.previous_path.clone()),
        );
        self.restoring.store(false, Ordering::SeqCst);
        if let Err(e) = put_back {
            tracing::warn!("policy_path not put back to {}: {e}", p.previous_path);
        }
        (self.say)(LogLevel::Error, &why);
        self.alarm = Some(why);
        drop(faulty);
        super::memory::release_freed();
    }

    /// A lifecycle transition asked for by `ros2 lifecycle set` (or by
    /// autostart): its callback, then the two transition events.
    /// Answers a request to the lifecycle services.
    async fn answer_lifecycle(
        &mut self,
        sv: &LifecycleServices,
        replies: &Replies,
        req: LifecycleRequest,
    ) {
        use lifecycle::*;
        match req {
            LifecycleRequest::ChangeState(id, transition) => {
                let success = match self.change_state(&transition) {
                    Ok(()) => true,
                    Err(why) => {
                        (self.say)(LogLevel::Warn, &why);
                        false
                    }
                };
                let answer = ChangeStateResponse { success };
                replies
                    .send(&sv.change_state, "change_state", id, answer)
                    .await;
            }
            LifecycleRequest::GetState(id) => {
                let answer = GetStateResponse {
                    current_state: self.life.msg(),
                };
                replies.send(&sv.get_state, "get_state", id, answer).await;
            }
            LifecycleRequest::AvailableStates(id) => {
                let answer = GetAvailableStatesResponse {
                    available_states: all_states(),
                };
                let server = &sv.get_available_states;
                replies
                    .send(server, "get_available_states", id, answer)
                    .await;
            }
            LifecycleRequest::AvailableTransitions(id) => {
                let answer = GetAvailableTransitionsResponse {
                    available_transitions: available(self.life),
                };
                let server = &sv.get_available_transitions;
                replies
                    .send(server, "get_available_transitions", id, answer)
                    .await;
            }
            LifecycleRequest::TransitionGraph(id) => {
                let answer = GetAvailableTransitionsResponse {
                    available_transitions: graph(),
                };
                let server = &sv.get_transition_graph;
                replies
                    .send(server, "get_transition_graph", id, answer)
                    .await;
            }
        }
    }

    fn change_state(&mut self, asked: &lifecycle::Transition) -> Result<(), String> {
        let step = lifecycle::step(self.life, asked)?;
        let now = self.now().max(0) as u64;
        let [into, out] = lifecycle::events(&step, now);
        self.life = step.via;
        let _ = self.transition_events.publish(into);
        match step.via {
            Lifecycle::Configuring => self.on_configure(),
            Lifecycle::Activating => {
                // The schedule starts now, and the first tick commands.
                self.live.ticker = Ticker::new(self.live.ticker.period());
                if let Some(sim) = self.sim_time.as_mut() {
                    sim.restart();
                }
                self.lp.command_again();
            }
            Lifecycle::Deactivating => self.stand_down(),
            Lifecycle::ShuttingDown if step.from == Lifecycle::Active => self.stand_down(),
            _ => save(&self.lp, &self.state_path, &self.model_hash, &self.say),
        }
        self.life = step.to;
        let _ = self.transition_events.publish(out);
        (self.say)(
            LogLevel::Info,
            &format!("lifecycle: {} -> {}", step.from.label(), step.to.label()),
        );
        Ok(())
    }

    /// configure: loads and validates the policies `policy_path` and
    /// `shadow_policy_path` name (the ones loaded at start, the first
    /// time). A refused file leaves the embedded policy (or no shadow).
    fn on_configure(&mut self) {
        if std::mem::take(&mut self.loaded_at_start) {
            return;
        }
        // A copy: the parameters keep naming the files asked for.
        let mut cfg = self.shared.lock().expect("config lock").clone();
        let (refused, shadow) = match load_policies(&mut cfg, "configure") {
            Ok(l) => {
                drop(self.lp.set_policy(Box::new(l.policy)));
                let refused = [l.policy_refused, l.shadow_refused];
                (refused.into_iter().flatten().collect(), l.shadow)
            }
            Err(e) => (vec![format!("the embedded policy: {e:#}")], None),
        };
        self.lp
            .set_shadow(shadow.map(|s| Box::new(s) as Box<dyn ValuePolicy>));
        self.probation = None;
        self.alarm = refused.first().cloned();
        for p in &refused {
            (self.say)(LogLevel::Error, p);
        }
    }

    /// Stops commanding: the safe command (no action) goes out first, then
    /// the state is saved.
    fn stand_down(&mut self) {
        let now = self.now();
        let none = msg::ActionCommand::none(
            msg::Header::at(now, ""),
            self.lp.tick_count(),
            self.lp.policy_id(),
        );
        if let Some(rec) = self.recorder.as_mut()
            && let Err(e) = rec.write(&self.topics.action, now, now, &none)
        {
            tracing::error!("recording: {e}");
        }
        if let Err(e) = self.out.action.publish(none) {
            tracing::warn!("safe command not published: {e:?}");
        }
        save(&self.lp, &self.state_path, &self.model_hash, &self.say);
    }

    /// Saves the last tick's state and says what the run did.
    fn finish(mut self) -> RunSummary {
        if self.status_line {
            eprintln!();
        }
        if self.life == Lifecycle::Active {
            // A signal: the same safe command as a shutdown transition.
            self.stand_down();
        }
        save(&self.lp, &self.state_path, &self.model_hash, &self.say);
        (self.say)(
            LogLevel::Info,
            &format!("stopped after {} ticks", self.lp.counters.ticks),
        );
        let c = &self.lp.counters;
        RunSummary {
            ticks: c.ticks,
            ticks_skipped: c.ticks_skipped,
            policy_faults: c.policy_faults,
            inputs_rejected: self.lp.inputs.rejected.total(),
            policy_id: self.lp.policy_id().to_string(),
            ..self.summary
        }
    }
}

/// A policy swapped in live, watched for its first ticks.
struct Probation {
    previous: Box<dyn ValuePolicy>,
    previous_path: String,
    ticks_left: u64,
    ticks: u64,
    fallbacks: u64,
    max_rate: f64,
}

impl Probation {
    /// Fewer ticks say too little about a rate.
    const MIN_TICKS: u64 = 20;
}

/// What the live parameters set in the loop itself.
struct Live {
    ticker: Ticker,
    diag_every: Duration,
    save_every: u64,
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
