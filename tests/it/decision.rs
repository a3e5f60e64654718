//! The decision loop shared by the node and replay: inputs, faults,
//! commands, shadow policies and the saved state.

use mini_decision::decision::*;
use mini_decision::model::{Action, Model, ModelConfig};
use mini_decision::msg;
use mini_decision::policy::onnx::OnnxPolicy;
use mini_decision::policy::{Decision, Heuristic, Policy, PolicyError, Situation, greedy};
use std::time::Duration;

const S: i64 = 1_000_000_000;

fn model() -> Model {
    Model::new(ModelConfig::default())
}

/// Prefers one action, or answers with a fixed problem.
struct Fixed {
    id: String,
    answer: Result<[f32; Action::COUNT], String>,
    delay: Duration,
}

fn prefers(a: Action) -> Box<Fixed> {
    let mut v = [0.0; Action::COUNT];
    v[a.index()] = 1.0;
    Box::new(Fixed {
        id: format!("prefers-{a}"),
        answer: Ok(v),
        delay: Duration::ZERO,
    })
}

impl Policy for Fixed {
    fn name(&self) -> &str {
        &self.id
    }
    fn decide(&mut self, _: Situation<'_>) -> Result<Decision, PolicyError> {
        std::thread::sleep(self.delay);
        let values = self.answer.clone().map_err(|problem| PolicyError {
            origin: self.id.clone(),
            problem,
        })?;
        Ok(Decision {
            action: Action::ALL[greedy(&values)],
            values: Some(values),
        })
    }
}

fn looped(policy: Box<dyn Policy>) -> DecisionLoop {
    DecisionLoop::new(model(), policy, InputConfig::default(), None)
}

fn faces(score: f64, stamp_ns: i64) -> Input {
    Input::Faces(msg::Detection2DArray {
        header: msg::Header::at(stamp_ns, "camera"),
        detections: vec![msg::Detection2D::face(score)],
    })
}

fn lux(v: f64, stamp_ns: i64) -> Input {
    Input::Light(msg::Illuminance {
        header: msg::Header::at(stamp_ns, "light"),
        illuminance: v,
        variance: 0.0,
    })
}

fn agenda(kind: u8, priority: u8) -> Input {
    Input::Agenda(msg::AgendaEvent {
        kind,
        priority,
        id: "e1".into(),
        ..Default::default()
    })
}

#[test]
fn the_first_tick_commands_and_later_ones_only_on_change() {
    let mut l = looped(prefers(Action::Talk));
    let t1 = l.tick(0);
    let c = t1.command.expect("first tick sends a command");
    assert_eq!(
        (c.action, c.action_name.as_str(), c.tick),
        (action_code(Action::Talk), "talk", 1)
    );
    assert_eq!(c.policy_id, "prefers-talk");
    assert_eq!(c.action_values.len(), 10);
    assert!(!c.fallback);
    assert!(l.tick(S / 2).command.is_none());
    l.set_policy(prefers(Action::Sleep));
    let t3 = l.tick(S);
    assert_eq!(t3.command.unwrap().action, action_code(Action::Sleep));
    assert_eq!(t3.state.tick, 3);
    assert_eq!(t3.state.action_name, "sleep");
}

