//! The article's four per-episode metrics (section IV-D), and behaviour
//! over time beside them.

use super::behaviour::Behaviours;
use crate::model::{Action, Process, Transition};
use serde::{Serialize, Serializer};
use std::fmt;

/// How an episode ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum End {
    /// Reached the step limit alive.
    Survived,
    /// A deficit reached the limit.
    Deficit(Process),
}

impl fmt::Display for End {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            End::Survived => f.write_str("survived"),
            End::Deficit(p) => write!(f, "{p} deficit"),
        }
    }
}

impl Serialize for End {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

/// Running sums over an episode's steps.
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeStats {
    pub reward: f64,
    pub steps: u32,
    pub phys_wb_sum: f64,
    pub social_reward: f64,
    pub social_available: f64,
    pub wasted: u32,
    pub behaviours: Behaviours,
}

impl EpisodeStats {
    /// `tick_s`: the seconds a step stands for.
    pub fn new(tick_s: f64) -> Self {
        EpisodeStats {
            reward: 0.0,
            steps: 0,
            phys_wb_sum: 0.0,
            social_reward: 0.0,
            social_available: 0.0,
            wasted: 0,
            behaviours: Behaviours::new(tick_s),
        }
    }

    pub fn record(&mut self, action: Action, t: &Transition) {
        self.behaviours.record(action);
        self.wasted += u32::from(t.wasted);
        self.reward += t.reward;
        self.steps += 1;
        self.phys_wb_sum += t.phys_wb;
        self.social_reward += t.social_reward;
        self.social_available += t.social_available;
    }

    pub fn summary(&self, death: Option<Process>) -> EpisodeSummary {
        let b = self.behaviours.summary();
        EpisodeSummary {
            reward: self.reward,
            steps: self.steps,
            physiological_wellbeing: if self.steps == 0 {
                0.0
            } else {
                self.phys_wb_sum / f64::from(self.steps)
            },
            social_wellbeing: social_wellbeing(self.social_reward, self.social_available),
            social_reward: self.social_reward,
            social_available: self.social_available,
            wasted_actions: if self.steps == 0 {
                0.0
            } else {
                100.0 * f64::from(self.wasted) / f64::from(self.steps)
            },
            changes_per_minute: b.changes_per_minute,
            mean_behaviour_s: b.mean_s,
            median_behaviour_s: b.median_s,
            one_tick_behaviours: 100.0 * b.one_tick_share,
            end: death.map_or(End::Survived, End::Deficit),
        }
    }
}

/// 100 x earned / available; an episode in which no event arrived had
/// nothing to fail, so it scores 100.
pub fn social_wellbeing(earned: f64, available: f64) -> f64 {
    if available > 0.0 {
        100.0 * earned / available
    } else {
        100.0
    }
}

/// One finished episode.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct EpisodeSummary {
    /// Sum of the step rewards.
    pub reward: f64,
    pub steps: u32,
    /// Mean PhysWb over the episode's steps.
    pub physiological_wellbeing: f64,
    pub social_wellbeing: f64,
    /// Raw social reward earned.
    pub social_reward: f64,
    /// Social reward the episode's events made available.
    #[serde(skip)]
    pub social_available: f64,
    /// Percent of the steps whose action could do nothing (needs unmet, or
    /// an agenda action without its event).
    pub wasted_actions: f64,
    /// Behaviour over time ([`Behaviours`]): how often the action changed,
    /// how long a behaviour lasted, the percent that lasted one step.
    pub changes_per_minute: f64,
    pub mean_behaviour_s: f64,
    pub median_behaviour_s: f64,
    pub one_tick_behaviours: f64,
    pub end: End,
}

/// Means over episodes, with the same metric keys.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct MeanSummary {
    pub reward: f64,
    pub steps: f64,
    pub physiological_wellbeing: f64,
    pub social_wellbeing: f64,
    pub social_reward: f64,
    pub wasted_actions: f64,
    pub changes_per_minute: f64,
    pub mean_behaviour_s: f64,
    pub median_behaviour_s: f64,
    pub one_tick_behaviours: f64,
}

impl MeanSummary {
    /// `None` for no episodes.
    pub fn of(episodes: &[EpisodeSummary]) -> Option<MeanSummary> {
        if episodes.is_empty() {
            return None;
        }
        let n = episodes.len() as f64;
        let mean = |f: fn(&EpisodeSummary) -> f64| episodes.iter().map(f).sum::<f64>() / n;
        Some(MeanSummary {
            reward: mean(|e| e.reward),
            steps: mean(|e| f64::from(e.steps)),
            physiological_wellbeing: mean(|e| e.physiological_wellbeing),
            social_wellbeing: mean(|e| e.social_wellbeing),
            social_reward: mean(|e| e.social_reward),
            wasted_actions: mean(|e| e.wasted_actions),
            changes_per_minute: mean(|e| e.changes_per_minute),
            mean_behaviour_s: mean(|e| e.mean_behaviour_s),
            median_behaviour_s: mean(|e| e.median_behaviour_s),
            one_tick_behaviours: mean(|e| e.one_tick_behaviours),
        })
    }
}
