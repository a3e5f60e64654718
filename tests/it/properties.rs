//! Properties over arbitrary action sequences and seeds.

use mini_decision::env::{Env, EnvOptions};
use mini_decision::model::Action;
use mini_decision::world::sim::Init;
use proptest::prelude::*;

fn actions() -> impl Strategy<Value = Vec<Action>> {
    prop::collection::vec((0..Action::COUNT).prop_map(|i| Action::ALL[i]), 1..600)
}

fn init() -> impl Strategy<Value = Init> {
    prop_oneof![Just(Init::Random), Just(Init::Ideal)]
}

/// Runs the actions (cycled) until the episode ends; returns every step's
/// observation and reward.
fn trajectory(seed: u64, init: Init, actions: &[Action]) -> (Vec<[f32; 11]>, Vec<f64>, Env) {
    let mut env = Env::with_defaults(EnvOptions {
        max_steps: 600,
        init,
    });
    let mut obs = vec![env.reset(Some(seed))];
    let mut rewards = Vec::new();
    for &a in actions.iter().cycle() {
        let s = env.step(a).unwrap();
        obs.push(s.observation);
        rewards.push(s.reward);
        let st = env.state();
        assert!(
            st.values.iter().all(|v| (0.0..=100.0).contains(v)),
            "{st:?}"
        );
        assert!((0.0..=100.0).contains(&st.light) && (0.0..=100.0).contains(&st.user));
        if s.terminated || s.truncated {
            break;
        }
    }
    (obs, rewards, env)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn values_and_observations_stay_in_range(seed in any::<u64>(), init in init(), actions in actions()) {
        let (obs, rewards, _) = trajectory(seed, init, &actions);
        for o in &obs {
            prop_assert!(o[..7].iter().all(|m| (0.0..=100.0).contains(m)), "{o:?}");
            prop_assert!(o[7] == 0.0 || o[7] == 1.0);
            prop_assert!(o[8] == 0.0 || o[8] == 1.0);
            prop_assert!([0.0, 1.0, 2.0].contains(&o[9]));
            prop_assert!([0.0, 1.0, 2.0, 3.0].contains(&o[10]));
            prop_assert_eq!(o[9] == 0.0, o[10] == 0.0);
        }
        prop_assert!(rewards.iter().all(|r| r.is_finite()));
    }

    #[test]
    fn same_seed_same_trajectory(seed in any::<u64>(), init in init(), actions in actions()) {
        let (obs_a, rew_a, env_a) = trajectory(seed, init, &actions);
        let (obs_b, rew_b, env_b) = trajectory(seed, init, &actions);
        prop_assert_eq!(obs_a, obs_b);
        prop_assert_eq!(rew_a, rew_b);
        prop_assert_eq!(env_a.state(), env_b.state());
    }
}