#[test]
fn a_nan_an_error_or_an_overrun_falls_back_to_the_heuristic() {
    let m = model();
    let mut heuristic = Heuristic::new(&m);
    let cases: Vec<(Box<dyn Policy>, Option<Duration>, &str)> = vec![
        (
            Box::new(Fixed {
                id: "nan".into(),
                answer: Ok([f32::NAN; 10]),
                delay: Duration::ZERO,
            }),
            None,
            "non-finite",
        ),
        (
            Box::new(Fixed {
                id: "broken".into(),
                answer: Err("inference failed: boom".into()),
                delay: Duration::ZERO,
            }),
            None,
            "boom",
        ),
        (
            Box::new(Fixed {
                id: "slow".into(),
                answer: Ok([0.0; 10]),
                delay: Duration::from_millis(30),
            }),
            Some(Duration::from_millis(1)),
            "deadline",
        ),
    ];
    for (policy, deadline, why) in cases {
        let mut l = DecisionLoop::new(model(), policy, InputConfig::default(), deadline);
        for k in 0..3 {
            let out = l.tick(k * S / 2);
            // The tick decided on the state it had just stepped to.
            let obs = m.observe(l.state(), &m.derive(l.state()));
            assert!(
                out.fault.as_deref().unwrap().contains(why),
                "{:?}",
                out.fault
            );
            assert!(out.state.fallback);
            assert_eq!(out.state.policy_id, HEURISTIC_ID);
            assert_eq!(out.state.action, action_code(heuristic.act(&obs)));
            assert_eq!(out.state.policy_faults, k as u64 + 1);
        }
    }
}

/// Replay of a tick on which the live node fell back (an overrun replay
/// cannot see): the heuristic decides that tick, and only that one.
#[test]
fn a_forced_fallback_decides_one_tick_with_the_heuristic() {
    let m = model();
    let mut heuristic = Heuristic::new(&m);
    // A policy that waits, where the heuristic (from the ideal state) would not.
    let mut l = looped(prefers(Action::Wait));
    assert_eq!(l.tick(0).state.action, action_code(Action::Wait));
    l.force_fallback("the live node fell back at this tick");
    let out = l.tick(S / 2);
    let obs = m.observe(l.state(), &m.derive(l.state()));
    assert!(out.state.fallback);
    assert_eq!(out.state.action, action_code(heuristic.act(&obs)));
    assert_eq!(out.state.policy_faults, 1);
    assert!(out.fault.unwrap().contains("live node fell back"));
    let next = l.tick(S);
    assert!(!next.state.fallback);
    assert_eq!(next.state.action, action_code(Action::Wait));
}

#[test]
fn bad_messages_are_dropped_counted_and_the_tick_goes_on() {
    let mut l = looped(prefers(Action::Wait));
    let now = 100 * S;
    let mut bad = vec![
        lux(f64::NAN, now),
        lux(-3.0, now),
        lux(f64::INFINITY, now),
        Input::Touch(msg::Touch {
            sensor: 7,
            pressed: true,
            ..Default::default()
        }),
        agenda(9, 1),
        agenda(1, 0),
        faces(0.9, now + 10 * S),
    ];
    let expected = [
        Rejection::BadValue,
        Rejection::BadValue,
        Rejection::BadValue,
        Rejection::UnknownConstant,
        Rejection::UnknownConstant,
        Rejection::UnknownConstant,
        Rejection::FutureStamp,
    ];
    for (input, why) in bad.drain(..).zip(expected) {
        assert_eq!(l.inputs.receive(now, &input), Err(why));
    }
    // Out of order: an older stamp after a newer one on the same stream.
    assert_eq!(l.inputs.receive(now, &lux(200.0, now)), Ok(()));
    assert_eq!(
        l.inputs.receive(now, &lux(200.0, now - S)),
        Err(Rejection::OutOfOrder)
    );
    l.inputs.undecodable();
    let out = l.tick(now);
    assert_eq!(out.state.inputs_rejected, 9);
    assert_eq!(l.inputs.rejected.bad_value, 3);
    assert_eq!(l.inputs.rejected.undecodable, 1);
    assert!(out.command.is_some());
}

