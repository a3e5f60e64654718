//! Running a policy (or the planner) for whole episodes.

use crate::env::{Env, EpisodeSummary};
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
