//! Behaviour feedback in the decision loop: with reports from the behaviour
//! layer the model credits what ran, a refused action is put aside, and a
//! finished behaviour is a decision point. A scripted behaviour layer
//! refuses some actions and starts others late.

use mini_decision::decision::*;
use mini_decision::model::{Action, Model, ModelConfig};
use mini_decision::msg::{self, BehaviourReport};
use mini_decision::policy::aside::FIRST_NS as REFUSED_FOR_NS;
use mini_decision::policy::{Decision, Policy, PolicyError, Situation, greedy};

const S: i64 = 1_000_000_000;
const TICK: i64 = S / 2;

/// Values in a fixed order of preference (the first is best).
struct Ranks(Vec<Action>, u32);

impl Policy for Ranks {
    fn name(&self) -> &str {
        "ranks"
    }
    fn decide(&mut self, _: Situation<'_>) -> Result<Decision, PolicyError> {
        let mut v = [0.0f32; Action::COUNT];
        for (k, a) in self.0.iter().enumerate() {
            v[a.index()] = 10.0 - k as f32;
        }
        Ok(Decision {
            action: Action::ALL[greedy(&v)],
            values: Some(v),
        })
    }
    fn hold_steps(&self) -> u32 {
        self.1
    }
}

fn looped(prefs: &[Action], hold: u32, feedback: bool) -> DecisionLoop {
    let mut l = DecisionLoop::new(
        Model::new(ModelConfig::default()),
        Box::new(Ranks(prefs.to_vec(), hold)),
        InputConfig::default(),
        None,
    );
    l.set_feedback(feedback);
    l
}

fn report(cmd: &msg::ActionCommand, status: u8) -> Input {
    Input::Behaviour(BehaviourReport {
        tick: cmd.tick,
        action: cmd.action,
        action_name: cmd.action_name.clone(),
        status,
        ..Default::default()
    })
}

/// A behaviour layer that refuses some actions, starts the others `delay`
/// after their command and finishes each after `runs` of running.
struct Layer {
    refuses: Vec<Action>,
    delay: i64,
    runs: i64,
    /// Reports due: (time, report).
    due: Vec<(i64, Input)>,
}

impl Layer {
    fn hear(&mut self, now: i64, cmd: &msg::ActionCommand) {
        let a = action_of_code(cmd.action).unwrap();
        if self.refuses.contains(&a) {
            self.due
                .push((now + 1, report(cmd, BehaviourReport::STATUS_REFUSED)));
            return;
        }
        // A new command preempts the one running.
        self.due.retain(|(_, r)| {
            !matches!(r, Input::Behaviour(b) if b.status == BehaviourReport::STATUS_FINISHED)
        });
        let start = now + self.delay;
        self.due
            .push((start, report(cmd, BehaviourReport::STATUS_RUNNING)));
        self.due.push((
            start + self.runs,
            report(cmd, BehaviourReport::STATUS_FINISHED),
        ));
    }

    /// Delivers what is due by `now`, in time order.
    fn deliver(&mut self, now: i64, l: &mut DecisionLoop) {
        self.due.sort_by_key(|(t, _)| *t);
        while self.due.first().is_some_and(|(t, _)| *t <= now) {
            let (t, r) = self.due.remove(0);
            l.inputs.receive(t, &r).unwrap();
        }
    }
}

