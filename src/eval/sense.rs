//! Whether a policy acts sensibly in every state, not only those the
//! simulator visits: its share of wasted greedy actions (needs unmet, an
//! agenda action without its event) over states spread across the whole
//! observation space, and the action it picks on probe states whose
//! sensible answer a person can tell.

use crate::model::{Action, Model, OBS_SIZE, Observation};
use crate::policy::Policy;
use crate::policy::mask::ActionMask;
use crate::policy::re_export::spread_states;

/// A state with the actions a person would expect there (any action that
/// is not wasted when `expected` is empty).
#[derive(Clone, Debug)]
pub struct Probe {
    pub name: &'static str,
    pub state: Observation,
    pub expected: &'static [Action],
}

/// One motivation at `level` (by its observation index), the others at 5;
/// `lighted`, `user`, and an agenda event `kind` (0 none) of priority 2.
fn one_need(i: usize, level: f32, lighted: bool, user: bool, kind: u8) -> Observation {
    let mut s = [5.0; OBS_SIZE];
    s[i] = level;
    s[7] = f32::from(u8::from(lighted));
    s[8] = f32::from(u8::from(user));
    s[9] = f32::from(kind);
    s[10] = if kind == 0 { 0.0 } else { 2.0 };
    s
}

pub fn probes() -> Vec<Probe> {
    use Action::*;
    let p = |name, state, expected| Probe {
        name,
        state,
        expected,
    };
    vec![
        p("ideal, dark, alone", [0.0; OBS_SIZE], &[]),
        p(
            "every need at 100, dark, alone",
            [
                100.0, 100.0, 100.0, 100.0, 100.0, 100.0, 100.0, 0.0, 0.0, 0.0, 0.0,
            ],
            &[],
        ),
        p(
            "sleepy in the dark",
            one_need(0, 80.0, false, false, 0),
            &[Sleep],
        ),
        p(
            "wants to play, user present",
            one_need(1, 70.0, true, true, 0),
            &[PlayWithUser],
        ),
        p(
            "wants to play, alone",
            one_need(1, 70.0, true, false, 0),
            &[CallUser],
        ),
        p(
            "bored alone, nobody there",
            one_need(2, 70.0, true, false, 0),
            &[PlayAlone],
        ),
        p(
            "wants to talk, user present",
            one_need(3, 70.0, true, true, 0),
            &[Talk],
        ),
        p(
            "wants affect, user present",
            one_need(4, 70.0, true, true, 0),
            &[RequestAffect],
        ),
        p("stressed", one_need(5, 70.0, true, false, 0), &[Meditate]),
        p("tired", one_need(6, 60.0, true, false, 0), &[Wait]),
        p(
            "reminder pending, user present",
            one_need(0, 5.0, true, true, 2),
            &[TellReminder],
        ),
        p(
            "activity pending, user present",
            one_need(0, 5.0, true, true, 1),
            &[PlannedActivity],
        ),
    ]
}

/// What [`judge`] found.
#[derive(Clone, Debug)]
pub struct Sense {
    /// Percent of the spread states whose greedy action is wasted.
    pub wasted_percent: f64,
    pub states: usize,
    /// Each probe, the action chosen, and whether a person would expect it.
    pub probes: Vec<(Probe, Action, bool)>,
}

impl Sense {
    pub fn unexpected(&self) -> usize {
        self.probes.iter().filter(|p| !p.2).count()
    }
}

/// Plays `policy` greedily on `states` states spread over the observation
/// space (seeded, so the same for every policy) and on the probes.
pub fn judge(policy: &mut dyn Policy, model: &Model, states: usize) -> Sense {
    let mask = ActionMask::of_model(model);
    let spread = spread_states(states, 0x5e15e);
    let wasted = spread
        .iter()
        .filter(|s| !mask.allowed(&s[..])[policy.act(s).index()])
        .count();
    Sense {
        wasted_percent: 100.0 * wasted as f64 / states.max(1) as f64,
        states,
        probes: play_probes(policy, &mask),
    }
}

/// Each probe, the action `policy` picks there, and whether a person
/// would expect it.
fn play_probes(policy: &mut dyn Policy, mask: &ActionMask) -> Vec<(Probe, Action, bool)> {
    probes()
        .into_iter()
        .map(|p| {
            let a = policy.act(&p.state);
            let ok = if p.expected.is_empty() {
                mask.allowed(&p.state)[a.index()]
            } else {
                p.expected.contains(&a)
            };
            (p, a, ok)
        })
        .collect()
}

/// How many probes give an action a person would expect.
pub fn probes_expected(policy: &mut dyn Policy, model: &Model) -> usize {
    play_probes(policy, &ActionMask::of_model(model))
        .iter()
        .filter(|p| p.2)
        .count()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::policy::{Always, Heuristic};

    #[test]
    fn the_heuristic_makes_sense_and_always_sleeping_does_not() {
        let model = Model::new(Default::default());
        let h = judge(&mut Heuristic::new(&model), &model, 2000);
        assert_eq!(h.wasted_percent, 0.0);
        assert_eq!(h.unexpected(), 0, "{:?}", h.probes);
        let s = judge(&mut Always::new(Action::Sleep), &model, 2000);
        // Sleep is wasted in the light: about half the spread states.
        assert!(
            (40.0..60.0).contains(&s.wasted_percent),
            "{}",
            s.wasted_percent
        );
        // Right only in the three dark probes.
        assert_eq!(s.unexpected(), s.probes.len() - 3, "{:?}", s.probes);
    }
}
