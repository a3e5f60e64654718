//! The running node's state, grouped by what each part serves, and the
//! work of a tick and of a received sample.

use super::RunSummary;
use super::io::{Outputs, publish};
use super::policies::PolicyWatch;
use crate::bag::recorder::Recorder;
use crate::clock::wall_ns;
use crate::decision::feedback::Availability;
use crate::decision::{DecisionLoop, Input, TickOutput};
use crate::msg::{self, Topics};
use crate::policy::Policy;
use crate::ros::behaviour::{BehaviourClient, Presence};
use crate::ros::diagnostics::{Gaps, Latencies, diagnostics};
use crate::ros::lifecycle::{self, Lifecycle};
use crate::ros::param_services::Change;
use crate::ros::params::NodeConfig;
use crate::ros::state_file::Saver;
use crate::ros::ticker::{SimTick, SimTicker, Ticker};
use ros2_client::Publisher;
use ros2_client::log::LogLevel;
use std::time::{Duration, Instant};
use tokio::sync::mpsc;

/// The running node's loop state: everything a tick, a sample or a
/// parameter change touches.
pub(super) struct Running<'a> {
    pub(super) lp: DecisionLoop,
    /// The lifecycle state: only an active node ticks and commands.
    pub(super) life: Lifecycle,
    pub(super) ros: Ros<'a>,
    pub(super) schedule: Schedule,
    pub(super) policy: PolicyWatch,
    pub(super) persist: Persist,
    pub(super) health: Health,
}

/// What the node says and publishes through.
pub(super) struct Ros<'a> {
    pub(super) node: &'a ros2_client::Node,
    pub(super) node_name: &'a str,
    /// Logs to the terminal and `/rosout`.
    pub(super) say: &'a dyn Fn(LogLevel, &str),
    pub(super) out: Outputs,
    pub(super) transition_events: Publisher<lifecycle::TransitionEvent>,
    /// Resolved and remapped, as on the graph and in recordings.
    pub(super) topics: Topics,
    /// The safe command stand_down sent, while the node does not command.
    pub(super) safe_sent: Option<msg::ActionCommand>,
    /// Print a one-line status every tick.
    pub(super) status_line: bool,
    /// The behaviour layer's action, when `behaviour_action` names one.
    pub(super) behaviour: Option<BehaviourClient>,
}

/// When ticks, saves and diagnostics are due.
pub(super) struct Schedule {
    /// The wall clock's schedule, unless `sim_time` runs.
    pub(super) ticker: Ticker,
    /// The schedule in simulated time (`use_sim_time`).
    pub(super) sim_time: Option<SimTicker>,
    pub(super) diag_every: Duration,
    pub(super) last_diag: Instant,
    pub(super) save_every: u64,
}

impl Schedule {
    pub(super) fn new(cfg: &NodeConfig) -> Self {
        Schedule {
            ticker: Ticker::new(cfg.tick_period()),
            sim_time: cfg.use_sim_time.then(|| SimTicker::new(cfg.tick_period())),
            diag_every: Duration::from_secs_f64(cfg.diagnostics_period_s),
            last_diag: Instant::now(),
            save_every: cfg.save_every_ticks as u64,
        }
    }
}

/// What outlives the process: the saved state and the recording.
pub(super) struct Persist {
    /// Periodic saves, written beside the loop.
    pub(super) saver: Saver,
    pub(super) model_hash: String,
    pub(super) recorder: Option<Recorder>,
}

/// What `/diagnostics` and the run's summary report.
#[derive(Default)]
pub(super) struct Health {
    pub(super) gaps: Gaps,
    pub(super) latencies: Latencies,
    pub(super) summary: RunSummary,
}

