//! The planner baseline: it survives where the heuristic dies, it is
//! deterministic whatever the thread count, and its configuration is strict.

use mini_decision::env::{End, Env, EnvOptions, EpisodeSummary};
use mini_decision::eval::run_episodes;
use mini_decision::model::Model;
use mini_decision::policy::planner::DEFAULT_PLANNER_YAML;
use mini_decision::policy::{Baseline, Heuristic, Planner, PlannerConfig, Policy};
use mini_decision::world::sim::Init;
use std::process::Command;

fn env(max_steps: u32) -> Env {
    Env::with_defaults(EnvOptions {
        max_steps,
        init: Init::Random,
    })
}

fn run_planner(p: &mut Planner, max_steps: u32, seed: u64) -> EpisodeSummary {
    run_episodes(&mut env(max_steps), p, 1, seed, |_, _, _| {})[0]
}

/// Of the six seeds below 1000 on which `sim --baseline heuristic --episodes
/// 1000` dies (4, 334, 688, 816, 955, 956), all of sleep in the first lighted
/// period, those where enough of the dark before it was left unslept. (On
/// 334 and 688 the first dark period lasts 2 steps: nothing saves them.)
const HEURISTIC_DEATHS: [u64; 4] = [4, 816, 955, 956];

#[test]
fn the_planner_survives_where_the_heuristic_dies() {
    // Past the heuristic's deaths (steps 363 to 409), at the default budget.
    let max_steps = 500;
    for seed in HEURISTIC_DEATHS {
        let mut h = Heuristic::new(&Model::default());
        let heuristic = run_episodes(&mut env(max_steps), &mut h, 1, seed, |_, _, _| {})[0];
        assert!(
            matches!(heuristic.end, End::Deficit(_)),
            "seed {seed}: the heuristic should die, {heuristic:?}"
        );
        let mut p = Planner::new(PlannerConfig::default(), seed);
        let planned = run_planner(&mut p, max_steps, seed);
        assert_eq!(planned.end, End::Survived, "seed {seed}: {planned:?}");
    }
}

#[test]
fn same_seed_same_episode_whatever_the_thread_count() {
    let run = |threads: usize, seed: u64| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut p = Planner::new(PlannerConfig::default().with_budget("3:30").unwrap(), seed);
            run_episodes(&mut env(150), &mut p, 2, seed, |_, _, _| {})
        })
    };
    let one = run(1, 9);
    assert_eq!(one, run(3, 9));
    // The planner's own seed matters: its sampled futures are other ones.
    let mut other = Planner::new(PlannerConfig::default().with_budget("3:30").unwrap(), 10);
    let shifted = run_episodes(&mut env(150), &mut other, 2, 9, |_, _, _| {});
    assert_ne!(one, shifted);
}

#[test]
fn the_baseline_is_named_planner() {
    assert_eq!("planner".parse::<Baseline>().unwrap(), Baseline::Planner);
    assert!(Baseline::Planner.policy(&Model::default(), 0).is_none());
    let planner = Baseline::Planner.build(&Model::default(), 0);
    assert_eq!(planner.name(), "planner");
    assert_eq!(
        PlannerConfig::default().to_string(),
        "4 rollouts x 30 steps, held x 450, then heuristic"
    );
}

fn config_err(yaml: &str) -> String {
    PlannerConfig::from_yaml(yaml, "planner.yaml")
        .unwrap_err()
        .to_string()
}