#[test]
fn a_stream_whose_clock_steps_back_is_followed_after_a_run_of_refusals() {
    use mini_decision::decision::inputs::CLOCK_STEP_RUN;
    let mut l = looped(prefers(Action::Wait));
    let now = 1_000 * S;
    assert_eq!(l.inputs.receive(now, &lux(100.0, now)), Ok(()));
    // One late message is refused, and the next in order is taken.
    assert_eq!(
        l.inputs.receive(now, &lux(100.0, now - S)),
        Err(Rejection::OutOfOrder)
    );
    assert_eq!(l.inputs.receive(now, &lux(100.0, now + 1)), Ok(()));
    // The publisher's clock goes back a minute: refused until the run says
    // it is the clock, then followed from there.
    let back = now - 60 * S;
    for k in 1..CLOCK_STEP_RUN as i64 {
        assert_eq!(
            l.inputs.receive(now, &lux(200.0, back + k)),
            Err(Rejection::OutOfOrder),
            "message {k}"
        );
    }
    assert_eq!(
        l.inputs
            .receive(now, &lux(300.0, back + CLOCK_STEP_RUN as i64)),
        Ok(())
    );
    assert_eq!(l.inputs.clock_steps, 1);
    assert_eq!(l.inputs.receive(now, &lux(400.0, back + S)), Ok(()));
    assert_eq!(
        l.inputs.memory().light,
        Some((80.0, now)),
        "400 lux: the stream is live again"
    );
    assert_eq!(
        l.inputs.rejected.out_of_order, CLOCK_STEP_RUN as u64,
        "the late one and the run before the step"
    );
}

#[test]
fn a_flood_of_agenda_events_is_capped() {
    let mut l = looped(prefers(Action::Wait));
    let cap = InputConfig::default().agenda_queue_max;
    let mut refused = 0;
    for _ in 0..cap + 10 {
        if l.inputs.receive(0, &agenda(1, 2)) == Err(Rejection::QueueFull) {
            refused += 1;
        }
    }
    assert_eq!(refused, 10);
    let out = l.tick(0);
    assert_eq!(out.state.agenda_queued, cap as u32);
}

#[test]
fn faces_time_out_and_light_goes_stale_but_is_kept() {
    let m = model();
    let mut l = looped(prefers(Action::Wait));
    l.tick(0);
    l.inputs.receive(0, &lux(400.0, 0)).unwrap();
    l.inputs.receive(0, &faces(0.9, 0)).unwrap();
    let out = l.tick(S / 2);
    assert!(!out.state.face_stale && !out.state.light_stale);
    assert_eq!(out.state.light, 80.0, "400 lux of a 500 lux full scale");
    let user_after_face = out.state.user;
    assert!(
        user_after_face > 0.0,
        "a fresh face raises the user intensity"
    );
    // Silence: 10 s later the face stream has timed out, light is stale.
    let mut user = user_after_face;
    for k in 2..22 {
        let out = l.tick(k * S / 2);
        if k * S / 2 > S {
            assert!(out.state.face_stale);
            assert!(out.state.user <= user, "no face: the user fades");
        }
        user = out.state.user;
    }
    let out = l.tick(11 * S);
    assert!(out.state.light_stale);
    assert_eq!(out.state.light, 80.0, "a stale light keeps its value");
    let _ = m;
}

#[test]
fn a_touch_during_request_affect_is_the_affect() {
    let m = model();
    let mut inputs = Inputs::new(InputConfig::default());
    let state = m.ideal_state();
    assert!(
        !inputs
            .perceive(0, &state, Action::RequestAffect)
            .0
            .action_succeeded
    );
    inputs
        .receive(
            0,
            &Input::Touch(msg::Touch {
                sensor: msg::Touch::SENSOR_BELLY,
                pressed: true,
                ..Default::default()
            }),
        )
        .unwrap();
    assert!(
        inputs
            .perceive(S, &state, Action::RequestAffect)
            .0
            .action_succeeded
    );
    // Consumed by that tick.
    assert!(
        !inputs
            .perceive(2 * S, &state, Action::RequestAffect)
            .0
            .action_succeeded
    );
    assert!(
        inputs
            .perceive(2 * S, &state, Action::Talk)
            .0
            .action_succeeded
    );
}

