//! Behaviour over time: what a person watching Mini sees. A behaviour is a
//! run of consecutive ticks with the same action; per-step quality says
//! nothing about how often it changes or how long each one lasts.

use crate::model::Action;
use serde::Serialize;
use std::collections::BTreeMap;

/// Counts behaviours as actions arrive, tick by tick. Memory stays bounded
/// over days: lengths are kept as a histogram, not a list.
#[derive(Clone, Debug, PartialEq)]
pub struct Behaviours {
    tick_s: f64,
    /// The running behaviour and its length in ticks.
    current: Option<(Action, u64)>,
    /// Finished behaviours: length in ticks -> how many.
    lengths: BTreeMap<u64, u64>,
    ticks: [u64; Action::COUNT],
    changes: u64,
}

impl Behaviours {
    /// `tick_s`: the seconds one tick (one step) stands for.
    pub fn new(tick_s: f64) -> Self {
        Behaviours {
            tick_s,
            current: None,
            lengths: BTreeMap::new(),
            ticks: [0; Action::COUNT],
            changes: 0,
        }
    }

    /// The action of one more tick.
    pub fn record(&mut self, action: Action) {
        self.ticks[action.index()] += 1;
        match &mut self.current {
            Some((running, n)) if *running == action => *n += 1,
            Some((_, n)) => {
                *self.lengths.entry(*n).or_default() += 1;
                self.changes += 1;
                self.current = Some((action, 1));
            }
            None => self.current = Some((action, 1)),
        }
    }

    /// Adds another stretch (another episode): its behaviours count as
    /// they were, and no change is counted between the two.
    pub fn merge(&mut self, other: &Behaviours) {
        for (len, n) in other.finished() {
            *self.lengths.entry(len).or_default() += n;
        }
        self.close();
        for (mine, theirs) in self.ticks.iter_mut().zip(other.ticks) {
            *mine += theirs;
        }
        self.changes += other.changes;
    }

    /// Ends the running behaviour (the end of an episode or a session).
    fn close(&mut self) {
        if let Some((_, n)) = self.current.take() {
            *self.lengths.entry(n).or_default() += 1;
        }
    }

    /// The finished behaviours and the running one, as (length, count).
    fn finished(&self) -> impl Iterator<Item = (u64, u64)> + '_ {
        let running = self.current.map(|(_, n)| (n, 1));
        self.lengths.iter().map(|(&l, &n)| (l, n)).chain(running)
    }

    /// The action of the running behaviour and how long it has run, in s.
    pub fn running(&self) -> Option<(Action, f64)> {
        self.current.map(|(a, n)| (a, n as f64 * self.tick_s))
    }

    pub fn summary(&self) -> BehaviourSummary {
        let ticks: u64 = self.ticks.iter().sum();
        let mut hist: BTreeMap<u64, u64> = BTreeMap::new();
        for (len, n) in self.finished() {
            *hist.entry(len).or_default() += n;
        }
        let behaviours: u64 = hist.values().sum();
        let minutes = ticks as f64 * self.tick_s / 60.0;
        let ratio = |a: f64, b: f64| if b > 0.0 { a / b } else { 0.0 };
        BehaviourSummary {
            changes: self.changes,
            changes_per_minute: ratio(self.changes as f64, minutes),
            behaviours,
            mean_s: ratio(ticks as f64 * self.tick_s, behaviours as f64),
            median_s: median(&hist) as f64 * self.tick_s,
            one_tick_share: ratio(hist.get(&1).copied().unwrap_or(0) as f64, behaviours as f64),
            time_share: Action::ALL
                .iter()
                .filter(|a| self.ticks[a.index()] > 0)
                .map(|a| {
                    let share = ratio(self.ticks[a.index()] as f64, ticks as f64);
                    (a.name().to_string(), share)
                })
                .collect(),
        }
    }
}

