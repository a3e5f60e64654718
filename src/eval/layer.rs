//! A simulated behaviour layer that says no: behaviours it refuses (always,
//! or with a chance) and behaviours it aborts after a time, as a robot with
//! a broken motor or a flaky speaker does. `sim` runs a policy against one
//! to show what it costs Mini; the decisions keep the same book of
//! put-aside behaviours as the node ([`crate::policy::aside`]): a refused
//! behaviour is left out for 10 s, doubling each time it fails again, one
//! aborted after it ran for 5 s, and the running behaviour is kept among
//! the allowed ones.
//!
//! Timing follows the node: a goal refused at a tick is known at the next
//! one (Mini idles for that step); an abort `t` seconds into a goal is
//! known at the first tick at or after it.

use crate::model::Action;
use crate::policy::{Allowed, Aside};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// What the simulated layer does with each behaviour.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LayerConfig {
    /// Per action, the chance that the layer refuses a goal of it (1:
    /// always, a behaviour that does not work on this robot).
    pub refuse: [f64; Action::COUNT],
    /// Per action, the seconds after which the layer aborts a goal of it.
    pub abort_after_s: [Option<f64>; Action::COUNT],
    /// Behaviours the deployment says are unavailable: never asked for
    /// (the node's `unavailable_behaviours`).
    pub unavailable: Vec<Action>,
}

impl LayerConfig {
    /// Whether the layer does everything it is asked (the article's world).
    pub fn is_perfect(&self) -> bool {
        self.refuse.iter().all(|&p| p == 0.0)
            && self.abort_after_s.iter().all(Option::is_none)
            && self.unavailable.is_empty()
    }

    /// What it does, in a line (`play_alone refused, play_with_user aborted
    /// after 1 s`).
    pub fn describe(&self) -> String {
        let mut parts = Vec::new();
        for a in Action::ALL {
            match self.refuse[a.index()] {
                p if p >= 1.0 => parts.push(format!("{a} refused")),
                p if p > 0.0 => parts.push(format!("{a} refused with chance {p}")),
                _ => {}
            }
            if let Some(t) = self.abort_after_s[a.index()] {
                parts.push(format!("{a} aborted after {t} s"));
            }
        }
        for a in &self.unavailable {
            parts.push(format!("{a} unavailable"));
        }
        parts.join(", ")
    }
}

/// What the layer said over a run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LayerCounts {
    pub refused: u64,
    pub aborted: u64,
}

pub struct SimLayer {
    cfg: LayerConfig,
    step_ns: i64,
    rng: ChaCha8Rng,
    aside: Aside,
    /// The goal that runs: its action and the step it started.
    running: Option<(Action, u32)>,
    pub counts: LayerCounts,
}

/// Mixed into an episode's seed for the layer's own draws, so that they do
/// not follow the world's.
const SEED_SALT: u64 = 0x6c61_7965_725f_6e6f;

impl SimLayer {
    pub fn new(cfg: LayerConfig, step_seconds: f64) -> Self {
        let mut aside = Aside::default();
        aside.set_configured(&cfg.unavailable);
        SimLayer {
            cfg,
            step_ns: (step_seconds * 1e9).round() as i64,
            rng: ChaCha8Rng::seed_from_u64(SEED_SALT),
            aside,
            running: None,
            counts: LayerCounts::default(),
        }
    }

    /// A new episode, seeded with the episode's seed: nothing runs and
    /// nothing failed yet (the deployment's word stands).
    pub fn reset(&mut self, seed: u64) {
        self.rng = ChaCha8Rng::seed_from_u64(seed ^ SEED_SALT);
        self.aside = Aside::default();
        self.aside.set_configured(&self.cfg.unavailable);
        self.running = None;
    }

    fn now(&self, step: u32) -> i64 {
        i64::from(step) * self.step_ns
    }