#[test]
fn without_feedback_the_command_is_credited_and_with_it_only_what_ran() {
    // Commanded sleep, never reported: with feedback nothing ran, so the
    // model steps as an idle Mini (wait) does.
    let mut silent = looped(&[Action::Sleep], 1, true);
    let mut idle = looped(&[Action::Wait], 1, false);
    let mut commanded = looped(&[Action::Sleep], 1, false);
    for k in 0..20 {
        let (a, b, c) = (
            silent.tick(k * TICK),
            idle.tick(k * TICK),
            commanded.tick(k * TICK),
        );
        assert_eq!(a.state.action_name, "sleep");
        assert_eq!(a.state.processes, b.state.processes, "tick {k}");
        if k > 0 {
            assert_ne!(a.state.processes, c.state.processes, "tick {k}");
        }
    }
    // Reported running from the first command on: credited as commanded.
    let mut heard = looped(&[Action::Sleep], 1, true);
    let mut commanded = looped(&[Action::Sleep], 1, false);
    for k in 0..20 {
        let a = heard.tick(k * TICK);
        if let Some(cmd) = &a.command {
            heard
                .inputs
                .receive(k * TICK + 1, &report(cmd, BehaviourReport::STATUS_RUNNING))
                .unwrap();
        }
        assert_eq!(a.state.processes, commanded.tick(k * TICK).state.processes);
    }
}

#[test]
fn a_refused_action_is_put_aside_for_a_while_and_the_next_best_commanded() {
    let mut l = looped(&[Action::PlayAlone, Action::Meditate], 1, true);
    let mut layer = Layer {
        refuses: vec![Action::PlayAlone],
        delay: 1,
        runs: 100 * S,
        due: Vec::new(),
    };
    let mut commands = Vec::new();
    let mut t = 0;
    while t <= REFUSED_FOR_NS + 4 * S {
        layer.deliver(t, &mut l);
        let out = l.tick(t);
        if let Some(cmd) = &out.command {
            commands.push((t, cmd.action_name.clone()));
            layer.hear(t, cmd);
        }
        t += TICK;
    }
    // Asked once, refused, then meditate until the refusal runs out, then
    // asked (and refused) again: never every tick.
    let names: Vec<&str> = commands.iter().map(|(_, n)| n.as_str()).collect();
    assert_eq!(
        names,
        ["play_alone", "meditate", "play_alone", "meditate"],
        "{commands:?}"
    );
    assert_eq!(commands[1].0, TICK);
    assert_eq!(commands[2].0, REFUSED_FOR_NS + TICK);
    // Put aside on every tick from 0.5 s to 10 s, and from 11 s to 14 s.
    assert_eq!(l.counters.refused_substituted, 20 + 7);
    assert_eq!(l.inputs.feedback.counts.refused, 2);
    assert_eq!(l.inputs.feedback.running(), Some(Action::Meditate));
}

#[test]
fn a_late_start_is_credited_from_when_it_ran_and_a_finish_ends_a_hold() {
    // Held for 20 ticks (10 s), but the layer finishes each behaviour after
    // 2 s: the next tick decides again and commands anew, even the same.
    let mut l = looped(&[Action::Meditate], 20, true);
    let mut layer = Layer {
        refuses: vec![],
        delay: 3 * TICK / 2, // starts during the second step after its command
        runs: 2 * S,
        due: Vec::new(),
    };
    let mut reference = looped(&[Action::Wait], 1, false);
    let mut commands = Vec::new();
    for k in 0..24 {
        let t = k * TICK;
        layer.deliver(t, &mut l);
        let out = l.tick(t);
        let idle = reference.tick(t);
        if k <= 1 {
            // Nothing ran in the first step: Mini was idle.
            assert_eq!(out.state.processes, idle.state.processes, "tick {k}");
        } else if k == 2 {
            // Meditation started during the second.
            assert_ne!(out.state.processes, idle.state.processes, "tick {k}");
        }
        if let Some(cmd) = &out.command {
            commands.push(t);
            layer.hear(t, cmd);
        }
    }
    // Commanded at 0, finished at 0.75 + 2 s, decided again at the next
    // tick (3 s), and so on every 3 s rather than every 10 s.
    assert_eq!(commands, [0, 3 * S, 6 * S, 9 * S], "{commands:?}");
    assert_eq!(l.inputs.feedback.counts.finished, 3);
    assert_eq!(l.behaviours.summary().changes, 0);
}

