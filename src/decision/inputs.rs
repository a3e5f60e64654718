//! The node's inputs as of a tick: the latest value of each sensor stream
//! with its receive time, touches and agenda events since the last tick.
//! Every message is checked before it is kept; a bad one is dropped and
//! counted, never allowed to stop the tick.

use crate::decision::feedback::Feedback;
use crate::model::{Action, AgendaEvent, AgendaKind, Perception, Priority, State};
use crate::msg;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// How raw sensor values become stimuli (from `config/node.yaml`).
#[derive(Clone, Debug, PartialEq)]
pub struct InputConfig {
    /// A face counts when a detection's best score reaches this.
    pub face_score_threshold: f64,
    /// A face stream silent this long counts as no face.
    pub face_timeout_ns: i64,
    /// A light stream silent this long is reported stale (its last value
    /// is kept).
    pub light_timeout_ns: i64,
    /// Lux that map to light intensity 100.
    pub lux_full_scale: f64,
    /// Header stamps further than this ahead of the clock are refused.
    pub max_future_ns: i64,
    /// Agenda events waiting beyond this are refused (a flood).
    pub agenda_queue_max: usize,
}

impl Default for InputConfig {
    fn default() -> Self {
        InputConfig {
            face_score_threshold: 0.5,
            face_timeout_ns: 1_000_000_000,
            light_timeout_ns: 5_000_000_000,
            lux_full_scale: 500.0,
            max_future_ns: 1_000_000_000,
            agenda_queue_max: 32,
        }
    }
}

/// One input message, decoded.
#[derive(Clone, Debug, PartialEq)]
pub enum Input {
    Faces(msg::Detection2DArray),
    Light(msg::Illuminance),
    Touch(msg::Touch),
    Agenda(msg::AgendaEvent),
    /// What the behaviour layer said of a command ([`Feedback`]).
    Behaviour(msg::BehaviourReport),
}

impl Input {
    /// Its stream's index among faces, light, touch, agenda and behaviour
    /// reports: where the per-stream arrays of the four sensor streams keep
    /// it.
    pub fn stream(&self) -> usize {
        match self {
            Input::Faces(_) => 0,
            Input::Light(_) => 1,
            Input::Touch(_) => 2,
            Input::Agenda(_) => AGENDA,
            Input::Behaviour(_) => AGENDA + 1,
        }
    }
}

/// Why a message was dropped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Rejection {
    /// Could not be decoded (counted by the transport).
    Undecodable,
    /// NaN, infinite or negative lux.
    BadValue,
    /// A sensor, kind or priority outside the message's constants.
    UnknownConstant,
    /// Stamped further in the future than allowed.
    FutureStamp,
    /// Stamped before the last accepted message of its sensor stream.
    OutOfOrder,
    /// The agenda queue is full.
    QueueFull,
}

/// The agenda's index among the streams (faces, light, touch, agenda).
const AGENDA: usize = 3;

/// This many messages in a row stamped before a stream's last accepted one
/// mean its publisher's clock stepped back (an NTP correction, a driver
/// restarted on another clock), not a late message: the last of them is
/// accepted and the stream's order restarts from it. Without this, a stream
/// would stay refused until its clock caught up again.
pub const CLOCK_STEP_RUN: u32 = 10;

/// Dropped-message counters, by reason.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Rejected {
    pub undecodable: u64,
    pub bad_value: u64,
    pub unknown_constant: u64,
    pub future_stamp: u64,
    pub out_of_order: u64,
    pub queue_full: u64,
}

impl Rejected {
    pub fn total(&self) -> u64 {
        self.undecodable
            + self.bad_value
            + self.unknown_constant
            + self.future_stamp
            + self.out_of_order
            + self.queue_full
    }