/// The behaviour layer must know which reminder to say: the command names
/// the event it serves, and a second event served by the same action is a
/// command of its own.
#[test]
fn a_command_carries_the_agenda_event_it_serves() {
    let mut l = looped(prefers(Action::TellReminder));
    let reminder = |id: &str, text: &str| {
        Input::Agenda(msg::AgendaEvent {
            kind: msg::AgendaEvent::KIND_REMINDER,
            priority: msg::AgendaEvent::PRIORITY_HIGH,
            id: id.into(),
            text: text.into(),
            ..Default::default()
        })
    };
    l.inputs
        .receive(0, &reminder("r1", "take your pills"))
        .unwrap();
    l.inputs.receive(0, &reminder("r2", "call Ana")).unwrap();
    let served = |c: Option<msg::ActionCommand>| {
        let c = c.expect("a command");
        assert_eq!(c.action, msg::ActionCommand::ACTION_TELL_REMINDER);
        (c.agenda_id, c.agenda_kind, c.agenda_priority, c.agenda_text)
    };
    let none = (String::new(), 0, 0, String::new());
    // Nothing pending yet: a reminder with nothing to tell.
    assert_eq!(served(l.tick(0).command), none);
    let r1 = ("r1".to_string(), 2, 3, "take your pills".to_string());
    assert_eq!(served(l.tick(S / 2).command), r1);
    // Told: nothing pending for one tick, then the next reminder.
    assert_eq!(served(l.tick(S).command), none);
    let out = l.tick(3 * S / 2);
    assert_eq!(served(out.command), ("r2".into(), 2, 3, "call Ana".into()));
    // A restart keeps the pending event as received.
    let saved = l.snapshot("hash");
    assert_eq!(saved.agenda.as_ref().unwrap().text, "call Ana");
    let mut again = looped(prefers(Action::TellReminder));
    again.restore(&saved);
    assert_eq!(again.snapshot("hash").agenda, saved.agenda);
}

/// A command in a zeroed message is no command.
#[test]
fn a_zeroed_command_is_no_action() {
    let c = msg::ActionCommand::default();
    assert_eq!(c.action, msg::ActionCommand::ACTION_NONE);
    assert_eq!(action_of_code(c.action), None);
    let none = msg::ActionCommand::none(msg::Header::default(), 7, "p");
    assert_eq!(
        (none.action, none.action_name.as_str(), none.tick),
        (0, "none", 7)
    );
}

#[test]
fn agenda_events_wait_while_one_is_pending() {
    let mut l = looped(prefers(Action::Wait));
    l.inputs.receive(0, &agenda(1, 3)).unwrap();
    l.inputs.receive(0, &agenda(2, 1)).unwrap();
    l.tick(0);
    let out = l.tick(S / 2);
    assert_eq!((out.state.agenda_kind, out.state.agenda_priority), (1, 3));
    assert_eq!(out.state.agenda_queued, 1);
    let out = l.tick(S);
    assert_eq!(
        out.state.agenda_kind, 1,
        "waiting never serves the activity"
    );
    assert_eq!(out.state.agenda_queued, 1);
}

#[test]
fn a_shadow_policy_is_compared_and_never_acts() {
    let mut l = looped(prefers(Action::Talk));
    l.set_shadow(Some(prefers(Action::Sleep)));
    for k in 0..4 {
        let out = l.tick(k * S / 2);
        assert_eq!(out.state.action_name, "talk");
        assert_eq!(out.state.shadow_action, action_code(Action::Sleep));
        assert_eq!(out.state.shadow_policy_id, "prefers-sleep");
    }
    assert_eq!(l.shadow_agreement(), Some(0.0));
    l.set_shadow(Some(prefers(Action::Talk)));
    l.tick(2 * S);
    assert_eq!(l.shadow_agreement(), Some(1.0));
    // Ticks the heuristic decided are not the active policy's: not compared.
    let mut l = looped(Box::new(Fixed {
        id: "broken".into(),
        answer: Err("inference failed".into()),
        delay: Duration::ZERO,
    }));
    l.set_shadow(Some(prefers(Action::Talk)));
    for k in 0..3 {
        assert!(l.tick(k * S / 2).state.fallback);
    }
    assert_eq!(l.shadow_agreement(), None, "nothing to compare yet");
}