#[test]
fn a_report_of_an_unknown_action_or_status_is_refused_and_counted() {
    let mut l = looped(&[Action::Talk], 1, true);
    let out = l.tick(0);
    let cmd = out.command.unwrap();
    let mut bad = BehaviourReport {
        tick: cmd.tick,
        action: 42,
        status: BehaviourReport::STATUS_RUNNING,
        ..Default::default()
    };
    assert_eq!(
        l.inputs.receive(1, &Input::Behaviour(bad.clone())),
        Err(Rejection::UnknownConstant)
    );
    bad.action = cmd.action;
    bad.status = 9;
    assert_eq!(
        l.inputs.receive(2, &Input::Behaviour(bad)),
        Err(Rejection::UnknownConstant)
    );
    assert_eq!(l.inputs.rejected.unknown_constant, 2);
    assert_eq!(l.inputs.feedback.running(), None);
    assert_eq!(l.tick(TICK).state.action_name, "talk");
}

#[test]
fn what_the_reports_left_standing_travels_in_a_recordings_start_state() {
    let mut l = looped(&[Action::Talk], 1, true);
    let cmd = l.tick(0).command.unwrap();
    l.inputs
        .receive(1, &report(&cmd, BehaviourReport::STATUS_RUNNING))
        .unwrap();
    let saved = l.snapshot("h");
    let json = serde_json::to_string(&saved).unwrap();
    let back: SavedState = serde_json::from_str(&json).unwrap();
    let mut replayed = looped(&[Action::Talk], 1, false);
    replayed.restore_recorded(&back);
    assert!(replayed.inputs.feedback.on);
    assert_eq!(replayed.inputs.feedback.running(), Some(Action::Talk));
    assert_eq!(
        replayed.tick(TICK).state.processes,
        l.tick(TICK).state.processes
    );
    // A loop without feedback writes no feedback at all: older readers of
    // the file are not surprised.
    let plain = looped(&[Action::Talk], 1, false).snapshot("h");
    assert!(!serde_json::to_string(&plain).unwrap().contains("feedback"));
}

/// Values that change over time: until `switch_at`, `before`; after it,
/// `after` with two close actions swapping their order every tick. It pays
/// `cost` to switch (decision 0033).
struct Costly {
    before: Vec<Action>,
    after: [(Action, f32); 3],
    switch_at: u32,
    calls: u32,
    cost: f32,
}

impl Policy for Costly {
    fn name(&self) -> &str {
        "costly"
    }
    fn decide(&mut self, _: Situation<'_>) -> Result<Decision, PolicyError> {
        self.calls += 1;
        let mut v = [0.0f32; Action::COUNT];
        if self.calls <= self.switch_at {
            for (k, a) in self.before.iter().enumerate() {
                v[a.index()] = 10.0 - k as f32;
            }
        } else {
            let wobble = if self.calls % 2 == 0 { 0.3 } else { -0.3 };
            let [(a, x), (b, y), (c, z)] = self.after;
            v[a.index()] = x;
            v[b.index()] = y + wobble;
            v[c.index()] = z - wobble;
        }
        Ok(Decision {
            action: Action::ALL[greedy(&v)],
            values: Some(v),
        })
    }
    fn switch_cost(&self) -> f32 {
        self.cost
    }
}

