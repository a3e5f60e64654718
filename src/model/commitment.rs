//! When a held decision ends before its hold runs out: for a reason a
//! person accepts, read from two consecutive observations alone (so that
//! training, the simulator and the node end holds alike). A behaviour ends
//! when
//! - an agenda event arrives;
//! - it can no longer act: the user it needs left, or the light came on
//!   during sleep;
//! - what it was for is done: `call_user` once the user came, an agenda
//!   action once its event is served. (Ending a behaviour when its need is
//!   met was tried and dropped: the shipped policy tops up needs that are
//!   all but met, so nearly every hold ended at once, at 99 changes a
//!   minute.)
//! - another need turns critical: a motivation it does not serve crosses
//!   [`CRITICAL_MOTIVATION`];
//! - a critical need it does not serve can now be served: the light went
//!   out while sleep is critical, the user came while a need that wants
//!   the user is.

use super::{Action, Model, Need, Observation, Process};

/// A motivation (0..100, the observation's scale) at or above this is
/// critical: a behaviour serving another need breaks off when one crosses
/// it.
pub const CRITICAL_MOTIVATION: f32 = 50.0;

/// An effect smaller than this per step is a side effect, not what the
/// action is for (sleep's energy, meditation's).
const MAIN_EFFECT: f64 = 1.0;

/// An agenda event arrived between two observations (a pending event, and
/// not the one pending before).
pub fn agenda_arrived(before: &Observation, now: &Observation) -> bool {
    now[9] != 0.0 && (now[9], now[10]) != (before[9], before[10])
}

impl Model {
    /// Whether `a` is for process `p`: it moves it towards its ideal by at
    /// least [`MAIN_EFFECT`] a step.
    fn serves(&self, a: Action, p: Process) -> bool {
        let e = self.effect(a, p);
        let towards = if self.ideal(p) >= 50.0 { e } else { -e };
        towards >= MAIN_EFFECT
    }

    /// Whether `held`, held from `before` to `now` (consecutive ticks),
    /// should end now: see the module's reasons.
    pub fn hold_ends(&self, before: &Observation, now: &Observation, held: Action) -> bool {
        if agenda_arrived(before, now) {
            return true;
        }
        let (lit, user) = (now[7] != 0.0, now[8] != 0.0);
        let cannot = match self.needs(held) {
            Need::None => false,
            Need::User => !user,
            Need::Dark => lit,
        };
        let done = match held {
            Action::CallUser => user && before[8] == 0.0,
            _ if self.clears(held).is_some() => now[9] == 0.0 && before[9] != 0.0,
            _ => false,
        };
        let opened = |need: Need| match need {
            Need::None => false,
            Need::User => user && before[8] == 0.0,
            Need::Dark => !lit && before[7] != 0.0,
        };
        // Called every step in training: no allocation here.
        let critical = Process::ALL.into_iter().any(|p| {
            let i = p.index();
            let crossed = before[i] < CRITICAL_MOTIVATION && now[i] >= CRITICAL_MOTIVATION;
            let servable = now[i] >= CRITICAL_MOTIVATION
                && Action::ALL
                    .into_iter()
                    .any(|a| self.serves(a, p) && opened(self.needs(a)));
            !self.serves(held, p) && (crossed || servable)
        });
        cannot || done || critical
    }
}