    pub fn count(&mut self, r: Rejection) {
        let c = match r {
            Rejection::Undecodable => &mut self.undecodable,
            Rejection::BadValue => &mut self.bad_value,
            Rejection::UnknownConstant => &mut self.unknown_constant,
            Rejection::FutureStamp => &mut self.future_stamp,
            Rejection::OutOfOrder => &mut self.out_of_order,
            Rejection::QueueFull => &mut self.queue_full,
        };
        *c += 1;
    }
}

/// A stream's latest accepted reading.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Reading<T> {
    value: T,
    received_ns: i64,
}

/// The inputs' short memory: the latest face and light readings (value and
/// receive time), what was seen since the last tick and the stamps the order
/// checks compare against. A recording's file starts with it, so a file
/// after a rotation replays exactly; a restart does not restore it (the
/// sensors are heard afresh).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InputMemory {
    pub face: Option<(bool, i64)>,
    pub light: Option<(f64, i64)>,
    pub face_since_tick: bool,
    pub touch_since_tick: bool,
    pub last_stamp: [i64; 4],
    /// Messages in a row refused as out of order, per stream. Left out of
    /// the file while all zero, so that the files of earlier versions and
    /// these read alike.
    #[serde(default, skip_serializing_if = "no_run")]
    pub out_of_order_run: [u32; 4],
    /// What the behaviour layer's reports left standing; absent while no
    /// report is expected.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub feedback: Option<Feedback>,
}

fn no_run(r: &[u32; 4]) -> bool {
    r.iter().all(|&n| n == 0)
}

/// An agenda event waiting to be offered to the model.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct QueuedEvent {
    pub kind: u8,
    pub priority: u8,
    pub id: String,
    /// As received (absent from state files written before it was kept).
    #[serde(default)]
    pub text: String,
}

impl QueuedEvent {
    pub fn event(&self) -> Option<AgendaEvent> {
        agenda_event(self.kind, self.priority)
    }
}

/// The model's event for the message constants `kind` and `priority`
/// (`AgendaEvent.KIND_*`, `PRIORITY_*`); `None` outside them.
pub fn agenda_event(kind: u8, priority: u8) -> Option<AgendaEvent> {
    let kind = match kind {
        msg::AgendaEvent::KIND_ACTIVITY => AgendaKind::Activity,
        msg::AgendaEvent::KIND_REMINDER => AgendaKind::Reminder,
        _ => return None,
    };
    let priority = match priority {
        msg::AgendaEvent::PRIORITY_LOW => Priority::Low,
        msg::AgendaEvent::PRIORITY_MODERATE => Priority::Moderate,
        msg::AgendaEvent::PRIORITY_HIGH => Priority::High,
        _ => return None,
    };
    Some(AgendaEvent { kind, priority })
}

/// Everything the inputs hold between ticks.
#[derive(Clone, Debug)]
pub struct Inputs {
    config: InputConfig,
    /// Whether the latest face message showed a face.
    face: Option<Reading<bool>>,
    /// A face was seen since the last tick (a glimpse between ticks counts).
    face_since_tick: bool,
    /// Light intensity 0..100.
    light: Option<Reading<f64>>,
    touch_since_tick: bool,
    agenda: VecDeque<QueuedEvent>,
    /// Last accepted header stamp per stream (faces, light, touch, agenda).
    last_stamp: [i64; 4],
    /// Messages in a row refused as out of order, per stream.
    out_of_order_run: [u32; 4],
    /// Times a stream's stamps were followed back after its clock stepped
    /// back ([`CLOCK_STEP_RUN`]).
    pub clock_steps: u64,
    pub rejected: Rejected,
    pub accepted: u64,
    /// What the behaviour layer said ran.
    pub feedback: Feedback,
}

/// What a tick reads from the inputs beside the perception.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Staleness {
    pub face: bool,
    pub light: bool,
}

