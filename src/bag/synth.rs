//! Synthetic sessions: what the robot's drivers would record while the
//! shipped policy runs Mini in the simulated world — face detections at
//! 16 Hz (empty arrays when no face), illuminance at ~5 Hz, touch presses,
//! agenda events. The robot's own decisions come from the same decision
//! loop that replay runs, fed the same messages, so replaying a synthetic
//! bag with the same policy reproduces them.

use super::{BagError, BagWriter, InputTopics};
use crate::decision::{DecisionLoop, Input, InputConfig, action_of_code};
use crate::model::{Action, AgendaKind, Model};
use crate::msg;
use crate::policy::Policy;
use crate::world::{SimConfig, SimWorld, World, sim::Init};
use std::io::{Seek, Write};

/// 2026-01-01T00:00:00Z: synthetic sessions start here, so that a seed
/// gives the same bytes on every run.
pub const EPOCH_NS: i64 = 1_767_225_600 * 1_000_000_000;
const TICK_NS: i64 = 500_000_000;
const FACE_NS: i64 = TICK_NS / 8; // 16 Hz, as a 15 Hz camera's jitter gives

/// What a synthetic session contained.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct SynthSummary {
    pub ticks: u64,
    pub face_messages: u64,
    pub light_messages: u64,
    pub touch_messages: u64,
    pub agenda_messages: u64,
    /// The robot's decisions, one per tick (what replay must reproduce).
    #[serde(skip)]
    pub decisions: Vec<u8>,
}

fn face(stamp: i64, k: u64) -> msg::Detection2D {
    msg::Detection2D {
        header: msg::Header::at(stamp, "camera"),
        bbox: msg::BoundingBox2D {
            center: msg::Pose2D {
                position: msg::Point2D {
                    x: 300.0 + (k % 40) as f64,
                    y: 210.0 + (k % 13) as f64,
                },
                theta: 0.0,
            },
            size_x: 110.0 + (k % 9) as f64,
            size_y: 140.0 + (k % 11) as f64,
        },
        id: "user".into(),
        ..msg::Detection2D::face(0.82 + 0.02 * (k % 7) as f64)
    }
}

/// Writes a session of `minutes` to `w`.
#[allow(clippy::too_many_arguments)]
pub fn synth<W: Write + Seek>(
    w: &mut BagWriter<W>,
    topics: &InputTopics,
    model: &Model,
    sim: SimConfig,
    policy: Box<dyn Policy>,
    inputs: InputConfig,
    minutes: f64,
    seed: u64,
) -> Result<SynthSummary, BagError> {
    w.declare_inputs(topics)?;
    let lux_full_scale = inputs.lux_full_scale;
    let mut brain = DecisionLoop::new(model.clone(), policy, inputs, None);
    let mut world = SimWorld::new(sim, seed);
    world.reset(model, Init::Ideal, Some(seed));
    let ticks = (minutes * 120.0).round().max(1.0) as u64;
    let mut s = SynthSummary::default();
    let mut events = 0u64;
    let record = |w: &mut BagWriter<W>,
                  brain: &mut DecisionLoop,
                  topic: &str,
                  t: i64,
                  input: Input|
     -> Result<(), BagError> {
        match &input {
            Input::Faces(m) => w.write(topic, t, t, m)?,
            Input::Light(m) => w.write(topic, t, t, m)?,
            Input::Touch(m) => w.write(topic, t, t, m)?,
            Input::Agenda(m) => w.write(topic, t, t, m)?,
            Input::Behaviour(m) => w.write(topic, t, t, m)?,
        }
        let _ = brain.inputs.receive(t, &input);
        Ok(())
    };
    for k in 0..ticks {
        let t = EPOCH_NS + k as i64 * TICK_NS;
        let out = brain.tick(t);
        s.decisions.push(out.state.action);
        let action = action_of_code(out.state.action).unwrap_or(Action::Wait);
        // What the world does while the robot performs the action, recorded
        // as the drivers publish it during the next half second.
        let seen = world.perceive(model, brain.state(), action);
        // Written, and heard by the robot, in receive order, as rosbag2 does.
        let mut pending: Vec<(i64, Input)> = Vec::new();
        for f in 0..8i64 {
            let ft = t + 1 + f * FACE_NS;
            let n = k * 8 + f as u64;
            let detections = if seen.face_seen {
                vec![face(ft, n)]
            } else {
                Vec::new()
            };
            let m = msg::Detection2DArray {
                header: msg::Header::at(ft, "camera"),
                detections,
            };
            pending.push((ft, Input::Faces(m)));
            s.face_messages += 1;
        }
        // Illuminance at 5 Hz: every 200 ms of session time (1 ns past the
        // slot, like the faces, so a message never lands on a tick).
        let mut lt = t.div_euclid(200_000_000) * 200_000_000;
        if lt < t {
            lt += 200_000_000;
        }
        while lt < t + TICK_NS {
            let jitter = ((lt / 200_000_000) % 5) as f64 - 2.0;
            let lux = (seen.light / 100.0 * lux_full_scale + jitter).max(0.0);
            let m = msg::Illuminance {
                header: msg::Header::at(lt + 1, "light_sensor"),
                illuminance: lux,
                variance: 0.0,
            };
            pending.push((lt + 1, Input::Light(m)));
            s.light_messages += 1;
            lt += 200_000_000;
        }
        if action == Action::RequestAffect && seen.action_succeeded {
            for (dt, pressed) in [(150_000_000, true), (350_000_000, false)] {
                let m = msg::Touch {
                    header: msg::Header::at(t + dt, "belly"),
                    sensor: msg::Touch::SENSOR_BELLY,
                    pressed,
                };
                pending.push((t + dt, Input::Touch(m)));
                s.touch_messages += 1;
            }
        }
        if let Some(ev) = seen.agenda_arrival {
            events += 1;
            let at = t + 100_000_000;
            let (kind, what) = match ev.kind {
                AgendaKind::Activity => (msg::AgendaEvent::KIND_ACTIVITY, "activity"),
                AgendaKind::Reminder => (msg::AgendaEvent::KIND_REMINDER, "reminder"),
            };
            let m = msg::AgendaEvent {
                header: msg::Header::at(at, "agenda"),
                kind,
                priority: ev.priority as u8,
                id: format!("synth-{events}"),
                text: format!("synthetic {what} #{events}"),
            };
            pending.push((at, Input::Agenda(m)));
            s.agenda_messages += 1;
        }
        pending.sort_by_key(|(at, _)| *at);
        for (at, input) in pending {
            let topic = match input {
                Input::Faces(_) => &topics.faces,
                Input::Light(_) => &topics.light,
                Input::Touch(_) => &topics.touch,
                Input::Agenda(_) => &topics.agenda,
                Input::Behaviour(_) => &topics.behaviour,
            };
            record(w, &mut brain, topic, at, input)?;
        }
    }
    s.ticks = ticks;
    Ok(s)
}
