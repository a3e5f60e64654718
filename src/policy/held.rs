//! A policy whose decisions are held: it decides every `every` ticks and
//! repeats the decision in between (action repeat). A policy trained to be
//! held (a value preset's `action_repeat`) is measured as it was trained;
//! any other, held, shows what the hold costs it. A hold ends early for the
//! reasons of [`Model::hold_ends`] (an agenda event, the behaviour done or
//! unable to act, another need critical).

use super::{Decision, Policy, PolicyError, Situation};
use crate::model::{Model, Observation};

pub struct Held<P> {
    inner: P,
    every: u32,
    /// The decision being held and the ticks it has run.
    held: Option<(Decision, u32)>,
    last: Option<Observation>,
    model: Model,
}

impl<P: Policy> Held<P> {
    /// `every` ticks a decision (at least 1: 1 holds nothing).
    pub fn new(inner: P, every: u32, model: &Model) -> Self {
        Held {
            inner,
            every: every.max(1),
            held: None,
            last: None,
            model: model.clone(),
        }
    }

    /// The policy itself, deciding afresh on each call.
    pub fn inner_mut(&mut self) -> &mut P {
        &mut self.inner
    }
}

impl<P: Policy> Policy for Held<P> {
    fn name(&self) -> &str {
        self.inner.name()
    }

    fn decide(&mut self, situation: Situation<'_>) -> Result<Decision, PolicyError> {
        // A new episode decides afresh.
        if situation.env.is_some_and(|e| e.steps() == 0) {
            self.held = None;
        }
        let now = *situation.observation;
        let before = self.last.replace(now);
        if let Some((d, n)) = &mut self.held
            && *n < self.every
            && !before.is_some_and(|b| self.model.hold_ends(&b, &now, d.action))
        {
            *n += 1;
            return Ok(*d);
        }
        let d = self.inner.decide(situation)?;
        self.held = Some((d, 1));
        Ok(d)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::{Env, EnvOptions};
    use crate::eval::run_episodes;
    use crate::model::Action;

    /// Alternates two actions that can always act, one per decision.
    struct Cycle(usize);

    impl Policy for Cycle {
        fn name(&self) -> &str {
            "cycle"
        }

        fn decide(&mut self, _: Situation<'_>) -> Result<Decision, PolicyError> {
            self.0 += 1;
            Ok(Decision::action(
                [Action::PlayAlone, Action::Wait][self.0 % 2],
            ))
        }
    }

    #[test]
    fn a_held_policy_decides_every_n_ticks_and_when_an_agenda_event_arrives() {
        let mut held = Held::new(Cycle(0), 6, &crate::model::Model::new(Default::default()));
        let quiet = [0.0f32; 11];
        let mut event = quiet;
        event[9] = 2.0;
        event[10] = 3.0;
        let mut act = |obs: &Observation| held.decide(Situation::observed(obs)).unwrap().action;
        let first: Vec<Action> = (0..8).map(|_| act(&quiet)).collect();
        assert_eq!(first[..6], [Action::Wait; 6]);
        assert_eq!(first[6..], [Action::PlayAlone; 2]);
        // Mid-hold, an event arrives: decided at once; while it stays
        // pending, the new decision is held.
        assert_eq!(act(&event), Action::Wait);
        assert_eq!(act(&event), Action::Wait);
        assert_eq!(held.inner_mut().0, 3);
    }

    #[test]
    fn each_episode_starts_with_a_decision_of_its_own() {
        let options = EnvOptions {
            max_steps: 3,
            ..EnvOptions::default()
        };
        let mut env = Env::with_defaults(options);
        let mut held = Held::new(Cycle(0), 6, &crate::model::Model::new(Default::default()));
        run_episodes(&mut env, &mut held, 2, 1, |_, _, _| {});
        // Three steps an episode, under one hold: one decision each.
        assert_eq!(held.inner_mut().0, 2);
    }
}