impl Inputs {
    pub fn new(config: InputConfig) -> Self {
        Inputs {
            config,
            face: None,
            face_since_tick: false,
            light: None,
            touch_since_tick: false,
            agenda: VecDeque::new(),
            last_stamp: [i64::MIN; 4],
            out_of_order_run: [0; 4],
            clock_steps: 0,
            rejected: Rejected::default(),
            accepted: 0,
            feedback: Feedback::default(),
        }
    }

    pub fn config(&self) -> &InputConfig {
        &self.config
    }

    /// New thresholds and timeouts (live parameter changes).
    pub fn set_config(&mut self, config: InputConfig) {
        self.config = config;
    }

    /// Checks one message received at `now_ns` and keeps it, or says why not
    /// (and counts the reason).
    pub fn receive(&mut self, now_ns: i64, input: &Input) -> Result<(), Rejection> {
        let r = self.check_and_keep(now_ns, input);
        match r {
            Ok(()) => self.accepted += 1,
            Err(why) => self.rejected.count(why),
        }
        r
    }

    /// A message the transport could not decode.
    pub fn undecodable(&mut self) {
        self.rejected.count(Rejection::Undecodable);
    }

    fn check_stamp(
        &mut self,
        stream: usize,
        now_ns: i64,
        h: &msg::Header,
    ) -> Result<(), Rejection> {
        let stamp = h.stamp.as_nanos();
        // An unset stamp (zero) carries no order to check.
        if stamp == 0 {
            return Ok(());
        }
        if stamp > now_ns.saturating_add(self.config.max_future_ns) {
            return Err(Rejection::FutureStamp);
        }
        // Agenda events are reliable and must not be lost: an earlier stamp
        // (another publisher's clock) is no reason to drop one.
        if stamp < self.last_stamp[stream] && stream != AGENDA {
            self.out_of_order_run[stream] = self.out_of_order_run[stream].saturating_add(1);
            if self.out_of_order_run[stream] < CLOCK_STEP_RUN {
                return Err(Rejection::OutOfOrder);
            }
            self.clock_steps += 1;
        }
        self.out_of_order_run[stream] = 0;
        self.last_stamp[stream] = stamp;
        Ok(())
    }

    fn check_and_keep(&mut self, now_ns: i64, input: &Input) -> Result<(), Rejection> {
        match input {
            Input::Faces(m) => {
                self.check_stamp(input.stream(), now_ns, &m.header)?;
                let seen = m
                    .best_score()
                    .is_some_and(|s| s >= self.config.face_score_threshold);
                self.face = Some(Reading {
                    value: seen,
                    received_ns: now_ns,
                });
                self.face_since_tick |= seen;
            }
            Input::Light(m) => {
                if !m.illuminance.is_finite() || m.illuminance < 0.0 {
                    return Err(Rejection::BadValue);
                }
                self.check_stamp(input.stream(), now_ns, &m.header)?;
                let intensity = (100.0 * m.illuminance / self.config.lux_full_scale).min(100.0);
                self.light = Some(Reading {
                    value: intensity,
                    received_ns: now_ns,
                });
            }
            Input::Touch(m) => {
                if m.sensor > msg::Touch::SENSOR_RIGHT_SHOULDER {
                    return Err(Rejection::UnknownConstant);
                }
                self.check_stamp(input.stream(), now_ns, &m.header)?;
                self.touch_since_tick |= m.pressed;
            }
            Input::Agenda(m) => {
                let queued = QueuedEvent {
                    kind: m.kind,
                    priority: m.priority,
                    id: m.id.clone(),
                    text: m.text.clone(),
                };
                if queued.event().is_none() {
                    return Err(Rejection::UnknownConstant);
                }
                if self.agenda.len() >= self.config.agenda_queue_max {
                    return Err(Rejection::QueueFull);
                }
                self.check_stamp(input.stream(), now_ns, &m.header)?;
                self.agenda.push_back(queued);
            }
            // Written by the node itself, at the time it heard the answer.
            Input::Behaviour(m) => self
                .feedback
                .report(now_ns, m)
                .map_err(|_| Rejection::UnknownConstant)?,
        }
        Ok(())
    }