    /// Before the decision at `step`: an abort that came since, then the
    /// actions that may be decided.
    pub fn allowed(&mut self, step: u32) -> Allowed {
        let now = self.now(step);
        if let Some((a, from)) = self.running
            && let Some(t) = self.cfg.abort_after_s[a.index()]
            && f64::from(step - from) * self.step_ns as f64 / 1e9 >= t
        {
            self.aside
                .cut_short(a, now, &format!("aborted after {t} s"));
            self.counts.aborted += 1;
            self.running = None;
        }
        self.aside.allowed(now)
    }

    /// The action decided at `step`: what the robot performs during the
    /// step (`wait` when the layer refused it).
    pub fn perform(&mut self, action: Action, step: u32) -> Action {
        match self.running {
            Some((a, _)) if a == action => return action,
            // Replaced while it ran: it ran as asked.
            Some((a, _)) => {
                self.aside.succeeded(a);
            }
            None => {}
        }
        self.running = None;
        let p = self.cfg.refuse[action.index()];
        let refused =
            action != Action::Wait && (p >= 1.0 || (p > 0.0 && self.rng.random::<f64>() < p));
        if refused {
            // Known at the next tick, as the node hears the answer.
            let known = self.now(step) + self.step_ns;
            self.aside.failed(action, known, "refused");
            self.counts.refused += 1;
            return Action::Wait;
        }
        self.running = Some((action, step));
        action
    }

    /// The behaviours this layer made unavailable, and why.
    pub fn unavailable(&self) -> Vec<(Action, String)> {
        self.aside.unavailable()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_refused_behaviour_idles_one_step_and_is_left_out_ten_seconds() {
        let mut cfg = LayerConfig::default();
        cfg.refuse[Action::PlayAlone.index()] = 1.0;
        let mut layer = SimLayer::new(cfg, 0.5);
        layer.reset(1);
        assert!(layer.allowed(0)[Action::PlayAlone.index()]);
        assert_eq!(layer.perform(Action::PlayAlone, 0), Action::Wait);
        // Known at step 1, aside until 10.5 s (step 21).
        assert!(!layer.allowed(1)[Action::PlayAlone.index()]);
        assert!(!layer.allowed(20)[Action::PlayAlone.index()]);
        assert!(layer.allowed(21)[Action::PlayAlone.index()]);
        assert_eq!(layer.counts.refused, 1);
    }

    #[test]
    fn an_aborted_behaviour_runs_its_time_then_is_left_out() {
        let mut cfg = LayerConfig::default();
        cfg.abort_after_s[Action::PlayWithUser.index()] = Some(1.0);
        let mut layer = SimLayer::new(cfg, 0.5);
        layer.reset(1);
        let ran: Vec<Action> = (0..2)
            .map(|s| {
                assert!(layer.allowed(s)[Action::PlayWithUser.index()]);
                layer.perform(Action::PlayWithUser, s)
            })
            .collect();
        assert_eq!(ran, [Action::PlayWithUser; 2]);
        // One second in (step 2), it is aborted.
        assert!(!layer.allowed(2)[Action::PlayWithUser.index()]);
        assert_eq!(layer.counts.aborted, 1);
        assert_eq!(layer.perform(Action::Talk, 2), Action::Talk);
    }

    #[test]
    fn chance_refusals_follow_the_episode_seed() {
        let mut cfg = LayerConfig::default();
        cfg.refuse[Action::Talk.index()] = 0.5;
        let run = |seed| {
            let mut layer = SimLayer::new(cfg.clone(), 0.5);
            layer.reset(seed);
            (0..200u32)
                .map(|s| {
                    layer.allowed(s);
                    // Alternate so that each step starts a new goal.
                    let a = [Action::Talk, Action::Wait][s as usize % 2];
                    layer.perform(a, s)
                })
                .collect::<Vec<_>>()
        };
        assert_eq!(run(7), run(7));
        assert_ne!(run(7), run(8));
    }
}
