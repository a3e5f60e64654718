//! The command line, run as a user would.

use std::process::{Command, Output};

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mini-decision"))
        .args(args)
        .output()
        .expect("the binary runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn assert_clean_failure(o: &Output, needle: &str) {
    let err = stderr(o);
    assert!(!o.status.success(), "should fail: {err}");
    assert!(err.contains(needle), "stderr lacks `{needle}`: {err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn json_output_has_the_documented_keys() {
    let o = run(&[
        "sim",
        "--episodes",
        "3",
        "--max-steps",
        "200",
        "--seed",
        "4",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value =
        serde_json::from_slice(&o.stdout).expect("stdout is one JSON object");
    let keys = [
        "reward",
        "steps",
        "physiological_wellbeing",
        "social_wellbeing",
        "social_reward",
        "wasted_actions",
        "changes_per_minute",
        "mean_behaviour_s",
        "median_behaviour_s",
        "one_tick_behaviours",
    ];
    let episodes = v["episodes"].as_array().unwrap();
    assert_eq!(episodes.len(), 3);
    for e in episodes {
        let obj = e.as_object().unwrap();
        let mut got: Vec<_> = obj.keys().map(String::as_str).collect();
        got.sort();
        let mut want = keys.to_vec();
        want.push("end");
        want.sort();
        assert_eq!(got, want);
        let end = e["end"].as_str().unwrap();
        assert!(end == "survived" || end.ends_with(" deficit"), "{end}");
        assert!(e["steps"].as_u64().unwrap() <= 200);
    }
    let mean = v["mean"].as_object().unwrap();
    let mut got: Vec<_> = mean.keys().map(String::as_str).collect();
    got.sort();
    let mut want = keys.to_vec();
    want.sort();
    assert_eq!(got, want);
    let steps: f64 = episodes
        .iter()
        .map(|e| e["steps"].as_f64().unwrap())
        .sum::<f64>()
        / 3.0;
    assert!((mean["steps"].as_f64().unwrap() - steps).abs() < 1e-9);
    // The episodes' behaviours pooled: as many as the episodes' mean
    // behaviour lengths say, and the time shared out among the actions.
    let b = &v["behaviour"];
    let behaviours: f64 = episodes
        .iter()
        .map(|e| e["steps"].as_f64().unwrap() * 0.5 / e["mean_behaviour_s"].as_f64().unwrap())
        .sum();
    assert!(
        (b["behaviours"].as_f64().unwrap() - behaviours).abs() < 1e-6,
        "{b}"
    );
    let share: f64 = b["time_share"]
        .as_object()
        .unwrap()
        .values()
        .map(|s| s.as_f64().unwrap())
        .sum();
    assert!((share - 1.0).abs() < 1e-9, "{b}");
    // What produced them, so a file of it can be checked (compare's baselines).
    assert_eq!(v["seed"], 4);
    assert_eq!(v["max_steps"], 200);
    assert_eq!(v["init"], "random");
    // A policy file is named by its id.
    let shipped = mini_decision::policy::onnx::OnnxPolicy::shipped().unwrap();
    assert_eq!(v["policy"], shipped.id());
    let model = mini_decision::model::Model::default();
    assert_eq!(v["model_config_sha256"], model.config_sha256());
    let sim = mini_decision::world::SimConfig::default();
    assert_eq!(v["sim_config_sha256"], sim.sha256());
    let survived = episodes.iter().filter(|e| e["end"] == "survived").count();
    assert_eq!(v["survived"], survived);
}

#[test]
fn same_arguments_same_output() {
    let args = [
        "sim",
        "--baseline",
        "random",
        "--episodes",
        "2",
        "--seed",
        "9",
        "--json",
    ];
    // Everything but the wall time.
    let parsed = || {
        let mut v: serde_json::Value = serde_json::from_slice(&run(&args).stdout).unwrap();
        assert!(v["wall_s"].as_f64().unwrap() >= 0.0);
        v.as_object_mut().unwrap().remove("wall_s");
        v
    };
    assert_eq!(parsed(), parsed());
}

#[test]
fn always_wait_from_ideal_dies_of_entertainment() {
    let o = run(&[
        "sim",
        "--baseline",
        "always:wait",
        "--init",
        "ideal",
        "--episodes",
        "1",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(
        v["episodes"][0]["end"]
            .as_str()
            .unwrap()
            .contains("entertainment deficit")
    );
}

#[test]
fn human_output_has_a_line_per_episode_and_a_summary() {
    let o = run(&["sim", "--episodes", "4", "--max-steps", "100"]);
    assert!(o.status.success());
    let out = String::from_utf8(o.stdout).unwrap();
    let lines: Vec<_> = out.lines().collect();
    assert_eq!(lines.len(), 6, "{out}");
    assert!(lines[5].starts_with("  behaviour: "), "{out}");
    assert!(lines[..4].iter().all(|l| l.starts_with("episode")));
    let shipped = mini_decision::policy::onnx::OnnxPolicy::shipped().unwrap();
    assert!(
        lines[4].starts_with(&format!(
            "{} (rainbow from embedded models/rainbow-committed.onnx; switching costs 1.5) over 4 episodes",
            shipped.id()
        )),
        "the shipped policy is the default: {}",
        lines[4]
    );
}

#[test]
fn bad_arguments_fail_cleanly() {
    assert_clean_failure(
        &run(&["sim", "--baseline", "always:fly"]),
        "unknown action `fly`",
    );
    assert_clean_failure(&run(&["sim", "--baseline", "clever"]), "unknown baseline");
    assert_clean_failure(
        &run(&["sim", "--episodes", "0"]),
        "--episodes must be at least 1",
    );
    assert_clean_failure(&run(&["sim", "--max-steps", "x"]), "invalid value");
    assert_clean_failure(&run(&["sim", "--init", "perfect"]), "invalid value");
    assert_clean_failure(&run(&["sim", "--nonsense"]), "unexpected argument");
}

#[test]
fn bad_config_files_fail_cleanly() {
    let dir = std::env::temp_dir().join(format!("mini-decision-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let model = include_str!("../../config/model.yaml");
    let cases = [
        (
            "unknown.yaml",
            model.replace("dark_below: 5.0", "dark_below: 5.0\n  glow: 1"),
            "unknown field `glow`",
        ),
        (
            "range.yaml",
            model.replacen("alpha: 2.5e-3", "alpha: 7", 1),
            "processes.sleep.alpha",
        ),
        ("broken.yaml", "processes: [".to_string(), "broken.yaml"),
    ];
    for (name, text, needle) in cases {
        let path = dir.join(name);
        std::fs::write(&path, text).unwrap();
        assert_clean_failure(
            &run(&["sim", "--model-config", path.to_str().unwrap()]),
            needle,
        );
    }
    let sim = dir.join("sim.yaml");
    std::fs::write(&sim, "user: {}\n").unwrap();
    assert_clean_failure(
        &run(&["sim", "--sim-config", sim.to_str().unwrap()]),
        "missing field",
    );
    assert_clean_failure(
        &run(&["sim", "--model-config", "/nonexistent.yaml"]),
        "cannot read /nonexistent.yaml",
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn config_hash_matches_the_library() {
    let o = run(&["config-hash"]);
    let printed = String::from_utf8(o.stdout).unwrap();
    assert_eq!(
        printed.trim(),
        mini_decision::model::ModelConfig::default().sha256()
    );
}

#[test]
fn synth_bag_then_replay_gives_byte_identical_output_and_bad_bags_fail_cleanly() {
    let dir = std::env::temp_dir().join(format!("mini-cli-bag-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bag = dir.join("s.mcap");
    let b = bag.to_str().unwrap();
    let o = run(&["synth-bag", "--out", b, "--minutes", "1", "--seed", "2"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let outs: Vec<Vec<u8>> = (0..2)
        .map(|k| {
            let out = dir.join(format!("out{k}.mcap"));
            let o = run(&["replay", b, "--out", out.to_str().unwrap(), "--json"]);
            assert!(o.status.success(), "{}", stderr(&o));
            let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
            assert_eq!(v["ticks"], 120);
            std::fs::read(out).unwrap()
        })
        .collect();
    assert_eq!(outs[0], outs[1], "same bag and policy, same bytes");
    let o = run(&["replay", b, "--start", "10", "--end", "20", "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["ticks"], 21, "ticks at 10.0, 10.5, ... 20.0 s");

    let junk = dir.join("junk.mcap");
    std::fs::write(&junk, b"\x89MCAP0\r\n but then nothing").unwrap();
    assert_clean_failure(&run(&["replay", junk.to_str().unwrap()]), "junk.mcap");
    assert_clean_failure(
        &run(&["replay", dir.join("none.mcap").to_str().unwrap()]),
        "none.mcap",
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn replay_expect_guards_the_golden_decisions_and_compare_reports_disagreement() {
    let data = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data");
    let bag = format!("{data}/session-2min-seed3.mcap");
    let golden = format!("{data}/session-2min-seed3.decisions.csv");
    let o = run(&["replay", &bag, "--expect", &golden]);
    assert!(o.status.success(), "{}", stderr(&o));
    // One decision changed: exit non-zero, the first difference named.
    let text = std::fs::read_to_string(&golden).unwrap();
    let changed = text.replacen("\n100,", "\n100,x", 1);
    let bad = std::env::temp_dir().join(format!("mini-bad-{}.csv", std::process::id()));
    std::fs::write(&bad, changed).unwrap();
    assert_clean_failure(
        &run(&["replay", &bag, "--expect", bad.to_str().unwrap()]),
        "line 101",
    );
    std::fs::remove_file(bad).ok();
    // The same policy agrees with itself everywhere; another one does not.
    let models = concat!(env!("CARGO_MANIFEST_DIR"), "/models");
    let o = run(&[
        "replay",
        &bag,
        "--compare",
        &format!("{models}/rainbow-committed.onnx"),
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    // The shadow commits as it would if it acted.
    assert_eq!(v["shadow_agreement"], 1.0);
    let o = run(&[
        "replay",
        &bag,
        "--compare",
        &format!("{models}/ddqn.onnx"),
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let agree = v["shadow_agreement"].as_f64().unwrap();
    assert!(agree < 1.0, "{agree}");
    assert!(!v["disagreements"].as_array().unwrap().is_empty());
}

#[test]
fn replay_measures_behaviour_over_time_and_draws_the_session() {
    let data = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data");
    let bag = format!("{data}/session-2min-seed3.mcap");
    let golden =
        std::fs::read_to_string(format!("{data}/session-2min-seed3.decisions.csv")).unwrap();
    let png = std::env::temp_dir().join(format!("mini-session-{}.png", std::process::id()));
    let o = run(&["replay", &bag, "--json", "--figure", png.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    // The changes counted from the golden decisions, tick by tick.
    let actions: Vec<&str> = golden
        .lines()
        .skip(1)
        .map(|l| l.split_once(',').unwrap().1)
        .collect();
    let changes = actions.windows(2).filter(|w| w[0] != w[1]).count();
    let b = &v["behaviour"];
    assert_eq!(b["changes"], changes as u64);
    assert_eq!(b["behaviours"], changes as u64 + 1);
    let minutes = actions.len() as f64 * 0.5 / 60.0;
    let rate = b["changes_per_minute"].as_f64().unwrap();
    assert!((rate - changes as f64 / minutes).abs() < 1e-9, "{rate}");
    let mean_s = b["mean_s"].as_f64().unwrap();
    assert!((mean_s - 60.0 * minutes / (changes as f64 + 1.0)).abs() < 1e-9);
    let shares: f64 = b["time_share"]
        .as_object()
        .unwrap()
        .values()
        .map(|s| s.as_f64().unwrap())
        .sum();
    assert!((shares - 1.0).abs() < 1e-9, "{shares}");
    let (w, h, colours) = crate::png_check(&png);
    assert_eq!((w, h), (1500, 900));
    assert!(colours > 20, "{colours} colours");
    std::fs::remove_file(&png).ok();
    // A figure of nothing is an error, not an empty picture.
    let o = run(&[
        "replay",
        &bag,
        "--start",
        "1000",
        "--figure",
        png.to_str().unwrap(),
    ]);
    assert_clean_failure(&o, "no ticks to draw");
}

#[test]
fn a_closed_pipe_ends_a_printing_command_quietly() {
    use std::io::{BufRead, BufReader};
    // Far more than a pipe buffer holds, so the writer meets the closed end.
    let mut child = Command::new(env!("CARGO_BIN_EXE_mini-decision"))
        .args([
            "sim",
            "--baseline",
            "random",
            "--episodes",
            "5000",
            "--max-steps",
            "1",
        ])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("the binary runs");
    let mut first = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut first)
        .unwrap();
    assert!(!first.is_empty());
    let o = child.wait_with_output().unwrap();
    let err = stderr(&o);
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn policy_re_export_writes_the_folded_file_and_refuses_foreign_ones() {
    let dir = std::env::temp_dir().join(format!("mini-reexport-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("ddqn.onnx");
    let o = run(&[
        "policy",
        "re-export",
        "models/ddqn.onnx",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let said = String::from_utf8_lossy(&o.stdout);
    assert!(said.contains("the greedy action on 0"), "{said}");
    let inspect = run(&["policy", "inspect", out.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&inspect.stdout);
    assert!(text.contains("mini_decision.algorithm = ddqn"), "{text}");
    // Not one of our exports: refused, nothing written.
    let foreign = dir.join("foreign.onnx");
    let o = run(&[
        "policy",
        "re-export",
        "tests/data/session-2min-seed3.mcap",
        "--out",
        foreign.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("not an ONNX model"), "{}", stderr(&o));
    assert!(!foreign.exists());
    std::fs::remove_dir_all(dir).ok();
}

/// The README's first command, shortened: the node and a simulated Mini
/// talking over real DDS, faster than real time (a minute of the robot's
/// time in 6 s), with the live status line.
#[test]
fn the_node_runs_with_a_simulated_robot() {
    let dir = std::env::temp_dir().join(format!("mini-cli-simrobot-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let state = dir.join("state.json");
    let o = Command::new(env!("CARGO_BIN_EXE_mini-decision"))
        .args([
            "node",
            "--simulated-robot",
            "--ticks",
            "120",
            "--speed",
            "10",
        ])
        .args(["--ros-args", "-p"])
        .arg(format!("state_file:={}", state.display()))
        .env("ROS_DOMAIN_ID", crate::domains::CLI_NODE.to_string())
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .output()
        .expect("the binary runs");
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("a JSON summary");
    assert_eq!(v["ticks"], 120, "{v}");
    assert!(v["commands"].as_u64().unwrap() > 0, "{v}");
    assert_eq!(v["policy_faults"], 0, "{v}");
    assert_eq!(v["inputs_rejected"], 0, "{v}");
    // The status line, rewritten in place each tick.
    let status = err.rsplit('\r').nth(1).unwrap_or_default();
    assert!(
        status.starts_with("tick ") && status.contains("phys") && status.contains("social"),
        "status line: {status:?}"
    );
    let saved = mini_decision::decision::SavedState::load(&state).unwrap();
    assert_eq!(saved.tick, 120);
    // The simulated robot's faces and light reached the node.
    let inputs = saved.inputs.expect("the inputs' memory is saved");
    assert!(
        inputs.face.is_some() && inputs.light.is_some(),
        "{inputs:?}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// ROS 2 security is refused loudly, not ignored (the node has none).
#[test]
fn security_is_refused_with_a_reason() {
    let o = Command::new(env!("CARGO_BIN_EXE_mini-decision"))
        .args(["node", "--ticks", "1"])
        .env("ROS_SECURITY_ENABLE", "true")
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("ROS_SECURITY_ENABLE=true"),
        "{}",
        stderr(&o)
    );
    let o = Command::new(env!("CARGO_BIN_EXE_mini-decision"))
        .args(["node", "--ticks", "1", "--ros-args", "--enclave", "/mini"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(stderr(&o).contains("security"), "{}", stderr(&o));
}
