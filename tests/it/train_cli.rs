//! `mini-decision train` end to end for every algorithm: a few short
//! episodes with real updates, the run directory, the exported policy
//! reloaded by `policy inspect` and evaluated by `sim --policy`.

use mini_decision::learn::algo::Algo;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mini-decision"))
        .args(args)
        .output()
        .expect("the binary runs")
}

fn ok(o: Output) -> String {
    assert!(
        o.status.success(),
        "failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout).unwrap()
}

fn scratch(name: &str) -> crate::scratch::Scratch {
    crate::scratch::Scratch::new(&format!("mini-decision-{name}"))
}

/// The preset with learning starting after 64 steps (PPO: rollouts of 64
/// steps), so short runs update.
fn quick_hyper(algo: Algo, dir: &Path) -> PathBuf {
    let text = algo
        .preset_yaml()
        .lines()
        .map(|l| match l.split(':').next() {
            Some("learning_starts") => "learning_starts: 64".to_string(),
            Some("batch_size") => "batch_size: 32".to_string(),
            Some("rollout_steps") => "rollout_steps: 64".to_string(),
            _ => l.to_string(),
        })
        .collect::<Vec<_>>()
        .join("\n");
    let path = dir.join(format!("{algo}.yaml"));
    std::fs::write(&path, text).unwrap();
    path
}

fn train(algo: Algo, dir: &Path, out: &Path) -> String {
    train_with(algo, &quick_hyper(algo, dir), "3", out, &[])
}

/// A short run (120 steps per episode, seed 3) with the given hyperparameters.
fn train_with(algo: Algo, hyper: &Path, episodes: &str, out: &Path, extra: &[&str]) -> String {
    let mut args = vec![
        "train",
        "--algo",
        algo.name(),
        "--episodes",
        episodes,
        "--max-steps",
        "120",
        "--seed",
        "3",
        "--out",
        out.to_str().unwrap(),
        "--hyper",
        hyper.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    ok(run(&args))
}

#[test]
fn every_algorithm_trains_exports_and_reloads() {
    let dir = scratch("train");
    for algo in Algo::ALL {
        let out = dir.join(algo.name());
        let printed = train(algo, &dir, &out);
        assert!(
            printed.contains(&format!("{algo} seed 3: 3 episodes")),
            "{printed}"
        );

        let csv = std::fs::read_to_string(out.join("metrics.csv")).unwrap();
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(
            lines[0],
            "episode,reward,steps,physiological_wellbeing,social_wellbeing,social_reward,changes_per_minute,env_steps,wall_s"
        );
        assert_eq!(lines.len(), 4, "{csv}");
        assert!(lines[1..].iter().all(|l| l.split(',').count() == 9));

        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                .unwrap();
        assert_eq!(summary["episodes"], 3);
        assert_eq!(summary["interrupted"], false);
        assert!(
            summary["updates"].as_u64().unwrap() > 0,
            "{algo} made no update: {summary}"
        );
        let hyper = std::fs::read_to_string(out.join("hyperparameters.yaml")).unwrap();
        assert!(
            hyper.contains("algorithm: ")
                && (hyper.contains("learning_starts: 64") || hyper.contains("rollout_steps: 64")),
            "{hyper}"
        );

        let policy = out.join("policy.onnx");
        let inspect = ok(run(&["policy", "inspect", policy.to_str().unwrap()]));
        assert!(
            inspect.contains(&format!("mini_decision.algorithm = {algo}")),
            "{inspect}"
        );
        assert!(!inspect.contains("warning"), "{inspect}");
        let sim = ok(run(&[
            "sim",
            "--policy",
            policy.to_str().unwrap(),
            "--episodes",
            "2",
            "--max-steps",
            "100",
            "--json",
        ]));
        let v: serde_json::Value = serde_json::from_str(&sim).unwrap();
        assert_eq!(v["episodes"].as_array().unwrap().len(), 2);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn same_seed_same_run() {
    let dir = scratch("determinism");
    for algo in [Algo::Rainbow, Algo::Ppo, Algo::Sac] {
        let (a, b) = (dir.join(format!("{algo}-a")), dir.join(format!("{algo}-b")));
        train(algo, &dir, &a);
        train(algo, &dir, &b);
        // Everything but the wall-clock column.
        let strip = |p: &Path| -> Vec<String> {
            std::fs::read_to_string(p.join("metrics.csv"))
                .unwrap()
                .lines()
                .map(|l| l.rsplit_once(',').unwrap().0.to_string())
                .collect()
        };
        assert_eq!(strip(&a), strip(&b), "{algo}");
        let bytes = |p: &Path| std::fs::read(p.join("policy.onnx")).unwrap();
        assert_eq!(bytes(&a), bytes(&b), "{algo}: the same weights");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `initial_deficit_max` starts training episodes nearer death: with
/// deficits up to 99 most of them end long before those of the spec's start.
#[test]
fn exploring_starts_begin_training_episodes_nearer_death() {
    let dir = scratch("spread");
    let plain = quick_hyper(Algo::Dqn, &dir);
    let wide = dir.join("wide.yaml");
    let text = std::fs::read_to_string(&plain).unwrap();
    std::fs::write(&wide, format!("{text}\ninitial_deficit_max: 99\n")).unwrap();
    let steps = |hyper: &Path, name: &str| -> (u32, String) {
        let out = dir.join(name);
        train_with(Algo::Dqn, hyper, "10", &out, &[]);
        let csv = std::fs::read_to_string(out.join("metrics.csv")).unwrap();
        let total = csv
            .lines()
            .skip(1)
            .map(|l| l.split(',').nth(2).unwrap().parse::<u32>().unwrap())
            .sum();
        (
            total,
            std::fs::read_to_string(out.join("hyperparameters.yaml")).unwrap(),
        )
    };
    let (spec_steps, spec_hyper) = steps(&plain, "plain");
    let (wide_steps, wide_hyper) = steps(&wide, "wide");
    assert!(!spec_hyper.contains("initial_deficit_max"), "{spec_hyper}");
    assert!(
        wide_hyper.contains("initial_deficit_max: 99"),
        "{wide_hyper}"
    );
    assert!(
        f64::from(wide_steps) < 0.8 * f64::from(spec_steps),
        "{wide_steps} steps with exploring starts against {spec_steps}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_training_arguments_fail_cleanly() {
    let dir = scratch("badtrain");
    let out = dir.join("x");
    let o = run(&[
        "train",
        "--algo",
        "alphazero",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("unknown algorithm `alphazero`"));
    let bad = dir.join("bad.yaml");
    std::fs::write(
        &bad,
        Algo::Dqn
            .preset_yaml()
            .replace("\ngamma: 0.9\n", "\ngamma: 1.5\n"),
    )
    .unwrap();
    let o = run(&[
        "train",
        "--algo",
        "dqn",
        "--out",
        out.to_str().unwrap(),
        "--hyper",
        bad.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("gamma") && !err.contains("panicked"),
        "{err}"
    );
    let o = run(&["policy", "inspect", bad.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    let named = err.contains("not an ONNX model") || err.contains("not a mini-decision policy");
    assert!(
        !o.status.success() && err.contains("bad.yaml") && named,
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn ctrl_c_stops_cleanly_and_keeps_what_was_learnt() {
    let dir = scratch("interrupt");
    let out = dir.join("run");
    let hyper = quick_hyper(Algo::Dqn, &dir);
    let child = Command::new(env!("CARGO_BIN_EXE_mini-decision"))
        .args([
            "train",
            "--algo",
            "dqn",
            "--episodes",
            "100000",
            "--max-steps",
            "100",
            "--seed",
            "1",
        ])
        .args([
            "--out",
            out.to_str().unwrap(),
            "--hyper",
            hyper.to_str().unwrap(),
        ])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until some episodes are on disk, then interrupt as a terminal would.
    let csv = out.join("metrics.csv");
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);
    while std::fs::read_to_string(&csv).map_or(0, |s| s.lines().count()) < 4 {
        assert!(std::time::Instant::now() < deadline, "no episodes written");
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let status = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let output = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{err}");
    assert!(err.contains("interrupted after"), "{err}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["interrupted"], true);
    let episodes = summary["episodes"].as_u64().unwrap();
    let rows = std::fs::read_to_string(&csv).unwrap().lines().count() as u64 - 1;
    assert_eq!(rows, episodes, "every finished episode is in metrics.csv");
    assert!(
        ok(run(&[
            "policy",
            "inspect",
            out.join("policy.onnx").to_str().unwrap()
        ]))
        .contains("episodes = ")
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn checkpoints_are_the_policy_of_their_episode_and_select_keeps_the_best() {
    let dir = scratch("checkpoints");
    let hyper = quick_hyper(Algo::Rainbow, &dir);
    let train = |out: &Path, episodes: &str, extra: &[&str]| {
        train_with(Algo::Rainbow, &hyper, episodes, out, extra);
    };
    let (long, short) = (dir.join("long"), dir.join("short"));
    train(&long, "4", &["--checkpoint-every", "2"]);
    train(&short, "2", &[]);
    let read = |p: PathBuf| std::fs::read(p).unwrap();
    let ckpt = long.join("checkpoints");
    let mut names: Vec<String> = std::fs::read_dir(&ckpt)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    assert_eq!(names, ["episode-0002.onnx", "episode-0004.onnx"]);
    // A checkpoint is exactly what a run stopped at that episode exports.
    assert_eq!(
        read(ckpt.join("episode-0002.onnx")),
        read(short.join("policy.onnx"))
    );
    assert_eq!(
        read(ckpt.join("episode-0004.onnx")),
        read(long.join("policy.onnx"))
    );
    let never = dir.join("x");
    let o = run(&[
        "train",
        "--algo",
        "dqn",
        "--out",
        never.to_str().unwrap(),
        "--checkpoint-every",
        "0",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("--checkpoint-every"),
        "{err}"
    );
    assert!(!never.exists());

    // Select among the checkpoints and the two shipped policies.
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let files: Vec<PathBuf> = vec![
        ckpt.join("episode-0002.onnx"),
        root.join("models/ddqn.onnx"),
        root.join("models/rainbow.onnx"),
    ];
    let chosen = dir.join("chosen.onnx");
    let mut args = vec!["policy", "select", "--episodes", "3", "--max-steps", "300"];
    args.extend(files.iter().map(|f| f.to_str().unwrap()));
    args.extend(["--json", "--out", chosen.to_str().unwrap()]);
    let report: serde_json::Value = serde_json::from_str(&ok(run(&args))).unwrap();
    let rows = report["candidates"].as_array().unwrap();
    assert_eq!(rows.len(), 3);
    // Survival, then physiological well-being (no ties among these files).
    let key = |r: &serde_json::Value| {
        (
            r["survived"].as_u64().unwrap(),
            r["mean"]["physiological_wellbeing"].as_f64().unwrap(),
        )
    };
    let mut expected = 0;
    for (i, r) in rows.iter().enumerate() {
        if key(r) > key(&rows[expected]) {
            expected = i;
        }
    }
    assert_eq!(report["selected"], rows[expected]["file"]);
    assert_eq!(read(chosen.clone()), read(files[expected].clone()));
    // The scores are sim's own on the same seeds.
    let sim = ok(run(&[
        "sim",
        "--policy",
        files[1].to_str().unwrap(),
        "--episodes",
        "3",
        "--max-steps",
        "300",
        "--seed",
        "1000",
        "--json",
    ]));
    let sim: serde_json::Value = serde_json::from_str(&sim).unwrap();
    assert_eq!(rows[1]["mean"], sim["mean"]);

    // Floors leave candidates out; none above them is an error, nothing written.
    let out = dir.join("never.onnx");
    let floor = format!("{}", rows[2]["mean"]["reward"].as_f64().unwrap() + 1e-3);
    let mut args = vec!["policy", "select", "--episodes", "3", "--max-steps", "300"];
    args.extend([files[2].to_str().unwrap(), "--min-reward", &floor]);
    args.extend(["--out", out.to_str().unwrap()]);
    let o = run(&args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("no candidate reaches"),
        "{err}"
    );
    assert!(!out.exists());
    let floor = format!("{}", rows[2]["mean"]["reward"].as_f64().unwrap() - 1e-3);
    args[8] = &floor;
    ok(run(&args));
    assert_eq!(read(out.clone()), read(files[2].clone()));
    std::fs::remove_file(&out).unwrap();

    // A bad candidate fails the command by name and writes nothing.
    let bad = dir.join("bad.onnx");
    std::fs::write(&bad, b"not a model").unwrap();
    let o = run(&[
        "policy",
        "select",
        files[2].to_str().unwrap(),
        bad.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("bad.onnx"), "{err}");
    assert!(!out.exists());

    // A rerun into the same directory leaves no checkpoint of the old run.
    train(&long, "2", &[]);
    assert!(!ckpt.exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_run_keeps_the_checkpoint_that_survives_most_then_passes_most_probes() {
    let dir = scratch("validation");
    let hyper = quick_hyper(Algo::Rainbow, &dir);
    let text = std::fs::read_to_string(&hyper).unwrap()
        + "\nvalidation: {every: 1, from: 1, episodes: 2, seed: 7}\n";
    std::fs::write(&hyper, text).unwrap();
    let out = dir.join("run");
    train_with(
        Algo::Rainbow,
        &hyper,
        "4",
        &out,
        &["--checkpoint-every", "1"],
    );
    let csv = std::fs::read_to_string(out.join("validation.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next(),
        Some(
            "episode,survived,episodes,physiological_wellbeing,social_wellbeing,\
             wasted_actions,reward,probes_expected"
        )
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 4, "{csv}");
    for r in &rows {
        // Each row's probe count is what `policy inspect` finds on that checkpoint.
        let file = out.join(format!("checkpoints/episode-{:04}.onnx", r[0] as u32));
        let inspected: serde_json::Value = serde_json::from_str(&ok(run(&[
            "policy",
            "inspect",
            "--json",
            file.to_str().unwrap(),
        ])))
        .unwrap();
        let expected = inspected["sense_probes"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|p| p["expected"].as_bool().unwrap())
            .count();
        assert_eq!(r[7], expected as f64, "{csv}");
    }
    // The rule: most survived, then most probes, then physiological and
    // social well-being, fewer wasted actions, reward; the first of equals.
    let key = |r: &Vec<f64>| [r[1], r[7], r[3], r[4], -r[5], r[6]];
    let mut best = &rows[0];
    for r in &rows[1..] {
        if key(r).partial_cmp(&key(best)) == Some(std::cmp::Ordering::Greater) {
            best = r;
        }
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["selected_episode"].as_f64(), Some(best[0]), "{csv}");
    let chosen = out.join(format!("checkpoints/episode-{:04}.onnx", best[0] as u32));
    assert_eq!(
        std::fs::read(chosen).unwrap(),
        std::fs::read(out.join("policy.onnx")).unwrap()
    );
}
