//! Running a policy (or the planner) for whole episodes, scoring the
//! results, and selecting among candidate policy files ([`select`]).

pub mod layer;
pub mod sawtooth;
pub mod select;
pub mod sense;

use crate::env::{End, Env, EpisodeSummary, MeanSummary};
use crate::model::Action;
use crate::policy::{ALL_ALLOWED, Policy, Situation, committed};
pub use layer::{LayerConfig, SimLayer};

/// Runs `episodes` episodes; episode `i` is reset with seed `seed + i`, so
/// any one of them can be rerun alone. `on_episode` sees each episode's
/// summary and the environment it ended in (its behaviours, for one).
pub fn run_episodes<P: Policy + ?Sized>(
    env: &mut Env,
    policy: &mut P,
    episodes: u32,
    seed: u64,
    on_episode: impl FnMut(u32, &EpisodeSummary, &Env),
) -> Vec<EpisodeSummary> {
    run_episodes_with(env, policy, None, episodes, seed, on_episode)
}

/// [`run_episodes`] with a behaviour layer that may say no: each decision
/// is made among the behaviours it can run now, and the model credits what
/// it ran.
pub fn run_episodes_with<P: Policy + ?Sized>(
    env: &mut Env,
    policy: &mut P,
    mut layer: Option<&mut SimLayer>,
    episodes: u32,
    seed: u64,
    mut on_episode: impl FnMut(u32, &EpisodeSummary, &Env),
) -> Vec<EpisodeSummary> {
    let mut out = Vec::with_capacity(episodes as usize);
    for i in 0..episodes {
        let episode_seed = seed.wrapping_add(u64::from(i));
        env.reset(Some(episode_seed));
        if let Some(l) = layer.as_deref_mut() {
            l.reset(episode_seed);
        }
        let summary = loop {
            let observation = env.observation();
            let allowed = layer
                .as_deref_mut()
                .map_or(ALL_ALLOWED, |l| l.allowed(env.steps()));
            let situation = Situation {
                observation: &observation,
                env: Some(env),
                allowed,
            };
            // As on the robot without its fallback: a policy that cannot
            // decide waits.
            let action = policy
                .decide(situation)
                .ok()
                .filter(|d| d.is_finite())
                .map_or(Action::Wait, |d| committed(&d, None, 0.0, &allowed));
            let performed = layer
                .as_deref_mut()
                .map_or(action, |l| l.perform(action, env.steps()));
            let step = env
                .step_as(action, performed)
                .expect("the episode was reset and has not ended");
            if let Some(summary) = step.info.episode {
                break summary;
            }
        };
        on_episode(i, &summary, env);
        out.push(summary);
    }
    out
}

/// A candidate policy's results on the selection episodes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Score {
    pub episodes: usize,
    pub survived: usize,
    pub mean: MeanSummary,
}

impl Score {
    pub fn of(episodes: &[EpisodeSummary]) -> Option<Score> {
        Some(Score {
            episodes: episodes.len(),
            survived: episodes.iter().filter(|e| e.end == End::Survived).count(),
            mean: MeanSummary::of(episodes)?,
        })
    }
}

/// What a candidate must reach to be selected (acceptance criteria);
/// `None` accepts anything.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Floors {
    /// Percent of the episodes survived, at least.
    pub survived: Option<f64>,
    pub physiological_wellbeing: Option<f64>,
    pub social_wellbeing: Option<f64>,
    /// Percent of the steps with a wasted action, at most.
    pub wasted_actions: Option<f64>,
    pub reward: Option<f64>,
    /// Behaviour changes a minute, at most: what a person sees as
    /// twitching.
    pub changes_per_minute: Option<f64>,
}

impl Floors {
    pub fn accept(&self, s: &Score) -> bool {
        let at_least = |floor: Option<f64>, v: f64| floor.is_none_or(|f| v >= f);
        at_least(self.survived, s.survived_percent())
            && at_least(self.physiological_wellbeing, s.mean.physiological_wellbeing)
            && at_least(self.social_wellbeing, s.mean.social_wellbeing)
            && self
                .wasted_actions
                .is_none_or(|w| s.mean.wasted_actions <= w)
            && at_least(self.reward, s.mean.reward)
            && self
                .changes_per_minute
                .is_none_or(|c| s.mean.changes_per_minute <= c)
    }
}

impl Score {
    pub fn survived_percent(&self) -> f64 {
        100.0 * self.survived as f64 / self.episodes as f64
    }

    /// The order of [`best`]: what the robot's users care about first
    /// (episodes survived, then physiological well-being, then social, then
    /// fewer wasted actions), reward only to break what is left.
    fn rank(&self) -> [f64; 5] {
        [
            self.survived as f64,
            self.mean.physiological_wellbeing,
            self.mean.social_wellbeing,
            -self.mean.wasted_actions,
            self.mean.reward,
        ]
    }
}