impl Running<'_> {
    /// The receive time of a message: ROS time, simulated or the wall clock.
    pub(super) fn now(&self) -> i64 {
        self.schedule
            .sim_time
            .as_ref()
            .map_or_else(wall_ns, SimTicker::receive_ns)
    }

    /// A `/clock` sample: the simulated time moves, and a tick runs when
    /// one is due.
    pub(super) fn clock(&mut self, changes: &mut mpsc::UnboundedReceiver<Change>, ns: i64) {
        let Some(sim) = self.schedule.sim_time.as_mut() else {
            return;
        };
        match sim.advance(ns) {
            SimTick::Wait => {}
            SimTick::Tick { .. } if self.life != Lifecycle::Active => {}
            SimTick::Tick { skipped } => self.tick(changes, skipped, ns),
            SimTick::JumpedBack { by_ns } => {
                self.lp.inputs.clock_went_back(ns);
                (self.ros.say)(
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
    pub(super) fn tick(
        &mut self,
        changes: &mut mpsc::UnboundedReceiver<Change>,
        skipped: u64,
        tick_ns: i64,
    ) {
        // A change accepted before this tick applies to it, whichever branch
        // select! polled first.
        while let Ok(change) = changes.try_recv() {
            self.apply(change);
        }
        self.hold_sim_time_mode();
        let say = self.ros.say;
        if skipped > 0 {
            self.lp.skipped(skipped);
        }
        self.behaviour_reports(tick_ns);
        let started = Instant::now();
        let tick = self.lp.tick(tick_ns);
        self.health.latencies.record(started.elapsed());
        self.policy.judge(
            tick.state.fallback,
            &mut self.lp,
            self.ros.node,
            self.ros.say,
        );
        publish(&self.ros.out, &tick, &mut self.health.summary);
        if let (Some(b), Some(cmd)) = (self.ros.behaviour.as_mut(), &tick.command) {
            b.command(cmd);
        }
        self.record_tick(&tick, tick_ns);
        if let Some(f) = &tick.fault {
            say(
                LogLevel::Warn,
                &format!("tick {}: heuristic decided ({f})", tick.state.tick),
            );
        }
        if self.ros.status_line {
            status_line(&tick.state);
        }
        self.save_and_report(&tick);
    }

    /// What the behaviour layer said since the last tick, taken (and
    /// recorded, and published) at `now` so that it counts for the tick
    /// about to run, in replay too.
    fn behaviour_reports(&mut self, now: i64) {
        let Some(b) = self.ros.behaviour.as_mut() else {
            return;
        };
        let (reports, presence) = b.poll();
        let say = self.ros.say;
        match presence {
            Some(Presence::Found) => {
                say(
                    LogLevel::Info,
                    &format!("behaviour action {}: server found", b.name),
                );
            }
            Some(Presence::Lost(silent)) => say(
                LogLevel::Warn,
                &format!(
                    "behaviour action {}: the server stopped answering ({:.1} s while a goal ran): \
                     no behaviour runs; the current decision goes to the next server that answers",
                    b.name,
                    silent.as_secs_f64()
                ),
            ),
            Some(Presence::Back(after)) => say(
                LogLevel::Info,
                &format!(
                    "behaviour action {}: a server answers again after {:.1} s; the current decision is sent to it",
                    b.name,
                    after.as_secs_f64()
                ),
            ),
            None => {}
        }
        for mut r in reports {
            r.header = msg::Header::at(now, "");
            if let Some(p) = &self.ros.out.behaviour
                && let Err(e) = p.publish(r.clone())
            {
                tracing::warn!("behaviour report not published: {e:?}");
            }
            if let Some(rec) = self.persist.recorder.as_mut()
                && let Err(e) = rec.write(&self.ros.topics.behaviour, now, now, &r)
            {
                tracing::error!("recording: {e}");
            }
            let failed = matches!(
                r.status,
                msg::BehaviourReport::STATUS_REFUSED | msg::BehaviourReport::STATUS_ABORTED
            );
            let action = crate::decision::action_of_code(r.action);
            let what = (r.action_name.clone(), r.tick, r.status, r.message.clone());
            if let Err(why) = self.lp.inputs.receive(now, &Input::Behaviour(r)) {
                tracing::debug!("behaviour report dropped: {why:?}");
            } else if failed {
                // Said at info: each failure puts the behaviour aside for
                // longer; one that keeps failing is said once, below.
                let (name, tick, status, message) = what;
                let aside = action
                    .and_then(|a| self.lp.inputs.feedback.aside().until(a))
                    .map_or(String::new(), |until| {
                        format!("; not asked again for {:.0} s", (until - now) as f64 / 1e9)
                    });
                let verb = if status == msg::BehaviourReport::STATUS_REFUSED {
                    "refused"
                } else {
                    "aborted"
                };
                say(
                    LogLevel::Info,
                    &format!("behaviour {name} (tick {tick}) {verb}: {message}{aside}"),
                );
            }
        }
        for change in self.lp.inputs.feedback.take_changes() {
            match change {
                Availability::Lost(u) => say(
                    LogLevel::Warn,
                    &format!(
                        "behaviour {} is unavailable: {} failures in a row ({}); asked again in {:.0} s, \
                         then ever more rarely (up to every {:.0} s) until it runs",
                        u.action,
                        u.failures,
                        u.reason,
                        u.aside_ns as f64 / 1e9,
                        crate::policy::aside::LONGEST_NS as f64 / 1e9
                    ),
                ),
                Availability::Back(a) => say(
                    LogLevel::Info,
                    &format!("behaviour {a} is available again: it ran"),
                ),
            }
        }
    }

    /// The tick's outputs into the black-box recording, if one runs.
    fn record_tick(&mut self, tick: &TickOutput, tick_ns: i64) {
        let Some(rec) = self.persist.recorder.as_mut() else {
            return;
        };
        let topics = &self.ros.topics;
        let written = tick
            .command
            .as_ref()
            .map_or(Ok(()), |c| rec.write(&topics.action, tick_ns, tick_ns, c))
            .and_then(|()| rec.write(&topics.state, tick_ns, tick_ns, &tick.state))
            .and_then(|()| rec.set_state(self.lp.snapshot(&self.persist.model_hash)));
        if let Err(e) = written {
            (self.ros.say)(LogLevel::Error, &format!("recording: {e}"));
        }
    }

    /// The periodic save and `/diagnostics`, when due.
    fn save_and_report(&mut self, tick: &TickOutput) {
        let say = self.ros.say;
        if self.lp.tick_count() % self.schedule.save_every == 0 {
            self.persist.saver.save(&self.lp, &self.persist.model_hash);
        }
        if let Some(why) = self.persist.saver.take_failure() {
            say(LogLevel::Error, &format!("state not saved: {why}"));
        }
        if self.schedule.last_diag.elapsed() >= self.schedule.diag_every {
            self.schedule.last_diag = Instant::now();
            crate::ros::memory::release_freed();
            let d = diagnostics(
                self.ros.node_name,
                &self.lp,
                &self.health.latencies,
                &self.health.gaps,
                tick,
                self.policy.alarm.as_deref(),
                self.ros.behaviour.as_ref().map(|b| b.ready),
            );
            if let Err(e) = self.ros.out.diagnostics.publish(d) {
                tracing::warn!("diagnostics not published: {e:?}");
            }
        }
    }

    /// One sample from a subscription (or the reason it did not decode).
    pub(super) fn receive<E: std::fmt::Debug>(
        &mut self,
        r: Result<(Input, ros2_client::MessageInfo), E>,
    ) {
        let now = self.now();
        match r {
            Ok((input, info)) => {
                self.health.gaps.see(&input, &info);
                // Recorded as received, whether the loop accepts it or not.
                if let Some(rec) = self.persist.recorder.as_mut() {
                    let t = &self.ros.topics;
                    let written = match &input {
                        Input::Faces(m) => rec.write(&t.faces, now, m.header.stamp.as_nanos(), m),
                        Input::Light(m) => rec.write(&t.light, now, m.header.stamp.as_nanos(), m),
                        Input::Touch(m) => rec.write(&t.touch, now, m.header.stamp.as_nanos(), m),
                        Input::Agenda(m) => rec.write(&t.agenda, now, m.header.stamp.as_nanos(), m),
                        Input::Behaviour(m) => rec.write(&t.behaviour, now, now, m),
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
    /// `use_sim_time` is read at start: a live change (which ros2-client's
    /// parameter store takes without asking the node) is put back.
    fn hold_sim_time_mode(&mut self) {
        let started = self.schedule.sim_time.is_some();
        let asked = self.ros.node.get_parameter("use_sim_time");
        if asked.is_none() || asked == Some(ros2_client::ParameterValue::Boolean(started)) {
            return;
        }
        let _ = self.ros.node.set_parameter(
            "use_sim_time",
            ros2_client::ParameterValue::Boolean(started),
        );
        (self.ros.say)(
            LogLevel::Warn,
            &format!(
                "use_sim_time is read at start only: put back to {started}; restart the node \
                 to change it"
            ),
        );
    }

    /// Ends the run: stands down if active (a signal: the same safe command
    /// as a shutdown), sends the safe command once more, saves the state.
    pub(super) async fn stop(mut self) -> RunSummary {
        if self.life == Lifecycle::Active {
            self.stand_down();
        }
        // The safe command goes out a second time before the participant
        // closes: a first sample lost on the wire was at times never repaired
        // in time (the lifecycle test lost it in 3 runs of 5 on a loaded 2-core
        // machine, even with 2 s to go; 0 in 16 with the second write).
        let resend = if self.life == Lifecycle::Finalized {
            Duration::from_millis(500)
        } else {
            Duration::from_millis(100)
        };
        if let Some(none) = self.ros.safe_sent.take() {
            tokio::time::sleep(resend).await;
            if let Err(e) = self.ros.out.action.publish(none) {
                tracing::warn!("safe command not published: {e:?}");
            }
        }
        self.finish()
    }

    /// Saves the last tick's state and says what the run did.
    fn finish(self) -> RunSummary {
        if self.ros.status_line {
            eprintln!();
        }
        if let Err(e) = self
            .persist
            .saver
            .finish(&self.lp, &self.persist.model_hash)
        {
            (self.ros.say)(LogLevel::Error, &format!("state not saved: {e}"));
        }
        (self.ros.say)(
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
            ..self.health.summary
        }
    }
}

/// The live status line, rewritten in place each tick.
fn status_line(s: &msg::DecisionState) {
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

impl Running<'_> {
    /// A change from the parameter services, between ticks.
    pub(super) fn apply(&mut self, change: Change) {
        let (lp, say) = (&mut self.lp, self.ros.say);
        match change {
            Change::Policy {
                policy,
                previous_path,
            } => {
                let (new_id, old) = (policy.id().to_string(), lp.set_policy(policy));
                say(
                    LogLevel::Info,
                    &format!("policy swapped: {} -> {new_id}", old.name()),
                );
                self.policy.swapped(old, previous_path);
                crate::ros::memory::release_freed();
            }
            Change::Shadow(p) => {
                let id = p
                    .as_ref()
                    .map_or("none".to_string(), |p| p.id().to_string());
                lp.set_shadow(p.map(|p| p as Box<dyn Policy>));
                say(LogLevel::Info, &format!("shadow policy: {id}"));
                crate::ros::memory::release_freed();
            }
            Change::Config => {
                let cfg = self.policy.shared.lock().expect("config lock").clone();
                lp.inputs.set_config(cfg.inputs());
                self.unavailable_changed(&cfg.unavailable());
                let (lp, schedule) = (&mut self.lp, &mut self.schedule);
                lp.set_deadline(Some(cfg.deadline()));
                schedule.diag_every = Duration::from_secs_f64(cfg.diagnostics_period_s);
                schedule.save_every = cfg.save_every_ticks as u64;
                if let Some(sim) = schedule.sim_time.as_mut() {
                    if cfg.tick_period() != sim.period() {
                        sim.set_period(cfg.tick_period());
                    }
                } else if cfg.tick_period() != schedule.ticker.period() {
                    // The next tick one new period from now: not at once,
                    // which would run two ticks back to back when the change
                    // is applied at the start of a tick.
                    let next = tokio::time::Instant::now() + cfg.tick_period();
                    schedule.ticker = Ticker::starting(next, cfg.tick_period());
                }
            }
        }
    }

    /// `unavailable_behaviours` as set now: when it changed, said, and the
    /// recording starts a new file from the loop's state with it, so that
    /// each file still replays to the live decisions.
    fn unavailable_changed(&mut self, set: &[crate::model::Action]) {
        let before = self.lp.inputs.feedback.aside().configured().to_vec();
        self.lp.inputs.feedback.set_unavailable(set);
        let now = self.lp.inputs.feedback.aside().configured().to_vec();
        if now == before {
            return;
        }
        let names: Vec<&str> = now.iter().map(|a| a.name()).collect();
        (self.ros.say)(
            LogLevel::Info,
            &format!("unavailable behaviours: [{}]", names.join(", ")),
        );
        if let Some(rec) = self.persist.recorder.as_mut()
            && let Err(e) = rec.restart_from(self.lp.snapshot(&self.persist.model_hash))
        {
            (self.ros.say)(LogLevel::Error, &format!("recording: {e}"));
        }
    }
}