#[test]
fn the_same_messages_give_the_same_decisions() {
    let policy = || Box::new(OnnxPolicy::shipped().unwrap()) as Box<dyn Policy>;
    let run = || {
        let mut l = looped(policy());
        let mut outs = Vec::new();
        for k in 0..400i64 {
            let now = k * S / 2;
            if k % 3 == 0 {
                l.inputs
                    .receive(now, &faces(if k % 60 < 30 { 0.9 } else { 0.1 }, now))
                    .ok();
            }
            if k % 10 == 0 {
                l.inputs
                    .receive(now, &lux(if k % 200 < 100 { 300.0 } else { 10.0 }, now))
                    .ok();
            }
            if k % 50 == 0 {
                l.inputs
                    .receive(now, &agenda(1 + (k as u8 / 50) % 2, 2))
                    .ok();
            }
            outs.push(l.tick(now));
        }
        outs
    };
    let a = run();
    assert_eq!(a, run());
    let actions: std::collections::BTreeSet<u8> = a.iter().map(|o| o.state.action).collect();
    assert!(
        actions.len() >= 3,
        "the policy reacts to its inputs: {actions:?}"
    );
}

#[test]
fn the_state_survives_a_restart() {
    let dir = std::env::temp_dir().join(format!("mini-decision-state-{}", std::process::id()));
    let path = dir.join("state.json");
    let mut l = looped(prefers(Action::Talk));
    l.inputs.receive(0, &agenda(2, 3)).unwrap();
    l.inputs.receive(0, &agenda(1, 1)).unwrap();
    for k in 0..50 {
        l.tick(k * S / 2);
    }
    let saved = l.snapshot("abc");
    saved.save(&path).unwrap();
    let loaded = SavedState::load(&path).unwrap();
    assert_eq!(loaded, saved);
    let mut r = looped(prefers(Action::Talk));
    r.restore(&loaded);
    assert_eq!(r.state(), l.state());
    assert_eq!(r.tick_count(), 50);
    let (a, b) = (l.tick(25 * S), r.tick(25 * S));
    assert_eq!(a.state.processes, b.state.processes);
    assert_eq!(b.state.tick, 51);
    assert!(b.command.is_some(), "a restarted node re-sends its command");
    assert_eq!(a.state.agenda_queued, b.state.agenda_queued);

    // A corrupt or out-of-range file is refused with its path and reason.
    std::fs::write(&path, "{\"version\": 1, \"tick\": ").unwrap();
    let e = SavedState::load(&path).unwrap_err().to_string();
    assert!(e.contains("state.json"), "{e}");
    let mut bad = saved.clone();
    bad.values[2] = f64::NAN;
    assert!(bad.validate().is_err());
    bad = saved.clone();
    bad.values[2] = 140.0;
    assert!(bad.validate().unwrap_err().to_string().contains("outside"));
    assert!(SavedState::load(&dir.join("missing.json")).is_err());
    bad = saved.clone();
    if let Some(m) = bad.inputs.as_mut() {
        m.light = Some((f64::INFINITY, 0));
    }
    assert!(
        bad.validate()
            .unwrap_err()
            .to_string()
            .contains("remembered light")
    );

    // A file written before the inputs' memory existed still loads; a
    // restart does not take the memory, a recording's replay does.
    let mut old = serde_json::to_value(&saved).unwrap();
    assert!(old.as_object_mut().unwrap().remove("inputs").is_some());
    std::fs::write(&path, old.to_string()).unwrap();
    assert_eq!(SavedState::load(&path).unwrap().inputs, None);
    let mut heard = looped(prefers(Action::Talk));
    heard.inputs.receive(0, &lux(400.0, 0)).unwrap();
    let memory = heard.snapshot("abc");
    let mut restarted = looped(prefers(Action::Talk));
    restarted.restore(&memory);
    assert!(
        restarted.inputs.staleness(0).light,
        "a restart hears afresh"
    );
    let mut replaying = looped(prefers(Action::Talk));
    replaying.restore_recorded(&memory);
    assert!(!replaying.inputs.staleness(0).light, "a replay continues");
    std::fs::remove_dir_all(&dir).ok();
}

