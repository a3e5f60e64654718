//! Hand-computed and table-driven cases for the motivational model.

// Indexed loops read best against the tables by process index.
#![allow(clippy::needless_range_loop)]

use mini_decision::model::{
    Action, AgendaEvent, AgendaKind, Derived, Model, ModelConfig, Perception, Priority, Process,
    State, Transition, Weighting,
};

const EPS: f64 = 1e-9;

fn model() -> Model {
    Model::default()
}

/// Every process at 50, so neither drift nor effects reach a bound.
fn mid_state(light: f64, user: f64) -> State {
    State {
        values: [50.0; 7],
        light,
        user,
        agenda: None,
    }
}

fn perception(face_seen: bool, light: f64) -> Perception {
    Perception {
        face_seen,
        light,
        action_succeeded: true,
        agenda_arrival: None,
    }
}

fn step(m: &Model, state: &mut State, action: Action, p: Perception) -> Transition {
    let mut derived = m.derive(state);
    m.step(state, &mut derived, action, &p)
}

/// Steps and returns the derived quantities from before the step too.
fn step_from(m: &Model, state: &mut State, action: Action, p: Perception) -> (Derived, Transition) {
    let before = m.derive(state);
    let mut derived = before;
    let t = m.step(state, &mut derived, action, &p);
    assert_eq!(
        derived,
        m.derive(state),
        "step leaves the new state's derived values"
    );
    (before, t)
}

fn assert_close(a: f64, b: f64, what: &str) {
    assert!((a - b).abs() < EPS, "{what}: {a} != {b}");
}

/// Table 4: (action, effects by process index, needs user, needs dark).
fn table4() -> Vec<(Action, [f64; 7], bool, bool)> {
    use Action::*;
    vec![
        (Sleep, [-2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.4], false, true),
        (Wait, [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 2.3], false, false),
        (
            PlayWithUser,
            [0.0, 2.8, 0.0, 0.0, 0.0, 0.0, -0.4],
            true,
            false,
        ),
        (
            PlayAlone,
            [0.0, 0.0, 2.5, 0.0, 0.0, 0.0, -0.2],
            false,
            false,
        ),
        (Talk, [0.0, 0.0, 0.0, 2.6, 0.0, 0.0, -0.2], true, false),
        (Meditate, [0.0, 0.0, 0.0, 0.0, 0.0, -2.2, 0.1], false, false),
        (
            RequestAffect,
            [0.0, 0.0, 0.0, 0.0, 3.2, 0.0, 0.0],
            true,
            false,
        ),
        (CallUser, [0.0; 7], false, false),
        (PlannedActivity, [0.0; 7], false, false),
        (TellReminder, [0.0; 7], false, false),
    ]
}

const DRIFT: [f64; 7] = [0.2, -0.3, -0.3, -0.2, -0.2, 0.1, -0.2];

#[test]
fn every_action_applies_its_effect_when_its_needs_hold() {
    let m = model();
    for (action, effects, _, _) in table4() {
        // Dark room, user present: every need holds.
        let mut s = mid_state(0.0, 50.0);
        let t = step(&m, &mut s, action, perception(true, 0.0));
        assert!(t.effect_applied, "{action}");
        for i in 0..7 {
            assert_close(
                s.values[i],
                50.0 + DRIFT[i] + effects[i],
                &format!("{action} on process {i}"),
            );
        }
    }
}

#[test]
fn an_action_whose_needs_fail_only_drifts() {
    let m = model();
    for (action, _, needs_user, needs_dark) in table4() {
        let failing: Vec<(&str, State)> = [
            needs_user.then(|| ("user absent", mid_state(0.0, 0.0))),
            needs_dark.then(|| ("light on", mid_state(5.0, 50.0))),
        ]
        .into_iter()
        .flatten()
        .collect();
        for (why, mut s) in failing {
            let light = s.light;
            let t = step(&m, &mut s, action, perception(true, light));
            assert!(!t.effect_applied, "{action} with {why}");
            for i in 0..7 {
                assert_close(
                    s.values[i],
                    50.0 + DRIFT[i],
                    &format!("{action} ({why}) on process {i}"),
                );
            }
        }
    }
}

#[test]
fn the_world_can_refuse_an_effect() {
    // request_affect with the user present but no touch: drift only.
    let m = model();
    let mut s = mid_state(50.0, 50.0);
    let mut p = perception(true, 50.0);
    p.action_succeeded = false;
    let t = step(&m, &mut s, Action::RequestAffect, p);
    assert!(!t.effect_applied);
    assert_close(s.values[4], 50.0 - 0.2, "physical interaction");
}

#[test]
fn needs_match_table4_and_the_dark_threshold_is_below_5() {
    let m = model();
    for (action, _, needs_user, needs_dark) in table4() {
        let dark_user = mid_state(4.999, 0.5);
        let light_user = mid_state(5.0, 0.5);
        let dark_alone = mid_state(0.0, 0.0);
        assert!(m.needs_hold(action, &dark_user), "{action}");
        assert_eq!(m.needs_hold(action, &light_user), !needs_dark, "{action}");
        assert_eq!(m.needs_hold(action, &dark_alone), !needs_user, "{action}");
    }
}

