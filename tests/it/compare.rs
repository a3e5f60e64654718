//! `mini-decision compare`: aggregation of hand-written run directories
//! (hand-checked numbers; missing and half-written runs named, never
//! averaged) and a reduced sweep end to end (figures, resume, determinism
//! across --jobs).

use mini_decision::compare::runs::{RunState, Sweep, check_run};
use mini_decision::learn::algo::Algo;
use mini_decision::learn::metrics_csv::{MetricsRow, MetricsWriter};
use mini_decision::learn::run::{Last10, RunSummary};
use mini_decision::model::Model;
use serde_json::Value;
use std::path::Path;
use std::process::{Command, Output};

fn bin(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mini-decision"))
        .args(args)
        .output()
        .expect("the binary runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn ok(o: Output) -> Output {
    assert!(o.status.success(), "failed: {}", stderr(&o));
    o
}

fn scratch(name: &str) -> crate::scratch::Scratch {
    crate::scratch::Scratch::new(&format!("mini-decision-{name}"))
}

fn sweep(algos: &[Algo], runs: u32, episodes: u32) -> Sweep {
    Sweep {
        algos: algos.to_vec(),
        runs,
        episodes,
        max_steps: 3000,
        model_config_sha256: Model::default().config_sha256().to_string(),
        sim_config_sha256: "sim".into(),
        hyper: Default::default(),
    }
}

/// Writes a run directory as `train` would, with the given rewards; the
/// other metrics derive from the reward so each is checked.
fn write_run(sweep: &Sweep, out: &Path, algo: Algo, seed: u64, rewards: &[f64], wall_s: f64) {
    let spec = sweep.run_spec(out, algo, seed);
    std::fs::create_dir_all(&spec.out).unwrap();
    let mut csv = MetricsWriter::new(Vec::new()).unwrap();
    for (i, r) in rewards.iter().enumerate() {
        let episode = i as u32 + 1;
        csv.write(&MetricsRow {
            episode,
            reward: *r,
            steps: (2.0 * r) as u32,
            physiological_wellbeing: 50.0 + r,
            social_wellbeing: 90.0,
            social_reward: r / 10.0,
            env_steps: episode as u64 * 100,
            wall_s: wall_s * episode as f64 / rewards.len() as f64,
            changes_per_minute: 100.0 - r,
        })
        .unwrap();
    }
    let csv = csv.into_inner().unwrap();
    std::fs::write(spec.out.join("metrics.csv"), csv).unwrap();
    // As `train` writes it: the preset nested under `hyperparameters`.
    let hyper: String = yaml_serde::to_string(&spec.hyper)
        .unwrap()
        .lines()
        .map(|l| format!("  {l}\n"))
        .collect();
    let effective = format!(
        "algorithm: {}\nseed: {seed}\nepisodes: {}\nmax_steps: {}\nmodel_config_sha256: {}\nhyperparameters:\n{hyper}",
        algo.name(),
        sweep.episodes,
        sweep.max_steps,
        sweep.model_config_sha256
    );
    std::fs::write(spec.out.join("hyperparameters.yaml"), effective).unwrap();
    let summary = RunSummary {
        algorithm: algo.name().into(),
        seed,
        episodes_requested: sweep.episodes,
        episodes: rewards.len() as u32,
        env_steps: rewards.len() as u64 * 100,
        updates: 0,
        wall_s,
        interrupted: (rewards.len() as u32) < sweep.episodes,
        model_config_sha256: sweep.model_config_sha256.clone(),
        last10: Some(Last10 {
            reward: 0.0,
            steps: 0.0,
            physiological_wellbeing: 0.0,
            social_wellbeing: 0.0,
            social_reward: 0.0,
        }),
        policy: "policy.onnx".into(),
        selected_episode: None,
    };
    std::fs::write(
        spec.out.join("summary.json"),
        serde_json::to_string_pretty(&summary).unwrap(),
    )
    .unwrap();
}

/// Writes `OUT/baselines/<name>.json` as `sim --json` would, with the given
/// rewards (steps 3000, physiological 90 + reward / 10).
fn write_baseline(sweep: &Sweep, out: &Path, name: &str, rewards: &[f64], max_steps: u32) {
    let episodes: Vec<Value> = rewards
        .iter()
        .map(|r| {
            serde_json::json!({
                "reward": r, "steps": 3000, "physiological_wellbeing": 90.0 + r / 10.0,
                "social_wellbeing": 100.0, "social_reward": 5.0, "changes_per_minute": 20.0,
                "end": "survived"
            })
        })
        .collect();
    let file = serde_json::json!({
        "policy": name, "seed": 0, "init": "random", "max_steps": max_steps,
        "model_config_sha256": sweep.model_config_sha256,
        "sim_config_sha256": sweep.sim_config_sha256,
        "wall_s": 3.5, "survived": rewards.len(), "episodes": episodes, "mean": {}
    });
    std::fs::create_dir_all(out.join("baselines")).unwrap();
    std::fs::write(
        out.join("baselines").join(format!("{name}.json")),
        file.to_string(),
    )
    .unwrap();
}

fn ramp(offset: f64) -> Vec<f64> {
    (1..=12).map(|t| f64::from(t) + offset).collect()
}

fn results(dir: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("results.json")).unwrap()).unwrap()
}