#[test]
fn bad_configurations_are_named() {
    let c = PlannerConfig::from_yaml(DEFAULT_PLANNER_YAML, "planner.yaml").unwrap();
    assert_eq!(c, PlannerConfig::default());
    let set = |key: &str, value: &str| {
        let line = DEFAULT_PLANNER_YAML
            .lines()
            .find(|l| l.starts_with(&format!("{key}:")))
            .unwrap();
        DEFAULT_PLANNER_YAML.replace(line, &format!("{key}: {value}"))
    };
    for (key, value, needle) in [
        (
            "rollouts",
            "0",
            "planner.yaml: rollouts: must be a whole number in [1, 10000], got 0",
        ),
        (
            "horizon",
            "200000",
            "horizon: must be a whole number in [1, 100000]",
        ),
        (
            "hold_horizon",
            "0",
            "hold_horizon: must be a whole number in [1, 100000], got 0",
        ),
        (
            "discount",
            "0",
            "discount: must be a number in (0, 1], got 0",
        ),
        ("discount", "1.5", "discount: must be a number in (0, 1]"),
        (
            "tail_reward_per_step",
            "-1",
            "tail_reward_per_step: must be a number in [0, 1000]",
        ),
        ("min_advantage", ".nan", "min_advantage: must be a number"),
        (
            "rollout_policy",
            "planner",
            "rollout_policy: cannot be the planner itself",
        ),
        (
            "rollout_policy",
            "greedy",
            "rollout_policy: unknown baseline `greedy`",
        ),
        ("rollout_policy", "always:fly", "unknown action `fly`"),
        (
            "rollouts",
            "-3",
            "rollouts: invalid type: integer `-3`, expected u32",
        ),
    ] {
        let err = config_err(&set(key, value));
        assert!(err.contains(needle), "{key}: {value}: {err}");
    }
    let err = config_err(&format!("{DEFAULT_PLANNER_YAML}depth: 3\n"));
    assert!(err.contains("unknown field `depth`"), "{err}");
    let err = config_err(&DEFAULT_PLANNER_YAML.replace("hold: 20\n", ""));
    assert!(err.contains("missing field `hold`"), "{err}");
}

#[test]
fn bad_budgets_are_named() {
    let c = PlannerConfig::default().with_budget(" 16 : 50 ").unwrap();
    assert_eq!((c.rollouts, c.horizon, c.hold_horizon), (16, 50, 450));
    let c = PlannerConfig::default().with_budget("2:10:300").unwrap();
    assert_eq!((c.rollouts, c.horizon, c.hold_horizon), (2, 10, 300));
    for (budget, needle) in [
        ("8", "expected ROLLOUTS:HORIZON[:HOLD_HORIZON]"),
        ("1:2:3:4", "expected ROLLOUTS:HORIZON[:HOLD_HORIZON]"),
        ("4:30:x", "HOLD_HORIZON `x` is not a whole number"),
        ("a:50", "ROLLOUTS `a` is not a whole number"),
        ("8:-1", "HORIZON `-1` is not a whole number"),
        (
            "0:50",
            "rollouts must be a whole number in [1, 10000], got 0",
        ),
        (
            "8:0",
            "horizon must be a whole number in [1, 100000], got 0",
        ),
    ] {
        let err = PlannerConfig::default()
            .with_budget(budget)
            .unwrap_err()
            .to_string();
        assert!(err.starts_with("--planner-budget: "), "{err}");
        assert!(err.contains(needle), "{budget}: {err}");
    }
}

#[test]
fn the_cli_runs_the_planner_and_rejects_misplaced_options() {
    let bin = env!("CARGO_BIN_EXE_mini-decision");
    let sim = |args: &[&str]| {
        Command::new(bin)
            .args(["sim", "--episodes", "1", "--max-steps", "40"])
            .args(args)
            .output()
            .unwrap()
    };
    let o = sim(&["--baseline", "planner", "--planner-budget", "2:10:20"]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        out.contains("planner (2 rollouts x 10 steps, held x 20, then heuristic) over 1 episodes"),
        "{out}"
    );
    let o = sim(&["--baseline", "heuristic", "--planner-budget", "2:10"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(err.contains("apply only to --baseline planner"), "{err}");
    let o = sim(&["--baseline", "planner", "--planner-budget", "2"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(err.contains("expected ROLLOUTS:HORIZON"), "{err}");
    let o = sim(&[
        "--baseline",
        "planner",
        "--planner-config",
        "/nonexistent/p.yaml",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(err.contains("cannot read /nonexistent/p.yaml"), "{err}");
}