/// The lower median of a histogram (0 when empty): a length that occurred.
fn median(hist: &BTreeMap<u64, u64>) -> u64 {
    let total: u64 = hist.values().sum();
    let mut seen = 0;
    for (&len, &n) in hist {
        seen += n;
        if 2 * seen >= total {
            return len;
        }
    }
    0
}

/// Behaviour over a stretch of ticks. The running behaviour counts as one,
/// as long as it has run so far.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct BehaviourSummary {
    /// Ticks whose action differs from the tick before.
    pub changes: u64,
    pub changes_per_minute: f64,
    pub behaviours: u64,
    /// Mean and median length of a behaviour, in seconds.
    pub mean_s: f64,
    pub median_s: f64,
    /// The fraction of behaviours that lasted a single tick.
    pub one_tick_share: f64,
    /// The fraction of the ticks each action ran (actions that never ran
    /// are left out).
    pub time_share: BTreeMap<String, f64>,
}

impl BehaviourSummary {
    /// One line for people: the rate, the lengths, where the time went
    /// (most first).
    pub fn line(&self) -> String {
        let mut share: Vec<_> = self.time_share.iter().collect();
        share.sort_by(|a, b| b.1.total_cmp(a.1));
        let share: Vec<String> = share
            .iter()
            .map(|(a, s)| format!("{a} {:.0}%", 100.0 * *s))
            .collect();
        format!(
            "{:.1} changes/min, behaviours {:.1} s mean, {:.1} s median, {:.0}% one tick; time: {}",
            self.changes_per_minute,
            self.mean_s,
            self.median_s,
            100.0 * self.one_tick_share,
            share.join(", ")
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use Action::*;

    fn of(actions: &[Action]) -> Behaviours {
        let mut b = Behaviours::new(0.5);
        actions.iter().for_each(|&a| b.record(a));
        b
    }

    #[test]
    fn runs_of_one_action_are_one_behaviour() {
        // sleep x4, wait, talk x3: three behaviours, two changes in 4 s.
        let s = of(&[Sleep, Sleep, Sleep, Sleep, Wait, Talk, Talk, Talk]).summary();
        assert_eq!((s.changes, s.behaviours), (2, 3));
        assert!((s.changes_per_minute - 30.0).abs() < 1e-12);
        assert!((s.mean_s - 4.0 / 3.0).abs() < 1e-12);
        assert_eq!(s.median_s, 1.5);
        assert!((s.one_tick_share - 1.0 / 3.0).abs() < 1e-12);
        assert_eq!(s.time_share["sleep"], 0.5);
        assert_eq!(s.time_share["wait"], 0.125);
        assert!(!s.time_share.contains_key("meditate"));
        assert_eq!(of(&[Sleep, Sleep, Wait]).running(), Some((Wait, 0.5)));
    }

    #[test]
    fn a_change_every_tick_is_120_a_minute() {
        let flips: Vec<Action> = (0..120).map(|i| [Sleep, Wait][i % 2]).collect();
        let s = of(&flips).summary();
        assert_eq!(s.changes, 119);
        assert!((s.changes_per_minute - 119.0).abs() < 1e-9);
        assert_eq!((s.one_tick_share, s.median_s, s.mean_s), (1.0, 0.5, 0.5));
    }

    #[test]
    fn episodes_merge_without_a_change_between_them() {
        let mut pooled = of(&[Sleep, Sleep, Wait]);
        pooled.merge(&of(&[Wait, Wait]));
        let s = pooled.summary();
        // sleep x2 | wait ; wait x2: the second episode's wait is its own.
        assert_eq!((s.changes, s.behaviours), (1, 3));
        assert_eq!(s.median_s, 1.0);
        assert_eq!(s.time_share["wait"], 0.6);
    }

    #[test]
    fn nothing_recorded_is_all_zero() {
        let s = Behaviours::new(0.5).summary();
        assert_eq!(s, BehaviourSummary::default());
    }
}
