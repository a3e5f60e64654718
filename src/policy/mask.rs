//! Invalid-action masking: which actions can do anything in an observation
//! (Table 4's needs; an agenda action needs its event pending and, for
//! policies, the user there to serve), as plain
//! numbers that the learner applies in Rust and the exporter writes into the
//! ONNX graph, so that every runtime that takes the argmax applies the same
//! mask (decision 0025).

use crate::model::{Action, AgendaKind, Model, Need};

/// What is subtracted from a masked action's value in an exported graph:
/// far below any return, far above f32's resolution of ~40.
pub const PENALTY: f32 = 1.0e6;

/// Conditions on the observation, and which actions need which.
#[derive(Clone, Debug, PartialEq)]
pub struct ActionMask {
    /// Condition `j` holds iff `|obs[columns[j]] - values[j]| < 0.5`.
    pub columns: Vec<usize>,
    pub values: Vec<f32>,
    /// `needs[j * actions + a]`: action `a` needs condition `j`.
    pub needs: Vec<bool>,
    pub actions: usize,
}

impl ActionMask {
    /// The mask of Mini's model: dark for `sleep`, the user for the actions
    /// that need one, the pending event's kind for the agenda actions.
    pub fn of_model(model: &Model) -> ActionMask {
        ActionMask::build(model, false)
    }

    /// The mask learners train with and exporters write: [`Self::of_model`],
    /// and an agenda action also needs the user. Serving clears the event
    /// even in an empty room, which throws the event away for nothing
    /// (docs/spec.md, section 2), though the step does not count it wasted.
    pub fn for_policy(model: &Model) -> ActionMask {
        ActionMask::build(model, true)
    }

    fn build(model: &Model, serving_needs_user: bool) -> ActionMask {
        // Observation columns 7 (lighted), 8 (user present), 9 (agenda kind).
        let conditions = [
            (7, 0.0),
            (8, 1.0),
            (9, AgendaKind::Activity as u8 as f32),
            (9, AgendaKind::Reminder as u8 as f32),
        ];
        let needs = conditions
            .iter()
            .enumerate()
            .flat_map(|(j, _)| {
                Action::ALL.map(move |a| match j {
                    0 => model.needs(a) == Need::Dark,
                    1 => {
                        model.needs(a) == Need::User
                            || (serving_needs_user && model.clears(a).is_some())
                    }
                    2 => model.clears(a) == Some(AgendaKind::Activity),
                    _ => model.clears(a) == Some(AgendaKind::Reminder),
                })
            })
            .collect();
        ActionMask {
            columns: conditions.iter().map(|c| c.0).collect(),
            values: conditions.iter().map(|c| c.1).collect(),
            needs,
            actions: Action::COUNT,
        }
    }

    /// Whether each action is allowed in `obs` (raw units).
    pub fn allowed(&self, obs: &[f32]) -> Vec<bool> {
        debug_assert!(self.columns.iter().all(|&c| c < obs.len()));
        let mut out = vec![true; self.actions];
        for (j, (&c, &v)) in self.columns.iter().zip(&self.values).enumerate() {
            if (obs[c] - v).abs() < 0.5 {
                continue;
            }
            for (a, ok) in out.iter_mut().enumerate() {
                if self.needs[j * self.actions + a] {
                    *ok = false;
                }
            }
        }
        out
    }

    /// The largest value among the allowed actions (the first on ties);
    /// every value when none is allowed.
    pub fn greedy(&self, obs: &[f32], values: &[f32]) -> usize {
        let allowed = self.allowed(obs);
        let mut best: Option<usize> = None;
        for (i, &v) in values.iter().enumerate() {
            if allowed[i] && best.is_none_or(|b| v > values[b]) {
                best = Some(i);
            }
        }
        best.unwrap_or_else(|| super::greedy(values))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{AgendaEvent, OBS_SIZE, Perception, Priority};
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The mask allows exactly the actions the model's step does not count
    /// as wasted, over random states.
    #[test]
    fn the_mask_is_the_models_own_wasted_actions() {
        let model = Model::new(Default::default());
        let mask = ActionMask::of_model(&model);
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for _ in 0..2000 {
            let deficits = std::array::from_fn(|_| rng.random_range(0.0..99.0));
            let light = if rng.random_bool(0.5) { 0.0 } else { 50.0 };
            let user = if rng.random_bool(0.5) { 0.0 } else { 30.0 };
            let mut state = model.state_with_deficits(deficits, light, user);
            state.agenda = match rng.random_range(0..3) {
                0 => None,
                1 => Some(AgendaEvent {
                    kind: AgendaKind::Activity,
                    priority: Priority::High,
                }),
                _ => Some(AgendaEvent {
                    kind: AgendaKind::Reminder,
                    priority: Priority::Low,
                }),
            };
            let derived = model.derive(&state);
            let obs = model.observe(&state, &derived);
            let allowed = mask.allowed(&obs);
            for a in Action::ALL {
                let (mut s, mut d) = (state, derived);
                let world = Perception {
                    light,
                    face_seen: user > 0.0,
                    action_succeeded: true,
                    agenda_arrival: None,
                };
                let t = model.step(&mut s, &mut d, a, &world);
                assert_eq!(allowed[a.index()], !t.wasted, "{a} in {obs:?}");
            }
        }
    }

    /// The policies' mask refuses the wasted actions and, beside them,
    /// only an agenda action with nobody there.
    #[test]
    fn the_policy_mask_also_keeps_events_for_the_user() {
        let model = Model::new(Default::default());
        let (wasted, policy) = (ActionMask::of_model(&model), ActionMask::for_policy(&model));
        let mut obs = [0.0f32; OBS_SIZE];
        for kind in [AgendaKind::Activity, AgendaKind::Reminder] {
            obs[9] = kind as u8 as f32;
            for user in [0.0, 1.0] {
                obs[8] = user;
                let (w, p) = (wasted.allowed(&obs), policy.allowed(&obs));
                for a in Action::ALL {
                    let i = a.index();
                    let serves = model.clears(a).is_some();
                    assert_eq!(
                        p[i],
                        w[i] && !(serves && user == 0.0),
                        "{a}, {kind:?}, user {user}"
                    );
                }
            }
        }
    }

    #[test]
    fn greedy_skips_masked_actions() {
        let model = Model::new(Default::default());
        let mask = ActionMask::of_model(&model);
        // Lighted, alone, nothing pending: sleep and the user's actions are out.
        let mut obs = [0.0f32; OBS_SIZE];
        obs[7] = 1.0;
        let mut values = [0.0f32; 10];
        values[Action::Sleep.index()] = 9.0;
        values[Action::PlayWithUser.index()] = 8.0;
        values[Action::PlayAlone.index()] = 1.0;
        assert_eq!(mask.greedy(&obs, &values), Action::PlayAlone.index());
        obs[7] = 0.0;
        assert_eq!(mask.greedy(&obs, &values), Action::Sleep.index());
    }
}
