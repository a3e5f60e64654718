//! Running a policy (or the planner) for whole episodes.

use crate::env::{End, Env, EpisodeSummary, MeanSummary};
use crate::policy::Agent;

/// Runs `episodes` episodes; episode `i` is reset with seed `seed + i`, so
/// any one of them can be rerun alone.
pub fn run_episodes<A: Agent + ?Sized>(
    env: &mut Env,
    agent: &mut A,
    episodes: u32,
    seed: u64,
    mut on_episode: impl FnMut(u32, &EpisodeSummary),
) -> Vec<EpisodeSummary> {
    let mut out = Vec::with_capacity(episodes as usize);
    for i in 0..episodes {
        env.reset(Some(seed.wrapping_add(u64::from(i))));
        let summary = loop {
            let action = agent.choose(env);
            let step = env
                .step(action)
                .expect("the episode was reset and has not ended");
            if let Some(summary) = step.info.episode {
                break summary;
            }
        };
        on_episode(i, &summary);
        out.push(summary);
    }
    out
}

/// A candidate policy's results on the selection episodes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Score {
    pub survived: usize,
    pub mean: MeanSummary,
}

impl Score {
    pub fn of(episodes: &[EpisodeSummary]) -> Option<Score> {
        Some(Score {
            survived: episodes.iter().filter(|e| e.end == End::Survived).count(),
            mean: MeanSummary::of(episodes)?,
        })
    }
}

/// The candidate `policy select` keeps: the most episodes survived (the one
/// thing the robot cannot undo), then the highest mean reward; the first of
/// equals, so that the order of the candidates settles exact ties.
pub fn best(scores: &[Score]) -> Option<usize> {
    let key = |s: &Score| (s.survived, s.mean.reward);
    let mut best: Option<usize> = None;
    for (i, s) in scores.iter().enumerate() {
        if best.is_none_or(|b| key(s) > key(&scores[b])) {
            best = Some(i);
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Process;

    fn episode(reward: f64, end: End) -> EpisodeSummary {
        EpisodeSummary {
            reward,
            steps: 10,
            physiological_wellbeing: 90.0,
            social_wellbeing: 90.0,
            social_reward: 0.0,
            social_available: 0.0,
            end,
        }
    }

    fn score(rewards_ends: &[(f64, End)]) -> Score {
        let e: Vec<_> = rewards_ends.iter().map(|&(r, e)| episode(r, e)).collect();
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
        assert_eq!(best(&[rich_but_dies, safe]), Some(1));
        assert_eq!(best(&[safe, rich_but_dies, safe_richer]), Some(2));
        assert_eq!(best(&[safe, safe]), Some(0));
        assert_eq!(best(&[]), None);
    }
}