fn algo_result<'a>(r: &'a Value, name: &str) -> &'a Value {
    r["algorithms"]
        .as_array()
        .unwrap()
        .iter()
        .find(|a| a["algorithm"] == name)
        .unwrap_or_else(|| panic!("{name} in {r}"))
}

fn close(v: &Value, want: f64) {
    let got = v.as_f64().unwrap_or_else(|| panic!("{v} is not a number"));
    assert!((got - want).abs() < 1e-9, "{got} vs {want}");
}

#[test]
fn aggregate_only_gives_hand_checked_numbers() {
    let dir = scratch("compare-synthetic");
    let sw = sweep(&[Algo::Dqn, Algo::Ddqn], 2, 12);
    sw.save(&dir).unwrap();
    // DQN: rewards 1..12 and 11..22: last-10 means 7.5 and 17.5.
    write_run(&sw, &dir, Algo::Dqn, 0, &ramp(0.0), 10.0);
    write_run(&sw, &dir, Algo::Dqn, 1, &ramp(10.0), 30.0);
    // DDQN: constant 4 and 8.
    write_run(&sw, &dir, Algo::Ddqn, 0, &[4.0; 12], 5.0);
    write_run(&sw, &dir, Algo::Ddqn, 1, &[8.0; 12], 7.0);
    let dir_s = dir.to_str().unwrap();
    let o = ok(bin(&["compare", "--aggregate-only", dir_s]));
    let table = String::from_utf8(o.stdout).unwrap();

    let r = results(&dir);
    let dqn = algo_result(&r, "dqn");
    close(&dqn["last10"]["reward"]["mean"], 12.5);
    close(&dqn["last10"]["reward"]["std"], 10.0 / 2f64.sqrt());
    close(&dqn["last10"]["steps"]["mean"], 25.0);
    close(&dqn["last10"]["physiological_wellbeing"]["mean"], 62.5);
    close(&dqn["last10"]["social_wellbeing"]["std"], 0.0);
    close(&dqn["last10"]["social_reward"]["mean"], 1.25);
    close(&dqn["wall_s"]["mean"], 20.0);
    close(&dqn["wall_s_total"], 40.0);
    // The smoothed curve's first point: (1/20 + 11/20) / 2.
    close(&dqn["curves"]["reward"]["mean"][0], 0.3);
    assert_eq!(
        dqn["curves"]["reward"]["mean"].as_array().unwrap().len(),
        12
    );
    let ddqn = algo_result(&r, "ddqn");
    close(&ddqn["last10"]["reward"]["mean"], 6.0);
    close(&ddqn["last10"]["reward"]["std"], 8f64.sqrt());
    close(&r["total_run_wall_s"], 52.0);
    // Table rows in Algo::ALL order, with the same numbers.
    let dqn_row = table
        .find("| dqn | 2 | 12.5 ± 7.1 | 25.0 ± 14.1")
        .expect(&table);
    let ddqn_row = table.find("| ddqn | 2 | 6.0 ± 2.8 |").expect(&table);
    // Changes per minute, 100 - reward here, over the same last episodes.
    let dqn_line = table.lines().find(|l| l.starts_with("| dqn |")).unwrap();
    assert!(dqn_line.contains("| 87.5 ± 7.1 |"), "{dqn_line}");
    assert!(dqn_row < ddqn_row);
    assert!(
        table.contains("--algos dqn,ddqn --runs 2 --episodes 12"),
        "{table}"
    );
    for f in [
        "table.md",
        "fig5_reward.png",
        "fig6_steps.png",
        "fig7_physiological.png",
        "fig8_social.png",
        "behaviour_changes.png",
    ] {
        assert!(dir.join(f).is_file(), "{f}");
    }
    assert!(
        !table.contains("planner"),
        "no baselines, no column: {table}"
    );
}

