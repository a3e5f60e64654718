//! Behaviours the behaviour layer cannot run: put aside, so that decisions
//! are made among the others. A refused behaviour (or one aborted before it
//! ran) is left out for [`FIRST_NS`], and for twice as long each time it
//! fails again, up to [`LONGEST_NS`], until it runs; after
//! [`UNAVAILABLE_AFTER`] failures in a row it counts as unavailable, and is
//! reported once. One that ran and was then aborted works, for a while: it
//! is left out for [`FIRST_NS`] each time, no longer. A
//! deployment can name behaviours unavailable from the start (a motor
//! known broken): those are never asked for.
//!
//! The decision loop (node and replay) and the simulator's behaviour layer
//! (`eval::layer`) keep the same book, so that `sim` shows what a robot
//! whose layer says no would do.

use crate::model::Action;
use serde::{Deserialize, Serialize};

/// How long a behaviour is left out after its first failure.
pub const FIRST_NS: i64 = 10_000_000_000;

/// How long a behaviour that ran and was then aborted is left out.
pub const CUT_SHORT_NS: i64 = 5_000_000_000;

/// The longest it is left out: five minutes and twenty seconds, six
/// doublings of [`FIRST_NS`].
pub const LONGEST_NS: i64 = 320_000_000_000;

/// Failures in a row after which a behaviour counts as unavailable.
pub const UNAVAILABLE_AFTER: u32 = 3;

/// Which actions may be decided at a tick.
pub type Allowed = [bool; Action::COUNT];

/// Every action allowed.
pub const ALL_ALLOWED: Allowed = [true; Action::COUNT];

/// One behaviour's failures since it last ran to its end.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Failures {
    action: Action,
    /// Failures in a row.
    count: u32,
    /// Left out until this time.
    until_ns: i64,
    /// What the layer said the last time.
    reason: String,
}

/// A behaviour that turned unavailable, to be reported once.
#[derive(Clone, Debug, PartialEq)]
pub struct Unavailable {
    pub action: Action,
    pub failures: u32,
    pub reason: String,
    /// For how long it is left out now.
    pub aside_ns: i64,
}

/// The book of behaviours put aside.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Aside {
    #[serde(default)]
    failed: Vec<Failures>,
    /// Unavailable by the deployment's word.
    #[serde(default)]
    configured: Vec<Action>,
}

/// How long the `count`-th failure in a row leaves a behaviour out.
pub fn aside_for(count: u32) -> i64 {
    let doublings = count.saturating_sub(1).min(31);
    FIRST_NS.saturating_mul(1i64 << doublings).min(LONGEST_NS)
}

impl Aside {
    /// `a` was refused or aborted at `now_ns`, for `reason`: left out for
    /// longer than last time. The report that it is unavailable when this
    /// failure makes it so.
    pub fn failed(&mut self, a: Action, now_ns: i64, reason: &str) -> Option<Unavailable> {
        let k = match self.failed.iter().position(|f| f.action == a) {
            Some(k) => k,
            None => {
                self.failed.push(Failures {
                    action: a,
                    count: 0,
                    until_ns: now_ns,
                    reason: String::new(),
                });
                self.failed.len() - 1
            }
        };
        let f = &mut self.failed[k];
        f.count = f.count.saturating_add(1);
        let aside_ns = aside_for(f.count);
        f.until_ns = now_ns.saturating_add(aside_ns);
        f.reason = reason.to_string();
        (f.count == UNAVAILABLE_AFTER).then(|| Unavailable {
            action: a,
            failures: f.count,
            reason: f.reason.clone(),
            aside_ns,
        })
    }

    /// `a` ran, then the layer aborted it at `now_ns`: it works, for a
    /// while. Its failures are forgotten, and it is left out for
    /// [`FIRST_NS`] only, so that it is asked for again, never every tick
    /// and never doubling towards unavailable. Whether it had been reported
    /// unavailable (and is now back).
    pub fn cut_short(&mut self, a: Action, now_ns: i64, reason: &str) -> bool {
        let was = self.succeeded(a);
        self.failed.push(Failures {
            action: a,
            count: 0,
            until_ns: now_ns.saturating_add(CUT_SHORT_NS),
            reason: reason.to_string(),
        });
        was
    }

    /// `a` ran to its end: its failures are forgotten. Whether it had been
    /// reported unavailable (and is now back).
    pub fn succeeded(&mut self, a: Action) -> bool {
        let was = self.is_unavailable(a);
        self.failed.retain(|f| f.action != a);
        was && !self.configured.contains(&a)
    }

    /// Whether `a` is left out at `now_ns`.
    pub fn is_aside(&self, a: Action, now_ns: i64) -> bool {
        self.configured.contains(&a)
            || self
                .failed
                .iter()
                .any(|f| f.action == a && f.until_ns > now_ns)
    }

    /// The actions that may be decided at `now_ns`. `wait` always may: it
    /// asks nothing of the layer.
    pub fn allowed(&self, now_ns: i64) -> Allowed {
        let mut out = ALL_ALLOWED;
        for a in Action::ALL {
            out[a.index()] = a == Action::Wait || !self.is_aside(a, now_ns);
        }
        out
    }

    /// Until when `a` is left out after its failures, if it failed.
    pub fn until(&self, a: Action) -> Option<i64> {
        self.failed
            .iter()
            .find(|f| f.action == a)
            .map(|f| f.until_ns)
    }

