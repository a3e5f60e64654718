//! Policy selection and re-export as library functions: candidates scored
//! on the same episodes as `run_episodes` scores them, floors that refuse,
//! unreadable candidates named; a re-export checked against its original.

use mini_decision::env::{Env, EnvOptions};
use mini_decision::eval::select::{Candidate, Episodes, select};
use mini_decision::eval::{Floors, Score, run_episodes};
use mini_decision::model::Model;
use mini_decision::policy::onnx::OnnxPolicy;
use mini_decision::policy::re_export::{re_export_checked, spread_states};
use mini_decision::world::SimConfig;
use mini_decision::world::sim::Init;
use std::path::Path;
use std::sync::Arc;

const EPISODES: Episodes = Episodes {
    count: 3,
    seed: 1000,
    options: EnvOptions {
        max_steps: 300,
        init: Init::Random,
    },
};

fn candidates() -> Vec<Candidate> {
    ["models/ddqn.onnx", "models/rainbow.onnx"]
        .map(|f| Candidate::load(Path::new(f)).unwrap())
        .into_iter()
        .collect()
}

#[test]
fn candidates_are_scored_on_the_same_episodes_and_the_floors_hold() {
    let model = Arc::new(Model::default());
    let sim = SimConfig::default();
    let (scored, chosen) = select(candidates(), &model, &sim, EPISODES, &Floors::default());
    for (c, score) in &scored {
        let mut policy = OnnxPolicy::from_bytes(&c.bytes, "again").unwrap();
        let mut env = Env::new(model.clone(), sim.clone(), EPISODES.options);
        let alone = run_episodes(&mut env, &mut policy, 3, 1000, |_, _, _| {});
        assert_eq!(*score, Score::of(&alone).unwrap(), "{}", c.file.display());
    }
    // Survival first, then physiological well-being (eval::best's order).
    let key = |i: usize| {
        (
            scored[i].1.survived,
            scored[i].1.mean.physiological_wellbeing,
        )
    };
    let chosen = chosen.unwrap();
    assert!(key(chosen) >= key(1 - chosen));
    let unreachable = Floors {
        social_wellbeing: Some(100.5),
        ..Floors::default()
    };
    assert_eq!(
        select(candidates(), &model, &sim, EPISODES, &unreachable).1,
        None
    );
}

#[test]
fn an_unreadable_candidate_is_named() {
    let err = Candidate::load(Path::new("models/no-such.onnx"))
        .err()
        .unwrap();
    let text = err.to_string();
    assert!(
        text.contains("models/no-such.onnx") && text.contains("cannot read"),
        "{text}"
    );
}

#[test]
fn a_re_export_is_checked_against_its_original() {
    let bytes = std::fs::read("models/ddqn.onnx").unwrap();
    let r = re_export_checked(&bytes, "models/ddqn.onnx", "new.onnx").unwrap();
    assert!(
        r.worst <= 1e-3 && r.states > 1000,
        "{} on {}",
        r.worst,
        r.states
    );
    let err = re_export_checked(b"not onnx", "junk.onnx", "new.onnx")
        .err()
        .unwrap();
    assert!(err.to_string().starts_with("policy junk.onnx:"), "{err}");
}

#[test]
fn spread_states_cover_the_observation_ranges_and_are_seeded() {
    let s = spread_states(2000, 7);
    assert_eq!(s, spread_states(2000, 7));
    assert!(
        s.iter()
            .all(|o| o[..7].iter().all(|m| (0.0..=100.0).contains(m)))
    );
    for (i, max) in [(7, 1.0), (8, 1.0), (9, 2.0), (10, 3.0)] {
        let top = s.iter().map(|o| o[i]).fold(0.0f32, f32::max);
        assert_eq!(top, max, "variable {i}");
    }
    // No priority without an event.
    assert!(s.iter().all(|o| (o[9] == 0.0) == (o[10] == 0.0)));
}
