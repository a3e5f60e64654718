//! A policy whose decisions are held: it decides every `every` ticks and
//! repeats the decision in between (action repeat). A policy trained to be
//! held (a value preset's `action_repeat`) is measured as it was trained;
//! any other, held, shows what the hold costs it. A hold ends early for the
//! reasons of [`Model::hold_ends`] (an agenda event, the behaviour done or
//! unable to act, another need critical). A policy trained with a switching
//! cost keeps its running behaviour unless another allowed action is better
//! by the cost ([`super::committed`]), or the behaviour ended for one of
//! those reasons or the behaviour layer can no longer run it.

use super::{Decision, Policy, PolicyError, Situation, committed};
use crate::model::{Model, Observation};

pub struct Held<P> {
    inner: P,
    every: u32,
    /// The decision being held and the ticks it has run.
    held: Option<(Decision, u32)>,
    last: Option<Observation>,
    model: Model,
    /// The switching cost, when it is not the policy's own.
    cost: Option<f32>,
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
            cost: None,
        }
    }

    /// Switching costs `cost` (in the policy's values) instead of what the
    /// policy says: a margin rule on any policy with values.
    pub fn switching(mut self, cost: f32) -> Self {
        self.cost = Some(cost);
        self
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

    fn switch_cost(&self) -> f32 {
        self.cost.unwrap_or_else(|| self.inner.switch_cost())
    }

    fn decide(&mut self, situation: Situation<'_>) -> Result<Decision, PolicyError> {
        // A new episode decides afresh.
        if situation.env.is_some_and(|e| e.steps() == 0) {
            self.held = None;
        }
        let now = *situation.observation;
        let before = self.last.replace(now);
        // The decision under way runs on, unless it ended for a reason of
        // its own.
        // A behaviour the layer can no longer run ended too.
        let allowed = situation.allowed;
        let running = self.held.filter(|(d, _)| {
            allowed[d.action.index()]
                && !before.is_some_and(|b| self.model.hold_ends(&b, &now, d.action))
        });
        if let (Some((d, n)), Some(_)) = (&mut self.held, running)
            && *n < self.every
        {
            *n += 1;
            return Ok(*d);
        }
        let mut d = self.inner.decide(situation)?;
        let cost = self.switch_cost();
        d.action = committed(&d, running.map(|(r, _)| r.action), cost, &allowed);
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

    /// Plays back action values, at a switching cost of 0.1.
    struct Scripted(Vec<[f32; Action::COUNT]>);

    impl Policy for Scripted {
        fn name(&self) -> &str {
            "scripted"
        }

        fn decide(&mut self, _: Situation<'_>) -> Result<Decision, PolicyError> {
            let v = self.0.remove(0);
            Ok(Decision {
                action: Action::ALL[crate::policy::greedy(&v)],
                values: Some(v),
            })
        }

        fn switch_cost(&self) -> f32 {
            0.1
        }
    }

    #[test]
    fn a_switching_cost_keeps_the_running_behaviour_unless_another_is_better_by_it() {
        let (play, wait) = (Action::PlayAlone.index(), Action::Wait.index());
        let values = |p: f32, w: f32| {
            let mut v = [0.0; Action::COUNT];
            (v[play], v[wait]) = (p, w);
            v
        };
        let script = vec![
            values(1.0, 0.5),  // play starts
            values(1.0, 1.05), // wait better by 0.05: play goes on
            values(1.0, 1.2),  // by 0.2: wait
            values(1.05, 1.0), // play better by 0.05: wait goes on
            values(1.05, 1.0), // an agenda event ends the behaviour: play
        ];
        let model = crate::model::Model::new(Default::default());
        let mut held = Held::new(Scripted(script), 1, &model);
        let quiet = [0.0f32; 11];
        let mut event = quiet;
        event[9] = 2.0;
        event[10] = 3.0;
        let got: Vec<Action> = [quiet, quiet, quiet, quiet, event]
            .iter()
            .map(|obs| held.decide(Situation::observed(obs)).unwrap().action)
            .collect();
        use Action::{PlayAlone as P, Wait as W};
        assert_eq!(got, [P, P, W, W, P]);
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
