//! The seeded trajectory that the Python package's tests replay through
//! `gymnasium.make("MiniSocial-v0")` and compare exactly
//! (`python/tests/test_trajectory.py`): same seeds, same actions, same
//! observations, rewards, episode ends and metric parts.
//!
//! Regenerate the fixture with
//! `MINI_BLESS=1 cargo test --release --test it gym_trajectory::` after an intended change
//! of the model, the world or the configuration.

use mini_decision::env::{Env, EnvOptions, Step};
use mini_decision::model::{Action, Observation};
use mini_decision::world::sim::Init;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{Value, json};
use std::path::Path;

const FIXTURE: &str = "python/tests/data/trajectory-seed7.json";

/// Environments by step limit; episodes run on them in order, so an
/// unseeded reset continues the previous episode's random stream.
const ENVS: [u32; 2] = [3000, 250];

struct Episode {
    env: usize,
    seed: Option<u64>,
    init: Init,
}

const EPISODES: [Episode; 5] = [
    Episode {
        env: 0,
        seed: Some(7),
        init: Init::Random,
    },
    Episode {
        env: 0,
        seed: None,
        init: Init::Random,
    },
    Episode {
        env: 0,
        seed: Some(11),
        init: Init::Ideal,
    },
    Episode {
        env: 1,
        seed: Some(5),
        init: Init::Random,
    },
    Episode {
        env: 1,
        seed: None,
        init: Init::Ideal,
    },
];

/// As f32 (shortest round-trip form), as the policy sees it.
fn obs(o: &Observation) -> String {
    serde_json::to_string(&o[..]).unwrap()
}

fn step_record(action: Action, s: &Step) -> String {
    let i = &s.info;
    let episode = i.episode.map(|e| {
        json!({
            "reward": e.reward,
            "steps": e.steps,
            "physiological_wellbeing": e.physiological_wellbeing,
            "social_wellbeing": e.social_wellbeing,
            "social_reward": e.social_reward,
            "social_available": e.social_available,
            "wasted_actions": e.wasted_actions,
            "changes_per_minute": e.changes_per_minute,
            "mean_behaviour_s": e.mean_behaviour_s,
            "median_behaviour_s": e.median_behaviour_s,
            "one_tick_behaviours": e.one_tick_behaviours,
            "end": e.end.to_string(),
        })
    });
    let rest = json!({
        "reward": s.reward,
        "terminated": s.terminated,
        "truncated": s.truncated,
        "info": {
            "phys_wb": i.phys_wb,
            "social_reward": i.social_reward,
            "social_available": i.social_available,
            "dominant": i.dominant.name(),
            "effect_applied": i.effect_applied,
            "dominant_reduced": i.dominant_reduced,
            "death": i.death.map(|p| p.name()),
            "episode": episode,
        },
    });
    let rest = rest.to_string();
    format!(
        "{{\"action\":{},\"observation\":{},{}",
        action.index(),
        obs(&s.observation),
        &rest[1..]
    )
}

/// The fixture's text: one step per line, so that a diff shows where two
/// trajectories part.
fn trajectory() -> (String, [usize; 3]) {
    let mut envs = ENVS.map(|max_steps| {
        Env::with_defaults(EnvOptions {
            max_steps,
            ..EnvOptions::default()
        })
    });
    // The actions are uniform draws from their own stream, so that every
    // action (and death) occurs.
    let mut actions = ChaCha8Rng::seed_from_u64(2024);
    let mut ends = [0; 3]; // terminated, truncated, ideal starts
    let mut text = format!(
        "{{\"about\": \"Written by tests/it/gym_trajectory.rs (MINI_BLESS=1 cargo test --release --test it gym_trajectory::); replayed by test_trajectory.py\",\n\"envs\": {},\n\"episodes\": [\n",
        json!(ENVS.map(|m| json!({ "max_steps": m })))
    );
    for (k, ep) in EPISODES.iter().enumerate() {
        let env = &mut envs[ep.env];
        let first = env.reset_with(ep.seed, ep.init);
        if ep.init == Init::Ideal {
            ends[2] += 1;
        }
        let init = match ep.init {
            Init::Random => "random",
            Init::Ideal => "ideal",
            Init::Spread { .. } => unreachable!("the fixture does not use exploring starts"),
        };
        text += &format!(
            "{{\"env\": {}, \"seed\": {}, \"init\": \"{init}\", \"reset_observation\": {}, \"steps\": [\n",
            ep.env,
            json!(ep.seed),
            obs(&first)
        );
        let mut lines = Vec::new();
        loop {
            let action = Action::ALL[actions.random_range(0..Action::COUNT)];
            let s = env.step(action).unwrap();
            lines.push(step_record(action, &s));
            if s.terminated || s.truncated {
                ends[usize::from(s.truncated)] += 1;
                break;
            }
        }
        text += &lines.join(",\n");
        text += if k + 1 < EPISODES.len() {
            "\n]},\n"
        } else {
            "\n]}\n"
        };
    }
    text += "]}\n";
    (text, ends)
}

#[test]
fn the_python_trajectory_fixture_is_what_the_rust_env_does() {
    let (text, [terminated, truncated, ideal]) = trajectory();
    // The fixture must exercise every way an episode starts and ends.
    assert!(terminated >= 1 && truncated >= 1 && ideal >= 1);
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(FIXTURE);
    if std::env::var_os("MINI_BLESS").is_some() {
        std::fs::write(&path, &text).unwrap();
    }
    let want = std::fs::read_to_string(&path).unwrap();
    // The fixture is valid JSON whatever the comparison says.
    serde_json::from_str::<Value>(&want).unwrap();
    if let Some((k, (a, b))) = want
        .lines()
        .zip(text.lines())
        .enumerate()
        .find(|(_, (a, b))| a != b)
    {
        panic!(
            "{FIXTURE} line {}: expected\n{a}\nthe env gives\n{b}",
            k + 1
        );
    }
    assert_eq!(want.lines().count(), text.lines().count());
}