    /// Which streams are stale at `now_ns` (never heard counts as stale).
    pub fn staleness(&self, now_ns: i64) -> Staleness {
        let stale = |r: Option<i64>, timeout: i64| r.is_none_or(|t| now_ns - t > timeout);
        Staleness {
            face: stale(
                self.face.map(|r| r.received_ns),
                self.config.face_timeout_ns,
            ),
            light: stale(
                self.light.map(|r| r.received_ns),
                self.config.light_timeout_ns,
            ),
        }
    }

    /// What happened during the step that ends at `now_ns`, in which the
    /// robot performed `action` from `state`; consumes the touches and the
    /// agenda event it offers (returned as received, beside the model's
    /// perception).
    pub fn perceive(
        &mut self,
        now_ns: i64,
        state: &State,
        action: Action,
    ) -> (Perception, Option<QueuedEvent>) {
        let fresh_face = self
            .face
            .is_some_and(|r| r.value && now_ns - r.received_ns <= self.config.face_timeout_ns);
        let face_seen = fresh_face || self.face_since_tick;
        let action_succeeded = match action {
            Action::RequestAffect => self.touch_since_tick,
            Action::CallUser => face_seen,
            _ => true,
        };
        // Events the model cannot represent were refused on arrival.
        let offered = if state.agenda.is_none() {
            self.agenda.pop_front()
        } else {
            None
        };
        self.face_since_tick = false;
        self.touch_since_tick = false;
        let seen = Perception {
            face_seen,
            light: self.light.map_or(f64::NAN, |r| r.value),
            action_succeeded,
            agenda_arrival: offered.as_ref().and_then(QueuedEvent::event),
        };
        (seen, offered)
    }

    /// The clock went back to `now_ns` (simulated time restarted): the
    /// readings count as received now, so that they go stale after their
    /// timeout instead of staying fresh until the clock catches up.
    pub fn clock_went_back(&mut self, now_ns: i64) {
        if let Some(r) = self.face.as_mut() {
            r.received_ns = r.received_ns.min(now_ns);
        }
        if let Some(r) = self.light.as_mut() {
            r.received_ns = r.received_ns.min(now_ns);
        }
    }

    /// Agenda events still waiting.
    pub fn queued(&self) -> &VecDeque<QueuedEvent> {
        &self.agenda
    }

    /// The short memory a recording's file starts with ([`InputMemory`]).
    pub fn memory(&self) -> InputMemory {
        InputMemory {
            face: self.face.map(|r| (r.value, r.received_ns)),
            light: self.light.map(|r| (r.value, r.received_ns)),
            face_since_tick: self.face_since_tick,
            touch_since_tick: self.touch_since_tick,
            last_stamp: self.last_stamp,
            out_of_order_run: self.out_of_order_run,
            feedback: (self.feedback != Feedback::default()).then(|| self.feedback.clone()),
        }
    }

    /// Continues from a recorded [`InputMemory`].
    pub fn restore_memory(&mut self, m: &InputMemory) {
        self.face = m
            .face
            .map(|(value, received_ns)| Reading { value, received_ns });
        self.light = m
            .light
            .map(|(value, received_ns)| Reading { value, received_ns });
        self.face_since_tick = m.face_since_tick;
        self.touch_since_tick = m.touch_since_tick;
        self.last_stamp = m.last_stamp;
        self.out_of_order_run = m.out_of_order_run;
        self.feedback = m.feedback.clone().unwrap_or_default();
    }

    /// Restores waiting events (from a saved state).
    pub fn restore_queue(&mut self, events: Vec<QueuedEvent>) {
        self.agenda = events
            .into_iter()
            .filter(|e| e.event().is_some())
            .take(self.config.agenda_queue_max)
            .collect();
    }
}
