//! Baseline policies: random, the homeostatic heuristic, and a constant one.

use super::{ALL_ALLOWED, Allowed, Decision, Policy, PolicyError, Situation};
use crate::model::{Action, AgendaKind, Model, Need, Observation, Process};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Uniform over the ten actions, from its own seeded stream.
#[derive(Clone, Debug)]
pub struct RandomPolicy {
    rng: ChaCha8Rng,
}

impl RandomPolicy {
    pub fn new(seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        // Another stream than the world's, which may share the seed.
        rng.set_stream(1);
        RandomPolicy { rng }
    }
}

impl Policy for RandomPolicy {
    fn name(&self) -> &str {
        "random"
    }

    fn decide(&mut self, _: Situation<'_>) -> Result<Decision, PolicyError> {
        Ok(Decision::action(
            Action::ALL[self.rng.random_range(0..Action::COUNT)],
        ))
    }
}

/// Always the same action.
#[derive(Clone, Debug)]
pub struct Always {
    action: Action,
    name: String,
}

impl Always {
    pub fn new(action: Action) -> Self {
        Always {
            action,
            name: format!("always:{action}"),
        }
    }
}

impl Policy for Always {
    fn name(&self) -> &str {
        &self.name
    }

    fn decide(&mut self, _: Situation<'_>) -> Result<Decision, PolicyError> {
        Ok(Decision::action(self.action))
    }
}

/// The classic homeostatic rule, reading only the observation:
/// serve a pending agenda event while the user is present; otherwise act on
/// the most intense motivation with the action that best reduces its
/// deficit, calling the user when that action needs an absent user and
/// falling to the next motivation when it needs a dark room that is lit.
#[derive(Clone, Debug)]
pub struct Heuristic {
    /// Per process, the action with the largest deficit-reducing effect.
    remedy: [Option<Action>; Process::COUNT],
    needs: [Need; Action::COUNT],
    serves_activity: Action,
    serves_reminder: Action,
}

impl Heuristic {
    /// Derives the remedies from the model's own tables.
    pub fn new(model: &Model) -> Self {
        let remedy = Process::ALL.map(|p| {
            let toward_ideal = if model.ideal(p) >= 50.0 { 1.0 } else { -1.0 };
            Action::ALL
                .into_iter()
                .map(|a| (a, toward_ideal * model.effect(a, p)))
                .filter(|&(_, gain)| gain > 0.0)
                .fold(None, |best: Option<(Action, f64)>, (a, g)| match best {
                    Some((_, bg)) if bg >= g => best,
                    _ => Some((a, g)),
                })
                .map(|(a, _)| a)
        });
        let serving = |kind| {
            Action::ALL
                .into_iter()
                .find(|&a| model.clears(a) == Some(kind))
                .expect("validated config: one action serves each agenda kind")
        };
        Heuristic {
            remedy,
            needs: Action::ALL.map(|a| model.needs(a)),
            serves_activity: serving(AgendaKind::Activity),
            serves_reminder: serving(AgendaKind::Reminder),
        }
    }
}

impl Policy for Heuristic {
    fn name(&self) -> &str {
        "heuristic"
    }

    fn decide(&mut self, situation: Situation<'_>) -> Result<Decision, PolicyError> {
        Ok(Decision::action(
            self.choose_among(situation.observation, &situation.allowed),
        ))
    }
}

impl Heuristic {
    /// The rule itself; it never fails.
    pub fn choose(&self, obs: &Observation) -> Action {
        self.choose_among(obs, &ALL_ALLOWED)
    }

    /// The rule with only the `allowed` actions (the behaviour layer
    /// cannot run the others now): a need whose remedy is left out falls
    /// to the next need, as one that needs a dark room in the light does.
    pub fn choose_among(&self, obs: &Observation, allowed: &Allowed) -> Action {
        let ok = |a: Action| allowed[a.index()];
        let lighted = obs[7] > 0.5;
        let user = obs[8] > 0.5;
        if user {
            match obs[9] as u8 {
                1 if ok(self.serves_activity) => return self.serves_activity,
                2 if ok(self.serves_reminder) => return self.serves_reminder,
                _ => {}
            }
        }
        let mut order: [usize; Process::COUNT] = std::array::from_fn(|i| i);
        // Most intense first; the sort is stable, so ties keep table order.
        order.sort_by(|&a, &b| obs[b].total_cmp(&obs[a]));
        for i in order {
            let Some(action) = self.remedy[i].filter(|&a| ok(a)) else {
                continue;
            };
            match self.needs[action.index()] {
                Need::User if !user && ok(Action::CallUser) => return Action::CallUser,
                Need::User if !user => continue,
                Need::Dark if lighted => continue,
                _ => return action,
            }
        }
        Action::Wait
    }
}