#[test]
fn values_are_clamped_to_0_and_100() {
    let m = model();
    let mut s = mid_state(0.0, 50.0);
    s.values[0] = 1.0; // sleep: 1 + 0.2 - 2 < 0
    s.values[6] = 99.0; // energy: 99 - 0.2 + 0.4 > ... stays below; push with wait
    step(&m, &mut s, Action::Sleep, perception(true, 0.0));
    assert_eq!(s.values[0], 0.0);
    s.values[6] = 99.0;
    step(&m, &mut s, Action::Wait, perception(true, 0.0));
    assert_eq!(s.values[6], 100.0);
}

#[test]
fn deficits_motivations_and_dominant_by_hand() {
    let m = model();
    // values: sleep 30 (ideal 0), social 60, self 80, cognitive 90,
    // physical 100, stress 10 (ideal 0), energy 70.
    let s = State {
        values: [30.0, 60.0, 80.0, 90.0, 100.0, 10.0, 70.0],
        light: 20.0,
        user: 40.0,
        agenda: None,
    };
    let d = m.derive(&s);
    let deficits = [30.0, 40.0, 20.0, 10.0, 0.0, 10.0, 30.0];
    for i in 0..7 {
        assert_close(d.deficits[i], deficits[i], "deficit");
    }
    // m = d + 2.5e-3 * d * s, with s: not-light 80, user 40, not-user 60.
    let motivations = [
        30.0 + 0.0025 * 30.0 * 80.0, // 36
        40.0 + 0.0025 * 40.0 * 40.0, // 44
        20.0 + 0.0025 * 20.0 * 60.0, // 23
        10.0 + 0.0025 * 10.0 * 40.0, // 11
        0.0,
        10.0,
        30.0,
    ];
    for i in 0..7 {
        assert_close(d.motivations[i], motivations[i], "motivation");
    }
    assert_eq!(d.dominant, Process::SocialEntertainment);
    // Eq. 6-7: 100 - mean(cv/100 * d).
    let weighted: f64 = [
        0.3 * 30.0,
        0.6 * 40.0,
        0.8 * 20.0,
        0.9 * 10.0,
        0.0,
        0.1 * 10.0,
        0.7 * 30.0,
    ]
    .iter()
    .sum();
    assert_close(d.phys_wb, 100.0 - weighted / 7.0, "PhysWb");
}

#[test]
fn motivations_are_clamped_at_100() {
    let m = model();
    // Sleep deficit 90 in total darkness: 90 * (1 + 0.25) = 112.5 -> 100.
    let s = m.state_with_deficits([90.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], 0.0, 0.0);
    assert_eq!(m.derive(&s).motivations[0], 100.0);
}

#[test]
fn ties_for_dominant_go_to_the_first_process() {
    let m = model();
    let s = m.state_with_deficits([0.0, 0.0, 0.0, 0.0, 0.0, 20.0, 20.0], 50.0, 0.0);
    assert_eq!(m.derive(&s).dominant, Process::Stress);
}

#[test]
fn uniform_weighting_is_the_plain_mean_deficit() {
    let mut cfg = ModelConfig::default();
    cfg.reward.wellbeing_weighting = Weighting::Uniform;
    let m = Model::new(cfg);
    let s = m.state_with_deficits([10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0], 50.0, 0.0);
    assert_close(m.derive(&s).phys_wb, 100.0 - 280.0 / 7.0, "PhysWb");
}

#[test]
fn reward_is_phys_wb_change_plus_bonus() {
    let m = model();
    // Dominant: sleep (deficit 30, dark). Sleeping cuts it by 1.8 -> bonus.
    let mut s = m.state_with_deficits([30.0, 5.0, 5.0, 5.0, 5.0, 5.0, 5.0], 0.0, 0.0);
    let (before, t) = step_from(&m, &mut s, Action::Sleep, perception(false, 0.0));
    assert_eq!(before.dominant, Process::Sleep);
    assert!(t.dominant_reduced);
    assert_close(t.reward, t.phys_wb - before.phys_wb + 1.0, "reward");

    // Waiting does nothing for sleep: no bonus.
    let mut s2 = m.state_with_deficits([30.0, 5.0, 5.0, 5.0, 5.0, 5.0, 5.0], 0.0, 0.0);
    let (before, t) = step_from(&m, &mut s2, Action::Wait, perception(false, 0.0));

    assert!(!t.dominant_reduced);
    assert_close(t.reward, t.phys_wb - before.phys_wb, "reward");
}

