//! The environment API: episodes, termination, truncation, the vector form.

use mini_decision::env::{End, Env, EnvError, EnvOptions, VecEnv, VecStep};
use mini_decision::eval::run_episodes;
use mini_decision::model::{Action, Model, Process};
use mini_decision::policy::{Always, Heuristic, Policy, RandomPolicy};
use mini_decision::world::SimConfig;
use mini_decision::world::sim::{Init, MAX_INITIAL_DEFICIT};
use std::sync::Arc;

fn env(max_steps: u32, init: Init) -> Env {
    Env::with_defaults(EnvOptions { max_steps, init })
}

/// From the ideal state, each process moves away from its ideal by
/// drift + wait's effect per step; the first to cover the death deficit
/// ends the episode.
#[test]
fn waiting_from_ideal_dies_when_the_drift_rates_say() {
    let model = Model::default();
    let limit = model.config().reward.death_deficit;
    let mut first: Option<(u32, Vec<Process>)> = None;
    for p in Process::ALL {
        let net = model.drift(p) + model.effect(Action::Wait, p);
        let away = if model.ideal(p) >= 50.0 { -net } else { net };
        if away <= 0.0 {
            continue;
        }
        let step = (limit / away).ceil() as u32;
        match &mut first {
            Some((s, ps)) if *s == step => ps.push(p),
            Some((s, _)) if *s < step => {}
            _ => first = Some((step, vec![p])),
        }
    }
    let (expected_step, causes) = first.expect("some process drifts to death");

    let mut e = env(3000, Init::Ideal);
    e.reset(Some(7));
    let mut last = None;
    for _ in 0..3000 {
        let s = e.step(Action::Wait).unwrap();
        if s.terminated || s.truncated {
            last = Some(s);
            break;
        }
    }
    let last = last.expect("the episode ended");
    assert!(last.terminated && !last.truncated);
    let summary = last.info.episode.unwrap();
    assert_eq!(summary.steps, expected_step);
    let End::Deficit(cause) = summary.end else {
        panic!("survived")
    };
    assert!(causes.contains(&cause), "{cause} not in {causes:?}");
    assert!(matches!(
        cause,
        Process::SocialEntertainment | Process::SelfEntertainment
    ));
}

#[test]
fn truncation_at_the_step_limit() {
    let mut e = env(50, Init::Ideal);
    let mut obs = e.reset(Some(1));
    let mut h = Heuristic::new(e.model());
    for i in 1..=50 {
        let s = e.step(h.act(&obs)).unwrap();
        obs = s.observation;
        assert_eq!(s.truncated, i == 50, "step {i}");
        assert!(!s.terminated);
    }
    assert_eq!(e.step(Action::Wait), Err(EnvError::EpisodeOver));
    assert_eq!(e.steps(), 50);
}

#[test]
fn stepping_before_reset_is_an_error() {
    let mut e = env(10, Init::Random);
    assert_eq!(e.step(Action::Wait), Err(EnvError::EpisodeOver));
}

#[test]
fn random_init_keeps_deficits_within_40_and_starts_without_an_event() {
    let mut e = env(3000, Init::Random);
    let mut lighted = 0;
    for seed in 0..200 {
        e.reset(Some(seed));
        let d = e.derived();
        assert!(
            d.deficits
                .iter()
                .all(|&x| (0.0..=MAX_INITIAL_DEFICIT).contains(&x))
        );
        assert_eq!(e.state().agenda, None);
        assert_eq!(e.state().user, 0.0);
        lighted += (e.observation()[7] == 1.0) as u32;
    }
    assert!(
        (60..=140).contains(&lighted),
        "about half start lighted: {lighted}"
    );
}

/// Exploring starts spread the deficits wider and change nothing else: the
/// world (light, user, what follows) is the one `Random` draws.
#[test]
fn spread_init_widens_the_deficits_and_keeps_the_world() {
    let mut random = env(3000, Init::Random);
    let mut spread = env(3000, Init::Spread { max_deficit: 80 });
    let mut beyond_40 = 0;
    for seed in 0..200 {
        random.reset(Some(seed));
        spread.reset(Some(seed));
        let (r, s) = (random.derived().deficits, spread.derived().deficits);
        for (r, s) in r.iter().zip(&s) {
            assert!((0.0..=80.0).contains(s));
            // One draw in [0, 1] scaled by the range.
            assert!((s - r * 2.0).abs() < 1e-9, "{s} vs {r}");
            beyond_40 += (*s > MAX_INITIAL_DEFICIT) as u32;
        }
        assert_eq!(random.state().light, spread.state().light);
        for _ in 0..50 {
            let a = random.step(Action::Wait).unwrap();
            let b = spread.step(Action::Wait).unwrap();
            assert_eq!(a.observation[7..], b.observation[7..]);
            if a.terminated || b.terminated {
                break;
            }
        }
    }
    assert!(beyond_40 > 500, "about half of 1400 deficits: {beyond_40}");
    // A range of 40 is the spec's initial state.
    let mut forty = env(3000, Init::Spread { max_deficit: 40 });
    forty.reset(Some(11));
    random.reset(Some(11));
    assert_eq!(forty.state(), random.state());
}

#[test]
fn ideal_init_has_no_deficit_and_no_stimuli() {
    let mut e = env(3000, Init::Ideal);
    let obs = e.reset(Some(3));
    assert_eq!(obs, [0.0; 11]);
}