/// The candidate `policy select` keeps among those `floors` accept: the
/// most episodes survived (the one thing the robot cannot undo), then the
/// highest physiological well-being, social well-being, fewest wasted
/// actions and, last, reward ([`Score::rank`]); the first of equals, so
/// that the order of the candidates settles exact ties. `None` when no
/// candidate is accepted.
pub fn best(scores: &[Score], floors: &Floors) -> Option<usize> {
    let mut best: Option<usize> = None;
    for (i, s) in scores.iter().enumerate() {
        if !floors.accept(s) {
            continue;
        }
        if best.is_none_or(|b| {
            s.rank().partial_cmp(&scores[b].rank()) == Some(std::cmp::Ordering::Greater)
        }) {
            best = Some(i);
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Process;

    /// An episode with this reward, ending, physiological well-being and
    /// wasted share; social 95.
    fn episode(reward: f64, end: End, phys: f64, wasted: f64) -> EpisodeSummary {
        EpisodeSummary {
            reward,
            steps: 10,
            physiological_wellbeing: phys,
            social_wellbeing: 95.0,
            social_reward: 0.0,
            social_available: 0.0,
            wasted_actions: wasted,
            changes_per_minute: 0.0,
            mean_behaviour_s: 0.0,
            median_behaviour_s: 0.0,
            one_tick_behaviours: 0.0,
            end,
        }
    }

    fn score(rewards_ends: &[(f64, End)]) -> Score {
        scored(rewards_ends, 80.0, 0.0)
    }

    fn scored(rewards_ends: &[(f64, End)], phys: f64, wasted: f64) -> Score {
        let e: Vec<_> = rewards_ends
            .iter()
            .map(|&(r, e)| episode(r, e, phys, wasted))
            .collect();
        Score::of(&e).unwrap()
    }

    #[test]
    fn survival_comes_before_reward_and_the_first_of_equals_wins() {
        let (s, d) = (End::Survived, End::Deficit(Process::Sleep));
        let rich_but_dies = score(&[(2000.0, s), (1500.0, d)]);
        let safe = score(&[(900.0, s), (900.0, s)]);
        let safe_richer = score(&[(1000.0, s), (900.0, s)]);
        assert_eq!(rich_but_dies.survived, 1);
        assert_eq!(safe_richer.mean.reward, 950.0);
        let any = Floors::default();
        assert_eq!(best(&[rich_but_dies, safe], &any), Some(1));
        assert_eq!(best(&[safe, rich_but_dies, safe_richer], &any), Some(2));
        assert_eq!(best(&[safe, safe], &any), Some(0));
        assert_eq!(best(&[], &any), None);
    }

    #[test]
    fn wellbeing_comes_before_reward() {
        let s = End::Survived;
        let games_the_bonus = scored(&[(1300.0, s), (1300.0, s)], 92.0, 0.0);
        let keeps_mini_well = scored(&[(1000.0, s), (1000.0, s)], 97.0, 0.0);
        let wastes = scored(&[(1000.0, s), (1000.0, s)], 97.0, 11.0);
        let any = Floors::default();
        assert_eq!(best(&[games_the_bonus, keeps_mini_well], &any), Some(1));
        assert_eq!(best(&[wastes, keeps_mini_well], &any), Some(1));
    }

    #[test]
    fn floors_leave_out_candidates_below_them() {
        let s = End::Survived;
        let low = score(&[(900.0, s), (900.0, s)]);
        let high = score(&[(1000.0, s), (1000.0, s)]);
        let dies = score(&[(1000.0, s), (1500.0, End::Deficit(Process::Sleep))]);
        let floors = |reward| Floors {
            reward: Some(reward),
            ..Floors::default()
        };
        assert_eq!(best(&[high, low], &floors(950.0)), Some(0));
        // Survival still ranks first among the accepted...
        assert_eq!(best(&[dies, low], &floors(800.0)), Some(1));
        // ...and a floor can leave out the safest.
        assert_eq!(best(&[low, dies], &floors(950.0)), Some(1));
        assert_eq!(best(&[low], &floors(950.0)), None);
        let survival = |pct| Floors {
            survived: Some(pct),
            ..Floors::default()
        };
        assert_eq!(dies.survived_percent(), 50.0);
        assert_eq!(best(&[dies], &survival(50.0)), Some(0));
        assert_eq!(best(&[dies], &survival(51.0)), None);
        // Physiological 80, social 95 in every episode here.
        let floors = |phys, social| Floors {
            physiological_wellbeing: Some(phys),
            social_wellbeing: Some(social),
            ..Floors::default()
        };
        assert_eq!(best(&[low, high], &floors(80.0, 95.0)), Some(1));
        assert_eq!(best(&[low, high], &floors(85.0, 90.0)), None);
        assert_eq!(best(&[low, high], &floors(75.0, 96.0)), None);
        let wasteful = scored(&[(900.0, s)], 99.0, 2.0);
        let at_most = |w| Floors {
            wasted_actions: Some(w),
            ..Floors::default()
        };
        assert_eq!(best(&[wasteful], &at_most(2.0)), Some(0));
        assert_eq!(best(&[wasteful], &at_most(1.0)), None);
        let twitchy = Score::of(&[EpisodeSummary {
            changes_per_minute: 30.0,
            ..episode(900.0, s, 99.0, 0.0)
        }])
        .unwrap();
        let calm = |c| Floors {
            changes_per_minute: Some(c),
            ..Floors::default()
        };
        assert_eq!(best(&[twitchy], &calm(30.0)), Some(0));
        assert_eq!(best(&[twitchy], &calm(20.0)), None);
    }
}
