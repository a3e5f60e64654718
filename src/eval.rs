//! Running a policy for whole episodes.

use crate::env::{Env, EpisodeSummary};
use crate::policy::Policy;

/// Runs `episodes` episodes; episode `i` is reset with seed `seed + i`, so
/// any one of them can be rerun alone.
pub fn run_episodes(
    env: &mut Env,
    policy: &mut dyn Policy,
    episodes: u32,
    seed: u64,
    mut on_episode: impl FnMut(u32, &EpisodeSummary),
) -> Vec<EpisodeSummary> {
    let mut out = Vec::with_capacity(episodes as usize);
    for i in 0..episodes {
        let mut obs = env.reset(Some(seed.wrapping_add(u64::from(i))));
        let summary = loop {
            let step = env
                .step(policy.act(&obs))
                .expect("the episode was reset and has not ended");
            obs = step.observation;
            if let Some(summary) = step.info.episode {
                break summary;
            }
        };
        on_episode(i, &summary);
        out.push(summary);
    }
    out
}