#[test]
fn light_periods_stay_within_their_bounds() {
    // Count the lengths of lighted and dark stretches over long episodes.
    let sim = SimConfig::default();
    let mut e = env(3000, Init::Random);
    let mut h = Heuristic::new(e.model());
    for seed in 0..5 {
        let mut obs = e.reset(Some(seed));
        let (mut current, mut run, mut first) = (obs[7], 0u32, true);
        while let Ok(s) = e.step(h.act(&obs)) {
            obs = s.observation;
            if obs[7] == current {
                run += 1;
                continue;
            }
            let [lo, hi] = if current == 1.0 {
                sim.light.lighted_steps
            } else {
                sim.light.dark_steps
            };
            let lo = if first { 1 } else { lo };
            assert!(
                (lo..=hi).contains(&(run + u32::from(first))),
                "{current} period of {run}"
            );
            (current, run, first) = (obs[7], 1, false);
        }
    }
}

#[test]
fn same_seed_same_trajectory() {
    let run = |seed| {
        let mut e = env(3000, Init::Random);
        let mut p = RandomPolicy::new(seed);
        run_episodes(&mut e, &mut p, 3, seed, |_, _, _| {})
    };
    assert_eq!(run(11), run(11));
    assert_ne!(run(11), run(12));
}

#[test]
fn heuristic_survives_where_random_and_wait_die() {
    let model = Arc::new(Model::default());
    let mut e = Env::new(model.clone(), SimConfig::default(), EnvOptions::default());
    let mut h = Heuristic::new(&model);
    let episodes = run_episodes(&mut e, &mut h, 10, 100, |_, _, _| {});
    let survived = episodes.iter().filter(|s| s.end == End::Survived).count();
    assert!(survived >= 9, "heuristic survived {survived}/10");
    assert!(episodes.iter().all(|s| s.physiological_wellbeing > 90.0));

    let mut r = RandomPolicy::new(5);
    let random = run_episodes(&mut e, &mut r, 10, 100, |_, _, _| {});
    assert!(random.iter().all(|s| s.end != End::Survived));
    let mut w = Always::new(Action::Wait);
    let wait = run_episodes(&mut e, &mut w, 3, 100, |_, _, _| {});
    assert!(wait.iter().all(|s| s.end != End::Survived));
}

#[test]
fn heuristic_calls_the_user_and_serves_the_agenda() {
    let model = Model::default();
    let mut h = Heuristic::new(&model);
    // Dominant: play (social entertainment), no user -> call the user.
    let mut obs = [0.0f32; 11];
    obs[1] = 60.0;
    obs[7] = 1.0;
    assert_eq!(h.act(&obs), Action::CallUser);
    obs[8] = 1.0;
    assert_eq!(h.act(&obs), Action::PlayWithUser);
    // A pending reminder with the user there comes first.
    obs[9] = 2.0;
    obs[10] = 1.0;
    assert_eq!(h.act(&obs), Action::TellReminder);
    // Sleep dominant in a lit room: fall to the next motivation (energy).
    let mut obs = [0.0f32; 11];
    obs[0] = 80.0;
    obs[6] = 30.0;
    obs[7] = 1.0;
    assert_eq!(h.act(&obs), Action::Wait);
    obs[7] = 0.0;
    assert_eq!(h.act(&obs), Action::Sleep);
}

#[test]
fn vector_env_matches_scalar_envs_through_autoreset() {
    let n = 4;
    let model = Arc::new(Model::default());
    let options = EnvOptions {
        max_steps: 120,
        init: Init::Random,
    };
    let mut venv = VecEnv::new(n, model.clone(), SimConfig::default(), options);
    let mut scalars: Vec<Env> = (0..n)
        .map(|_| Env::new(model.clone(), SimConfig::default(), options))
        .collect();
    let mut out = VecStep::default();
    venv.reset(Some(40), &mut out);
    let mut obs: Vec<_> = scalars
        .iter_mut()
        .enumerate()
        .map(|(i, e)| e.reset(Some(40 + i as u64)))
        .collect();
    for (row, o) in out.observations.chunks(11).zip(&obs) {
        assert_eq!(row, o);
    }
    let mut policy = RandomPolicy::new(9);
    let mut resets = 0;
    for _ in 0..500 {
        let actions: Vec<Action> = (0..n).map(|i| policy.act(&obs[i])).collect();
        venv.step(&actions, &mut out).unwrap();
        for i in 0..n {
            let s = scalars[i].step(actions[i]).unwrap();
            assert_eq!(out.rewards[i], s.reward);
            assert_eq!(
                (out.terminated[i], out.truncated[i]),
                (s.terminated, s.truncated)
            );
            assert_eq!(out.episodes[i], s.info.episode);
            let row = &out.observations[i * 11..(i + 1) * 11];
            if s.terminated || s.truncated {
                assert_eq!(
                    &out.final_observations[i * 11..(i + 1) * 11],
                    &s.observation
                );
                obs[i] = scalars[i].reset(None);
                resets += 1;
            } else {
                obs[i] = s.observation;
            }
            assert_eq!(row, &obs[i]);
        }
    }
    assert!(
        resets >= n,
        "every copy went through an autoreset ({resets})"
    );
}

#[test]
fn vector_env_refuses_to_step_before_reset() {
    let mut venv = VecEnv::new(
        2,
        Arc::new(Model::default()),
        SimConfig::default(),
        EnvOptions::default(),
    );
    let mut out = VecStep::default();
    assert_eq!(
        venv.step(&[Action::Wait, Action::Wait], &mut out),
        Err(EnvError::EpisodeOver)
    );
}