/// The policy's first choice is put aside (unavailable), and the next two
/// (actions no absent user or light ends) are within its switching cost of
/// each other and swap their order every
/// tick: the running one is kept, where choosing the best of the others on
/// raw values changed the behaviour every tick.
#[test]
fn commitment_holds_among_the_allowed_actions_when_the_first_choice_is_put_aside() {
    // Wait runs first; then play_alone (put aside) leads, and meditate and
    // wait swap their order every tick, within 0.6 of each other.
    let looped_with = |cost: f32| {
        let policy = Costly {
            before: vec![Action::Wait],
            after: [
                (Action::PlayAlone, 12.0),
                (Action::Meditate, 9.0),
                (Action::Wait, 9.0),
            ],
            switch_at: 4,
            calls: 0,
            cost,
        };
        let mut l = DecisionLoop::new(
            Model::new(ModelConfig::default()),
            Box::new(policy),
            InputConfig::default(),
            None,
        );
        l.inputs.feedback.set_unavailable(&[Action::PlayAlone]);
        l
    };
    let mut l = looped_with(1.5);
    let mut commands = Vec::new();
    for k in 0..40 {
        if let Some(c) = l.tick(k * TICK).command {
            commands.push(c.action_name);
        }
    }
    assert_eq!(commands, ["wait"], "{commands:?}");
    assert_eq!(l.counters.refused_substituted, 36);
    // Without the cost, the same values flip between the two every tick.
    let mut free = looped_with(0.0);
    let flips = (0..40)
        .filter(|k| free.tick(k * TICK).command.is_some())
        .count();
    assert!(flips > 30, "{flips} commands");
}

/// A layer that refuses a behaviour for good: asked again after 10 s,
/// then 20 s, 40 s, 80 s, ... never before its time, and reported
/// unavailable once, with the layer's reason.
#[test]
fn a_behaviour_refused_for_good_is_asked_ever_more_rarely_and_reported_once() {
    use mini_decision::decision::feedback::Availability;
    use mini_decision::policy::aside::aside_for;
    let mut l = looped(&[Action::PlayAlone, Action::Meditate], 1, true);
    let mut asked = Vec::new();
    let mut refused_at: Vec<i64> = Vec::new();
    let mut lost = Vec::new();
    let mut t = 0;
    while t <= 400 * S {
        let out = l.tick(t);
        if let Some(cmd) = &out.command
            && cmd.action_name == "play_alone"
        {
            asked.push(t);
            let mut r = report(cmd, BehaviourReport::STATUS_REFUSED);
            if let Input::Behaviour(b) = &mut r {
                b.message = "motor fault".into();
            }
            l.inputs.receive(t + 1, &r).unwrap();
            refused_at.push(t + 1);
        }
        lost.extend(l.inputs.feedback.take_changes());
        t += TICK;
    }
    assert_eq!(asked.len(), 6, "{asked:?}");
    for k in 1..asked.len() {
        let waited = asked[k] - refused_at[k - 1];
        let due = aside_for(k as u32);
        assert!(
            waited >= due && waited <= due + TICK,
            "ask {k}: {waited} ns after the refusal, due {due}"
        );
    }
    assert_eq!(lost.len(), 1, "{lost:?}");
    let Availability::Lost(u) = &lost[0] else {
        panic!("{lost:?}")
    };
    assert_eq!(
        (u.action, u.failures, u.reason.as_str()),
        (Action::PlayAlone, 3, "motor fault")
    );
    assert_eq!(
        l.inputs.feedback.aside().unavailable(),
        [(Action::PlayAlone, "6 failures in a row: motor fault".into())]
    );
}

/// A behaviour that runs to its end again is back: its failures are
/// forgotten, and saying so comes once.
#[test]
fn a_success_ends_the_put_aside_and_is_said_once() {
    use mini_decision::decision::feedback::Availability;
    let mut l = looped(&[Action::PlayAlone, Action::Meditate], 1, true);
    let mut t = 0;
    let mut refusals = 0;
    let mut changes = Vec::new();
    while t <= 200 * S {
        if let Some(cmd) = l.tick(t).command
            && cmd.action_name == "play_alone"
        {
            let status = if refusals < 3 {
                refusals += 1;
                BehaviourReport::STATUS_REFUSED
            } else {
                BehaviourReport::STATUS_FINISHED
            };
            l.inputs.receive(t + 1, &report(&cmd, status)).unwrap();
        }
        changes.extend(l.inputs.feedback.take_changes());
        t += TICK;
    }
    assert!(
        matches!(
            changes[..],
            [Availability::Lost(_), Availability::Back(Action::PlayAlone)]
        ),
        "{changes:?}"
    );
    assert!(l.inputs.feedback.aside().unavailable().is_empty());
}