#[test]
fn an_effect_smaller_than_the_drift_earns_no_bonus() {
    // Dominant: energy. Meditate gives +0.1 but energy drifts -0.2.
    let m = model();
    let mut s = m.state_with_deficits([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 30.0], 50.0, 0.0);
    let t = step(&m, &mut s, Action::Meditate, perception(false, 50.0));
    assert!(!t.dominant_reduced);
}

#[test]
fn social_rewards_per_priority_with_the_user_present() {
    let m = model();
    for (kind, action) in [
        (AgendaKind::Activity, Action::PlannedActivity),
        (AgendaKind::Reminder, Action::TellReminder),
    ] {
        for (priority, reward) in [
            (Priority::Low, 2.0),
            (Priority::Moderate, 3.0),
            (Priority::High, 4.0),
        ] {
            let mut s = mid_state(50.0, 10.0);
            s.agenda = Some(AgendaEvent { kind, priority });
            let (before, t) = step_from(&m, &mut s, action, perception(true, 50.0));

            assert_eq!(t.social_reward, reward, "{kind:?} {priority:?}");
            assert_eq!(s.agenda, None);
            assert_close(t.reward, t.phys_wb - before.phys_wb + reward, "reward");
        }
    }
}

#[test]
fn serving_an_empty_room_clears_the_event_for_nothing() {
    let m = model();
    let mut s = mid_state(50.0, 0.0);
    s.agenda = Some(AgendaEvent {
        kind: AgendaKind::Reminder,
        priority: Priority::High,
    });
    let t = step(&m, &mut s, Action::TellReminder, perception(false, 50.0));
    assert_eq!(s.agenda, None);
    assert_eq!(t.social_reward, 0.0);
    assert!(t.served.is_some());
}

#[test]
fn the_wrong_serving_action_leaves_the_event() {
    let m = model();
    let ev = AgendaEvent {
        kind: AgendaKind::Activity,
        priority: Priority::Low,
    };
    let mut s = mid_state(50.0, 10.0);
    s.agenda = Some(ev);
    let t = step(&m, &mut s, Action::TellReminder, perception(true, 50.0));
    assert_eq!(s.agenda, Some(ev));
    assert_eq!(t.social_reward, 0.0);
    assert_eq!(t.served, None);
}

#[test]
fn agenda_arrivals_fill_a_free_slot_and_count_as_available() {
    let m = model();
    let ev = AgendaEvent {
        kind: AgendaKind::Reminder,
        priority: Priority::Moderate,
    };
    let mut s = mid_state(50.0, 0.0);
    let mut p = perception(false, 50.0);
    p.agenda_arrival = Some(ev);
    let t = step(&m, &mut s, Action::Wait, p);
    assert_eq!(s.agenda, Some(ev));
    assert_eq!(t.social_available, 3.0);
    let obs = m.observe(&s, &m.derive(&s));
    assert_eq!((obs[9], obs[10]), (2.0, 2.0));
}

#[test]
fn user_intensity_moves_half_a_unit_per_step() {
    let m = model();
    let mut s = mid_state(50.0, 0.0);
    step(&m, &mut s, Action::Wait, perception(true, 50.0));
    assert_close(s.user, 0.5, "rise");
    assert!(m.user_present(&s));
    step(&m, &mut s, Action::Wait, perception(false, 50.0));
    assert_eq!(s.user, 0.0);
    assert!(!m.user_present(&s));
    step(&m, &mut s, Action::Wait, perception(false, 50.0));
    assert_eq!(s.user, 0.0, "floor");
}

#[test]
fn non_finite_light_keeps_the_last_intensity() {
    let m = model();
    let mut s = mid_state(42.0, 0.0);
    step(&m, &mut s, Action::Wait, perception(false, f64::NAN));
    assert_eq!(s.light, 42.0);
    step(&m, &mut s, Action::Wait, perception(false, 1e9));
    assert_eq!(s.light, 100.0);
}

#[test]
fn death_when_a_deficit_reaches_100_replaces_the_bonus() {
    let m = model();
    // Self entertainment at 0.2: drift -0.3 takes it to 0 (deficit 100).
    let mut s = mid_state(50.0, 0.0);
    s.values[2] = 0.2;
    let (before, t) = step_from(&m, &mut s, Action::Wait, perception(false, 50.0));

    assert_eq!(t.death, Some(Process::SelfEntertainment));
    assert_close(t.reward, t.phys_wb - before.phys_wb - 10.0, "reward");
}

#[test]
fn observation_layout_follows_the_contract() {
    let m = model();
    let s = State {
        values: [30.0, 60.0, 80.0, 90.0, 100.0, 10.0, 70.0],
        light: 4.0,
        user: 0.5,
        agenda: Some(AgendaEvent {
            kind: AgendaKind::Activity,
            priority: Priority::High,
        }),
    };
    let d = m.derive(&s);
    let obs = m.observe(&s, &d);
    for i in 0..7 {
        assert_eq!(obs[i], d.motivations[i] as f32);
    }
    assert_eq!(&obs[7..], &[0.0, 1.0, 1.0, 3.0]);
}