/// Sleeps and talks by turns, a decision meant to run four ticks; counts
/// its decisions.
struct Committed(std::sync::Arc<std::sync::atomic::AtomicU32>);

impl Policy for Committed {
    fn name(&self) -> &str {
        "committed"
    }
    fn decide(&mut self, _: Situation<'_>) -> Result<Decision, PolicyError> {
        let n = self.0.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1;
        Ok(Decision::action(
            [Action::PlayAlone, Action::Sleep][n as usize % 2],
        ))
    }
    fn hold_steps(&self) -> u32 {
        4
    }
}

#[test]
fn a_committed_policy_decides_every_hold_and_again_when_an_agenda_event_arrives() {
    let decisions = std::sync::Arc::new(std::sync::atomic::AtomicU32::new(0));
    let mut l = looped(Box::new(Committed(decisions.clone())));
    let mut ran = Vec::new();
    for k in 0..9 {
        ran.push(l.tick(k * S / 2).state.action_name);
    }
    assert_eq!(ran[..4], ["sleep"; 4]);
    assert_eq!(ran[4..8], ["play_alone"; 4]);
    assert_eq!(ran[8], "sleep");
    assert_eq!(decisions.load(std::sync::atomic::Ordering::SeqCst), 3);
    // An agenda event mid-hold is a reason to decide again at once.
    l.inputs.receive(9 * S / 2, &agenda(2, 3)).unwrap();
    assert_eq!(l.tick(5 * S).state.action_name, "play_alone");
    assert_eq!(decisions.load(std::sync::atomic::Ordering::SeqCst), 4);
    assert_eq!(l.behaviours.summary().changes, 3);
}

/// Plays back action values of play_alone and wait, at a switching cost
/// of 0.1.
struct Switching(Vec<(f32, f32)>);

impl Policy for Switching {
    fn name(&self) -> &str {
        "switching"
    }
    fn decide(&mut self, _: Situation<'_>) -> Result<Decision, PolicyError> {
        let (play, wait) = self.0.remove(0);
        let mut v = [0.0; Action::COUNT];
        v[Action::PlayAlone.index()] = play;
        v[Action::Wait.index()] = wait;
        Ok(Decision {
            action: Action::ALL[greedy(&v)],
            values: Some(v),
        })
    }
    fn switch_cost(&self) -> f32 {
        0.1
    }
}

#[test]
fn a_switching_cost_keeps_what_runs_until_another_action_is_better_by_it_or_it_ends() {
    let script = vec![
        (1.0, 0.5),  // play starts
        (1.0, 1.05), // wait better by 0.05: play runs on
        (1.0, 1.2),  // by 0.2: wait
        (1.05, 1.0), // play better by 0.05: wait runs on
        (1.05, 1.0), // an agenda event ends what runs: play
    ];
    let mut l = looped(Box::new(Switching(script)));
    let mut ran = Vec::new();
    for k in 0..5 {
        if k == 4 {
            l.inputs.receive(k * S / 2, &agenda(2, 3)).unwrap();
        }
        let out = l.tick(k * S / 2);
        ran.push(out.state.action_name);
        // The command carries the policy's own values, not the raised ones.
        if let Some(c) = out.command {
            assert_eq!(
                c.action_values[Action::PlayAlone.index()],
                [1.0, 1.0, 1.0, 1.05, 1.05][k as usize]
            );
        }
    }
    assert_eq!(
        ran,
        ["play_alone", "play_alone", "wait", "wait", "play_alone"]
    );
    assert_eq!(l.behaviours.summary().changes, 2);
}