#[test]
fn baselines_are_summarised_over_episodes_and_checked_against_the_sweep() {
    let dir = scratch("compare-baselines");
    let sw = sweep(&[Algo::Dqn], 2, 12);
    sw.save(&dir).unwrap();
    write_run(&sw, &dir, Algo::Dqn, 0, &ramp(0.0), 10.0);
    write_run(&sw, &dir, Algo::Dqn, 1, &ramp(10.0), 30.0);
    // The planner: 10 and 30, six times each (mean 20); the heuristic: 16.
    let planner: Vec<f64> = (0..12)
        .map(|i| if i % 2 == 0 { 10.0 } else { 30.0 })
        .collect();
    write_baseline(&sw, &dir, "planner", &planner, 3000);
    write_baseline(&sw, &dir, "heuristic", &[16.0; 12], 3000);
    let dir_s = dir.to_str().unwrap();
    let table = String::from_utf8(ok(bin(&["compare", "--aggregate-only", dir_s])).stdout).unwrap();

    let r = results(&dir);
    // DQN's last-10 reward 12.5 against the planner's 20.
    close(&algo_result(&r, "dqn")["reward_fraction_of_planner"], 0.625);
    let b = r["baselines"].as_array().unwrap();
    assert_eq!(b.len(), 2);
    assert_eq!(b[0]["baseline"], "heuristic");
    let p = &b[1];
    assert_eq!(p["baseline"], "planner");
    assert_eq!(p["episodes"], 12);
    close(&p["over_episodes"]["reward"]["mean"], 20.0);
    // Sample std of six 10s and six 30s: sqrt(12 * 100 / 11).
    close(
        &p["over_episodes"]["reward"]["std"],
        (1200.0f64 / 11.0).sqrt(),
    );
    close(&p["over_episodes"]["physiological_wellbeing"]["mean"], 92.0);
    assert!(table.contains("| 62.5% |"), "{table}");
    assert!(
        table.contains("| planner | 12 | 20.0 ± 10.4 | 3000.0 ± 0.0 | 92.00 ± 1.04 |"),
        "{table}"
    );
    assert!(table.contains("| heuristic | 12 | 16.0 ± 0.0 |"), "{table}");
    assert!(
        table.contains("| 5.0 ± 0.0 | 20.0 ± 0.0 | 12/12 |"),
        "{table}"
    );

    // A baseline of another sweep (other max_steps), or half written, is
    // named and nothing is aggregated.
    write_baseline(&sw, &dir, "planner", &planner, 50);
    let o = bin(&["compare", "--aggregate-only", dir_s]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("planner.json: max_steps is 50, the sweep's is 3000"),
        "{}",
        stderr(&o)
    );
    let path = dir.join("baselines/planner.json");
    write_baseline(&sw, &dir, "planner", &planner, 3000);
    let text = std::fs::read_to_string(&path).unwrap();
    std::fs::write(&path, &text[..text.len() / 2]).unwrap();
    let o = bin(&["compare", "--aggregate-only", dir_s]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("not a whole `sim --json` output"),
        "{}",
        stderr(&o)
    );
    // Fewer episodes than the sweep trains.
    write_baseline(&sw, &dir, "planner", &planner[..11], 3000);
    let o = bin(&["compare", "--aggregate-only", dir_s]);
    assert!(
        stderr(&o).contains("the episode count is 11, the sweep's is 12"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn missing_and_half_written_runs_are_reported_not_averaged() {
    let dir = scratch("compare-broken");
    let sw = sweep(&[Algo::Dqn, Algo::Ddqn], 2, 12);
    sw.save(&dir).unwrap();
    write_run(&sw, &dir, Algo::Dqn, 0, &ramp(0.0), 10.0);
    write_run(&sw, &dir, Algo::Dqn, 1, &ramp(10.0), 30.0);
    write_run(&sw, &dir, Algo::Ddqn, 0, &[4.0; 12], 5.0);
    // ddqn seed 1 missing.
    let spec = sw.run_spec(&dir, Algo::Ddqn, 1);
    assert_eq!(check_run(&sw, &spec), RunState::Missing);
    let o = bin(&["compare", "--aggregate-only", dir.to_str().unwrap()]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains("seed-1: missing") && e.contains("nothing aggregated"),
        "{e}"
    );
    assert!(!dir.join("results.json").exists());

    // Still running: no summary yet.
    write_run(&sw, &dir, Algo::Ddqn, 1, &[8.0; 12], 7.0);
    std::fs::remove_file(spec.out.join("summary.json")).unwrap();
    let RunState::Incomplete(why) = check_run(&sw, &spec) else {
        panic!()
    };
    assert!(why.contains("no summary.json"), "{why}");

    // Interrupted: fewer episodes than asked.
    write_run(&sw, &dir, Algo::Ddqn, 1, &[8.0; 7], 7.0);
    let RunState::Incomplete(why) = check_run(&sw, &spec) else {
        panic!()
    };
    assert!(why.contains("interrupted after 7 of 12"), "{why}");

    // metrics.csv cut short (a copy that stopped half way), summary intact.
    write_run(&sw, &dir, Algo::Ddqn, 1, &[8.0; 12], 7.0);
    let csv = std::fs::read_to_string(spec.out.join("metrics.csv")).unwrap();
    let cut = &csv[..csv.len() - 30];
    std::fs::write(spec.out.join("metrics.csv"), cut).unwrap();
    let RunState::Incomplete(why) = check_run(&sw, &spec) else {
        panic!()
    };
    assert!(why.contains("metrics.csv"), "{why}");
    let lines: Vec<&str> = csv.lines().collect();
    std::fs::write(spec.out.join("metrics.csv"), lines[..10].join("\n")).unwrap();
    let RunState::Incomplete(why) = check_run(&sw, &spec) else {
        panic!()
    };
    assert!(
        why.contains("metrics.csv has 9 episodes, summary.json says 12"),
        "{why}"
    );

    // Another sweep's run (a different max_steps) is not this sweep's.
    write_run(&sw, &dir, Algo::Ddqn, 1, &[8.0; 12], 7.0);
    let hyper = spec.out.join("hyperparameters.yaml");
    let text = std::fs::read_to_string(&hyper).unwrap();
    std::fs::write(&hyper, text.replace("max_steps: 3000", "max_steps: 50")).unwrap();
    let RunState::Incomplete(why) = check_run(&sw, &spec) else {
        panic!()
    };
    assert!(why.contains("max_steps is 50"), "{why}");

    // --partial: the complete algorithm only, the other listed.
    let o = ok(bin(&[
        "compare",
        "--aggregate-only",
        dir.to_str().unwrap(),
        "--partial",
    ]));
    assert!(
        stderr(&o).contains("WARNING: left out ddqn"),
        "{}",
        stderr(&o)
    );
    let r = results(&dir);
    assert_eq!(r["algorithms"].as_array().unwrap().len(), 1);
    close(&algo_result(&r, "dqn")["last10"]["reward"]["mean"], 12.5);
    assert_eq!(r["left_out"][0]["algorithm"], "ddqn");
    let table = std::fs::read_to_string(dir.join("table.md")).unwrap();
    assert!(
        table.contains("| ddqn | left out: 1 of 2 runs missing or unfinished"),
        "{table}"
    );
}

#[test]
fn a_missing_font_is_a_clear_error() {
    let dir = scratch("compare-font");
    let sw = sweep(&[Algo::Dqn], 1, 12);
    sw.save(&dir).unwrap();
    write_run(&sw, &dir, Algo::Dqn, 0, &ramp(0.0), 10.0);
    let dir_s = dir.to_str().unwrap();
    let o = bin(&[
        "compare",
        "--aggregate-only",
        dir_s,
        "--font",
        "/no/such/font.ttf",
    ]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("font /no/such/font.ttf not found"),
        "{}",
        stderr(&o)
    );
    // Not a font at all.
    let fake = dir.join("fake.ttf");
    std::fs::write(&fake, "not a font").unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_mini-decision"))
        .args(["compare", "--aggregate-only", dir_s])
        .env("MINI_DECISION_FONT", &fake)
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("is not a TrueType/OpenType font"),
        "{}",
        stderr(&o)
    );
    // One run: no spread, so the table shows means alone.
    ok(bin(&["compare", "--aggregate-only", dir_s]));
    let table = std::fs::read_to_string(dir.join("table.md")).unwrap();
    assert!(table.contains("| dqn | 1 | 7.5 | 15.0 |"), "{table}");
    let o = bin(&["compare", "--aggregate-only", dir_s, "--runs", "3"]);
    assert!(!o.status.success(), "sweep parameters come from sweep.yaml");
}

#[test]
fn aggregate_only_needs_a_sweep_file() {
    let dir = scratch("compare-nosweep");
    let o = bin(&["compare", "--aggregate-only", dir.to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("has no sweep.yaml"), "{}", stderr(&o));
}

/// PNG size from its header, and the number of distinct colours: a figure
/// with lines, bands and text has many.
fn metrics_without_wall(dir: &Path) -> String {
    std::fs::read_to_string(dir.join("metrics.csv"))
        .unwrap()
        .lines()
        .map(|l| l.rsplit_once(',').unwrap().0.to_string())
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn reduced_compare_end_to_end_resumes_and_is_independent_of_jobs() {
    let root = scratch("compare-e2e");
    let out = root.join("sweep");
    let out_s = out.to_str().unwrap();
    let args = |out: &str, jobs: &str| -> Vec<String> {
        [
            "compare",
            "--algos",
            "ddqn,dqn",
            "--runs",
            "2",
            "--episodes",
            "3",
            "--max-steps",
            "50",
            "--jobs",
            jobs,
            "--out",
            out,
        ]
        .map(String::from)
        .to_vec()
    };
    let run = |a: Vec<String>| bin(&a.iter().map(String::as_str).collect::<Vec<_>>());
    let first = ok(run(args(out_s, "2")));
    let e = stderr(&first);
    assert_eq!(e.matches("] dqn seed").count(), 2, "{e}");
    assert_eq!(e.matches("] ddqn seed").count(), 2, "{e}");
    for f in [
        "sweep.yaml",
        "table.md",
        "results.json",
        "logs/dqn-seed-1.log",
    ] {
        assert!(out.join(f).is_file(), "{f}");
    }
    for dir in ["dqn/seed-0", "dqn/seed-1", "ddqn/seed-0", "ddqn/seed-1"] {
        for f in [
            "metrics.csv",
            "hyperparameters.yaml",
            "policy.onnx",
            "summary.json",
        ] {
            assert!(out.join(dir).join(f).is_file(), "{dir}/{f}");
        }
    }
    for f in [
        "fig5_reward.png",
        "fig6_steps.png",
        "fig7_physiological.png",
        "fig8_social.png",
        "behaviour_changes.png",
    ] {
        let (w, h, colours) = crate::png_check(&out.join(f));
        assert_eq!((w, h), (1100, 700), "{f}");
        assert!(colours > 20, "{f}: {colours} colours");
    }
    let r = results(&out);
    // The recorded command makes the same sweep again, baselines included.
    let command = r["command"].as_str().unwrap();
    assert!(
        command.ends_with("--baselines heuristic,planner"),
        "{command}"
    );
    // Algo::ALL order whatever the order asked.
    assert_eq!(r["algorithms"][0]["algorithm"], "dqn");
    assert_eq!(r["algorithms"][1]["algorithm"], "ddqn");
    assert_eq!(r["algorithms"][0]["runs"], 2);
    assert_eq!(r["invocation"]["trained_runs"], 4);
    // The baselines, played over the sweep's 3 episodes by `sim` itself.
    let b = r["baselines"].as_array().unwrap();
    assert_eq!(
        b.iter()
            .map(|b| b["baseline"].as_str().unwrap())
            .collect::<Vec<_>>(),
        ["heuristic", "planner"]
    );
    let sim = ok(bin(&[
        "sim",
        "--baseline",
        "planner",
        "--episodes",
        "3",
        "--max-steps",
        "50",
        "--json",
    ]));
    let sim: Value = serde_json::from_slice(&sim.stdout).unwrap();
    let planner_file = out.join("baselines/planner.json");
    let played: Value =
        serde_json::from_str(&std::fs::read_to_string(&planner_file).unwrap()).unwrap();
    assert_eq!(played["episodes"], sim["episodes"]);
    assert!(r["algorithms"][0]["reward_fraction_of_planner"].is_f64());

    // Run for run, the metrics equal those of `train` alone.
    let alone = root.join("alone");
    ok(bin(&[
        "train",
        "--algo",
        "ddqn",
        "--seed",
        "1",
        "--episodes",
        "3",
        "--max-steps",
        "50",
        "--out",
        alone.to_str().unwrap(),
    ]));
    assert_eq!(
        metrics_without_wall(&alone),
        metrics_without_wall(&out.join("ddqn/seed-1"))
    );

    // Resume: nothing to train, the same numbers.
    let log = out.join("logs/dqn-seed-0.log");
    let mtime = std::fs::metadata(&log).unwrap().modified().unwrap();
    let again = ok(run(args(out_s, "2")));
    let e = stderr(&again);
    assert!(e.contains("4 of 4 runs already finished"), "{e}");
    assert!(!e.contains("] dqn seed"), "{e}");
    assert_eq!(std::fs::metadata(&log).unwrap().modified().unwrap(), mtime);
    assert!(!e.contains("baseline planner"), "{e}");
    let again_r = results(&out);
    // Nothing retrained: the same numbers, wall times (from summary.json) included.
    assert_eq!(again_r["algorithms"], r["algorithms"]);
    assert_eq!(again_r["baselines"], r["baselines"]);

    // A half-written baseline is moved aside and played again, to the same episodes.
    let text = std::fs::read_to_string(&planner_file).unwrap();
    std::fs::write(&planner_file, &text[..100]).unwrap();
    let e = stderr(&ok(run(args(out_s, "2"))));
    assert!(e.contains("aside/planner.json.1"), "{e}");
    let replayed: Value =
        serde_json::from_str(&std::fs::read_to_string(&planner_file).unwrap()).unwrap();
    assert_eq!(replayed["episodes"], played["episodes"]);

    // A half-written run is moved aside and redone, to the same metrics.
    let before = metrics_without_wall(&out.join("dqn/seed-1"));
    std::fs::remove_file(out.join("dqn/seed-1/summary.json")).unwrap();
    let redo = ok(run(args(out_s, "1")));
    let e = stderr(&redo);
    assert!(e.contains("dqn seed 1: no summary.json"), "{e}");
    assert!(e.contains("aside/dqn-seed-1.1"), "{e}");
    assert!(out.join("aside/dqn-seed-1.1/metrics.csv").is_file());
    assert_eq!(e.matches("] dqn seed 1").count(), 1, "{e}");
    assert_eq!(e.matches("] ").count(), 1, "{e}");
    assert_eq!(before, metrics_without_wall(&out.join("dqn/seed-1")));

    // --jobs 1 in a fresh directory: the same metrics, run for run.
    let serial = root.join("serial");
    ok(run(args(serial.to_str().unwrap(), "1")));
    for dir in ["dqn/seed-0", "dqn/seed-1", "ddqn/seed-0", "ddqn/seed-1"] {
        assert_eq!(
            metrics_without_wall(&out.join(dir)),
            metrics_without_wall(&serial.join(dir)),
            "{dir}"
        );
    }

    // Other parameters on the same directory are refused, naming them.
    let o = bin(&[
        "compare",
        "--algos",
        "dqn,ddqn",
        "--runs",
        "2",
        "--episodes",
        "4",
        "--max-steps",
        "50",
        "--out",
        out_s,
    ]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("episodes: 3 there, 4 now"),
        "{}",
        stderr(&o)
    );

    // --plan lists the train and sim lines of what is left.
    std::fs::remove_dir_all(out.join("ddqn/seed-0")).unwrap();
    std::fs::remove_file(out.join("baselines/heuristic.json")).unwrap();
    ok(bin(&[
        "compare",
        "--algos",
        "dqn,ddqn",
        "--runs",
        "2",
        "--episodes",
        "3",
        "--max-steps",
        "50",
        "--out",
        out_s,
        "--plan",
    ]));
    let plan = std::fs::read_to_string(out.join("commands.txt")).unwrap();
    assert_eq!(
        plan.trim(),
        format!(
            "mini-decision train --algo ddqn --seed 0 --episodes 3 --max-steps 50 --out {}\n\
             mini-decision sim --baseline heuristic --episodes 3 --max-steps 50 --seed 0 --json > {}",
            out.join("ddqn").join("seed-0").display(),
            out.join("baselines").join("heuristic.json").display()
        )
    );
}

#[test]
fn hyper_gives_one_algorithm_its_own_hyperparameters_and_the_sweep_keeps_them() {
    let root = scratch("compare-hyper");
    let out = root.join("sweep");
    let out_s = out.to_str().unwrap();
    // The DQN preset with a smaller network: a difference a run records.
    let preset = Algo::Dqn.preset_yaml();
    assert!(
        preset.contains("hidden: [24, 24, 24]"),
        "the preset changed"
    );
    let file = root.join("dqn-small.yaml");
    std::fs::write(
        &file,
        preset.replace("hidden: [24, 24, 24]", "hidden: [16]"),
    )
    .unwrap();
    let given = format!("dqn={}", file.display());
    let args = |extra: &[&str]| -> Vec<String> {
        let mut a: Vec<String> = [
            "compare",
            "--algos",
            "dqn,ddqn",
            "--runs",
            "1",
            "--episodes",
            "2",
            "--max-steps",
            "30",
            "--baselines",
            "none",
            "--out",
            out_s,
        ]
        .map(String::from)
        .to_vec();
        a.extend(extra.iter().map(|s| s.to_string()));
        a
    };
    let run = |a: Vec<String>| bin(&a.iter().map(String::as_str).collect::<Vec<_>>());

    // Refused before anything is written: an algorithm outside --algos, a
    // file that is not its hyperparameters.
    let o = run(args(&["--hyper", &format!("c51={}", file.display())]));
    assert!(
        stderr(&o).contains("c51 is not among the sweep's --algos"),
        "{}",
        stderr(&o)
    );
    let bad = root.join("bad.yaml");
    std::fs::write(&bad, "gamma: [oops]\n").unwrap();
    let o = run(args(&["--hyper", &format!("dqn={}", bad.display())]));
    assert!(!o.status.success());
    assert!(stderr(&o).contains("bad.yaml"), "{}", stderr(&o));
    assert!(!out.exists());

    ok(run(args(&["--hyper", &given])));
    let effective = |algo: &str| -> yaml_serde::Value {
        let text =
            std::fs::read_to_string(out.join(algo).join("seed-0/hyperparameters.yaml")).unwrap();
        yaml_serde::from_str::<yaml_serde::Value>(&text).unwrap()["hyperparameters"]["hidden"]
            .clone()
    };
    assert_eq!(
        effective("dqn"),
        yaml_serde::from_str::<yaml_serde::Value>("[16]").unwrap()
    );
    assert_eq!(
        effective("ddqn"),
        yaml_serde::from_str::<yaml_serde::Value>("[24, 24, 24]").unwrap()
    );
    assert!(out.join("hyper/dqn.yaml").exists());
    assert!(!out.join("hyper/ddqn.yaml").exists());
    let table = std::fs::read_to_string(out.join("table.md")).unwrap();
    let kept = format!(
        "--hyper {}",
        mini_decision::compare::shell::word(&format!(
            "dqn={}",
            out.join("hyper/dqn.yaml").display()
        ))
    );
    assert!(table.contains(&kept), "{table}");

    // The same directory without --hyper is another sweep.
    let o = run(args(&[]));
    assert!(!o.status.success());
    assert!(stderr(&o).contains("hyper dqn:"), "{}", stderr(&o));
    // Aggregation alone reads the sweep's own hyperparameters back.
    ok(bin(&["compare", "--aggregate-only", out_s]));
    // A run trained with other hyperparameters is named, not averaged.
    std::fs::remove_dir_all(out.join("dqn/seed-0")).unwrap();
    ok(bin(&[
        "train",
        "--algo",
        "dqn",
        "--seed",
        "0",
        "--episodes",
        "2",
        "--max-steps",
        "30",
        "--out",
        out.join("dqn/seed-0").to_str().unwrap(),
    ]));
    let o = bin(&["compare", "--aggregate-only", out_s]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("differ from the sweep's"),
        "{}",
        stderr(&o)
    );
    // A plan trains with the kept file.
    std::fs::remove_dir_all(out.join("dqn/seed-0")).unwrap();
    ok(run(args(&["--hyper", &given, "--plan"])));
    let plan = std::fs::read_to_string(out.join("commands.txt")).unwrap();
    assert!(
        plan.contains(&format!("--hyper {}", out.join("hyper/dqn.yaml").display())),
        "{plan}"
    );
}