/// Behaviours the deployment names are never commanded, and a change of
/// the set applies from the next tick.
#[test]
fn configured_unavailable_behaviours_are_never_commanded() {
    let mut l = looped(&[Action::PlayAlone, Action::Meditate], 1, false);
    l.inputs.feedback.set_unavailable(&[Action::PlayAlone]);
    let names: Vec<String> = (0..10)
        .filter_map(|k| l.tick(k * TICK).command.map(|c| c.action_name))
        .collect();
    assert_eq!(names, ["meditate"]);
    l.inputs.feedback.set_unavailable(&[]);
    assert_eq!(
        l.tick(10 * TICK).command.map(|c| c.action_name).as_deref(),
        Some("play_alone")
    );
}

/// A shadow of the same committed policy decides among the same allowed
/// actions: it agrees on every tick.
#[test]
fn a_shadow_commits_among_the_same_allowed_actions() {
    let costly = || Costly {
        before: vec![Action::Talk],
        after: [
            (Action::PlayAlone, 12.0),
            (Action::Meditate, 9.0),
            (Action::Talk, 9.0),
        ],
        switch_at: 4,
        calls: 0,
        cost: 1.5,
    };
    let mut l = DecisionLoop::new(
        Model::new(ModelConfig::default()),
        Box::new(costly()),
        InputConfig::default(),
        None,
    );
    l.set_shadow(Some(Box::new(costly())));
    l.inputs.feedback.set_unavailable(&[Action::PlayAlone]);
    for k in 0..40 {
        l.tick(k * TICK);
    }
    assert_eq!(l.shadow_agreement(), Some(1.0));
}

/// A behaviour that runs and is then aborted works, for a while: asked for
/// again 5 s after each abort (never sooner, never doubling), and never
/// reported unavailable. Aborted before it ran, it counts as refused.
#[test]
fn a_behaviour_aborted_after_it_ran_is_asked_again_after_a_short_while() {
    use mini_decision::policy::aside::CUT_SHORT_NS;
    let mut l = looped(&[Action::PlayAlone, Action::Meditate], 1, true);
    let (mut asked, mut aborted_at) = (Vec::new(), Vec::new());
    let mut t = 0;
    while t <= 120 * S {
        if let Some(cmd) = l.tick(t).command
            && cmd.action_name == "play_alone"
        {
            asked.push(t);
            l.inputs
                .receive(t + 1, &report(&cmd, BehaviourReport::STATUS_RUNNING))
                .unwrap();
            // It runs one tick, then the layer gives up.
            let after = l.tick(t + TICK);
            assert!(after.command.is_none(), "{:?}", after.command);
            l.inputs
                .receive(t + TICK + 1, &report(&cmd, BehaviourReport::STATUS_ABORTED))
                .unwrap();
            aborted_at.push(t + TICK + 1);
            t += TICK;
        }
        assert!(l.inputs.feedback.take_changes().is_empty());
        t += TICK;
    }
    assert!(asked.len() >= 20, "{asked:?}");
    for k in 1..asked.len() {
        let waited = asked[k] - aborted_at[k - 1];
        assert!(
            (CUT_SHORT_NS..=CUT_SHORT_NS + TICK).contains(&waited),
            "ask {k}: {waited} ns after the abort"
        );
    }
    assert!(l.inputs.feedback.aside().unavailable().is_empty());
    // Aborted with no report that it ran: a refusal, left out for 10 s.
    let mut l = looped(&[Action::PlayAlone, Action::Meditate], 1, true);
    let cmd = l.tick(0).command.unwrap();
    l.inputs
        .receive(1, &report(&cmd, BehaviourReport::STATUS_ABORTED))
        .unwrap();
    assert!(l.inputs.feedback.refused(Action::PlayAlone, 9 * S));
}
