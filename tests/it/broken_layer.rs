//! `sim` against a behaviour layer that says no: behaviours it refuses or
//! aborts are put aside and decided around, as on the robot.

use serde_json::Value;
use std::process::{Command, Output};

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mini-decision"))
        .args(args)
        .output()
        .expect("the binary runs")
}

/// `sim --json` with `extra`, on 3 episodes of 1200 steps (10 minutes).
fn sim(extra: &[&str]) -> Value {
    let mut args = vec![
        "sim",
        "--episodes",
        "3",
        "--max-steps",
        "1200",
        "--seed",
        "4100",
        "--json",
    ];
    args.extend_from_slice(extra);
    let o = run(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut v: Value = serde_json::from_slice(&o.stdout).unwrap();
    v.as_object_mut().unwrap().remove("wall_s");
    v
}

fn share(v: &Value, action: &str) -> f64 {
    v["behaviour"]["time_share"][action].as_f64().unwrap_or(0.0)
}

#[test]
fn a_refused_behaviour_is_asked_for_ever_more_rarely_and_the_rest_decided_calmly() {
    let perfect = sim(&[]);
    assert_eq!(perfect["behaviour_layer"], "");
    assert_eq!(perfect["layer_refused"], 0);
    let refused = sim(&["--refuses", "play_alone"]);
    assert_eq!(refused["behaviour_layer"], "play_alone refused");
    // 30 minutes in all: asked at 0, 10, 30, 70, 150, 310 s, ... of each
    // episode at most, so a handful of refusals, not one a tick.
    let n = refused["layer_refused"].as_u64().unwrap();
    assert!((1..=3 * 8).contains(&n), "{n} refusals");
    // Asked only at those times: one tick each.
    let steps: f64 = refused["episodes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["steps"].as_f64().unwrap())
        .sum();
    let asked = share(&refused, "play_alone") * steps;
    assert!(
        asked <= n as f64 + 0.5,
        "{asked:.1} ticks asked, {n} refusals"
    );
    // The default stays calm around it.
    let calm = refused["behaviour"]["changes_per_minute"].as_f64().unwrap();
    assert!(calm <= 20.0, "{calm} changes a minute");
    // Seeded: the same run twice is the same.
    assert_eq!(refused, sim(&["--refuses", "play_alone"]));
    // Named unavailable, it is never asked for at all.
    let unavailable = sim(&["--unavailable", "play_alone"]);
    assert_eq!(unavailable["layer_refused"], 0);
    assert_eq!(share(&unavailable, "play_alone"), 0.0);
}

#[test]
fn an_aborted_behaviour_runs_its_time_and_the_heuristic_decides_around_it_too() {
    let aborted = sim(&["--aborts", "play_with_user=1"]);
    assert!(aborted["layer_aborted"].as_u64().unwrap() >= 1, "{aborted}");
    let heuristic = sim(&["--baseline", "heuristic", "--refuses", "sleep"]);
    // The heuristic's remedy for sleep is put aside: it serves the next
    // need instead of asking every tick.
    assert!(share(&heuristic, "sleep") < 0.01, "{heuristic}");
    assert!(heuristic["layer_refused"].as_u64().unwrap() <= 3 * 8);
}

#[test]
fn bad_layer_arguments_fail_cleanly() {
    for (args, needle) in [
        (&["--refuses", "wait"][..], "wait asks nothing"),
        (&["--refuses", "talk=2"], "must be a number in 0..1"),
        (&["--refuses", "fly"], "fly"),
        (&["--aborts", "talk"], "expected ACTION=SECONDS"),
        (&["--aborts", "talk=-1"], "positive number"),
        (&["--unavailable", "talk,fly"], "fly"),
    ] {
        let mut all = vec!["sim", "--episodes", "1", "--max-steps", "10"];
        all.extend_from_slice(args);
        let o = run(&all);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{args:?} should fail");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
}