    /// Whether nothing is left out at any time (the fast path).
    pub fn is_empty(&self) -> bool {
        self.failed.is_empty() && self.configured.is_empty()
    }

    /// Whether `a` failed [`UNAVAILABLE_AFTER`] times in a row, or the
    /// deployment says so.
    pub fn is_unavailable(&self, a: Action) -> bool {
        self.configured.contains(&a)
            || self
                .failed
                .iter()
                .any(|f| f.action == a && f.count >= UNAVAILABLE_AFTER)
    }

    /// The unavailable behaviours and why, in action order.
    pub fn unavailable(&self) -> Vec<(Action, String)> {
        Action::ALL
            .into_iter()
            .filter(|&a| self.is_unavailable(a))
            .map(|a| {
                let why = if self.configured.contains(&a) {
                    "unavailable_behaviours".to_string()
                } else {
                    self.failed
                        .iter()
                        .find(|f| f.action == a)
                        .map(|f| format!("{} failures in a row: {}", f.count, f.reason))
                        .unwrap_or_default()
                };
                (a, why)
            })
            .collect()
    }

    /// The behaviours the deployment says are unavailable (replacing those
    /// it said before). `wait` cannot be one: it is left out of the set.
    pub fn set_configured(&mut self, actions: &[Action]) {
        self.configured = Action::ALL
            .into_iter()
            .filter(|a| *a != Action::Wait && actions.contains(a))
            .collect();
    }

    pub fn configured(&self) -> &[Action] {
        &self.configured
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const S: i64 = 1_000_000_000;

    #[test]
    fn each_failure_in_a_row_doubles_the_time_aside_up_to_the_limit() {
        let times: Vec<i64> = (1..=9).map(aside_for).collect();
        assert_eq!(
            times,
            [10, 20, 40, 80, 160, 320, 320, 320, 320].map(|s| s * S)
        );
        assert_eq!(aside_for(u32::MAX), LONGEST_NS);
    }

    #[test]
    fn a_refused_behaviour_is_left_out_until_its_time_and_reported_unavailable_once() {
        let mut b = Aside::default();
        let a = Action::PlayAlone;
        assert!(b.failed(a, 0, "motor fault").is_none());
        assert!(b.is_aside(a, 9 * S) && !b.is_aside(a, 10 * S));
        assert!(b.failed(a, 10 * S, "motor fault").is_none());
        assert!(b.is_aside(a, 29 * S) && !b.is_aside(a, 30 * S));
        let u = b
            .failed(a, 30 * S, "motor fault")
            .expect("the third failure");
        assert_eq!((u.failures, u.aside_ns), (3, 40 * S));
        assert_eq!(u.reason, "motor fault");
        assert!(b.is_unavailable(a));
        assert!(!b.allowed(69 * S)[a.index()] && b.allowed(70 * S)[a.index()]);
        // Reported once: the fourth failure says nothing new.
        assert!(b.failed(a, 70 * S, "motor fault").is_none());
        assert_eq!(
            b.unavailable(),
            [(a, "4 failures in a row: motor fault".to_string())]
        );
        // A behaviour that runs to its end is back, its count forgotten.
        assert!(b.succeeded(a));
        assert!(!b.is_aside(a, 71 * S) && !b.is_unavailable(a));
        assert!(b.failed(a, 200 * S, "motor fault").is_none());
        assert!(!b.is_aside(a, 210 * S));
    }

    /// A behaviour aborted after it ran works, for a while: left out for
    /// the same short time after each abort, never doubling, never
    /// unavailable; an abort also forgets the refusals before it.
    #[test]
    fn a_behaviour_cut_short_is_left_out_briefly_each_time() {
        let mut b = Aside::default();
        let a = Action::PlayWithUser;
        b.failed(a, 0, "busy");
        b.failed(a, 10 * S, "busy");
        let mut t = 30 * S;
        for _ in 0..10 {
            assert!(!b.cut_short(a, t, "motor stalled"));
            assert!(b.is_aside(a, t + CUT_SHORT_NS - 1));
            assert!(!b.is_aside(a, t + CUT_SHORT_NS));
            t += 6 * S;
        }
        assert!(!b.is_unavailable(a) && b.unavailable().is_empty());
        // One unavailable before is back with it.
        for k in 0..3 {
            b.failed(a, t + k * S, "busy");
        }
        assert!(b.is_unavailable(a));
        assert!(b.cut_short(a, t + 400 * S, "motor stalled"));
        assert!(!b.is_unavailable(a));
    }

    #[test]
    fn configured_behaviours_are_never_allowed_and_wait_always_is() {
        let mut b = Aside::default();
        b.set_configured(&[Action::Talk, Action::Wait]);
        assert_eq!(b.configured(), [Action::Talk]);
        let allowed = b.allowed(i64::MAX);
        assert!(!allowed[Action::Talk.index()]);
        assert_eq!(allowed.iter().filter(|x| **x).count(), Action::COUNT - 1);
        assert!(
            !b.succeeded(Action::Talk),
            "still unavailable by configuration"
        );
        assert!(!b.allowed(0)[Action::Talk.index()]);
        b.failed(Action::Wait, 0, "no");
        assert!(b.allowed(0)[Action::Wait.index()]);
        b.set_configured(&[]);
        assert!(b.allowed(0)[Action::Talk.index()]);
    }
}
