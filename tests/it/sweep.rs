//! The comparison sweep as library functions (`compare::sweep`): what is
//! left to do, the scheduler plan (each line a shell command, whatever the
//! paths), the child-process pool and the aggregation's refusals.

use mini_decision::compare::runs::Sweep;
use mini_decision::compare::shell;
use mini_decision::compare::sweep::{self, Children};
use mini_decision::learn::algo::Algo;
use mini_decision::model::Model;
use mini_decision::world::SimConfig;
use std::process::Command;
use std::sync::atomic::AtomicBool;

fn scratch(name: &str) -> crate::scratch::Scratch {
    // A space and a quote in the path: the plan must still be runnable.
    crate::scratch::Scratch::new(&format!("mini-decision sweep's {name}"))
}

fn tiny_sweep() -> Sweep {
    let model = Model::default();
    Sweep {
        algos: vec![Algo::Dqn],
        runs: 2,
        episodes: 2,
        max_steps: 20,
        model_config_sha256: model.config_sha256().to_string(),
        sim_config_sha256: SimConfig::default().sha256(),
        hyper: Default::default(),
    }
}

/// The words a POSIX shell makes of `line`.
fn shell_words(line: &str) -> Vec<String> {
    let out = Command::new("sh")
        .arg("-c")
        .arg(format!("printf '%s\\n' {line}"))
        .output()
        .unwrap();
    assert!(out.status.success());
    String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(String::from)
        .collect()
}

#[test]
fn quoted_words_survive_the_shell() {
    for word in [
        "plain",
        "with space",
        "it's",
        "$HOME",
        "a;b",
        "*",
        "",
        "-x=1,2",
    ] {
        assert_eq!(shell_words(&shell::word(word)), [word], "{word:?}");
    }
    assert_eq!(shell::word("runs/dqn/seed-0"), "runs/dqn/seed-0");
}

#[test]
fn the_plan_lists_what_is_left_as_shell_lines() {
    let out = scratch("plan");
    let sweep = tiny_sweep();
    sweep.save(&out).unwrap();
    let todo = sweep::todo(&out, &sweep, &["heuristic".into()], true).unwrap();
    assert_eq!((todo.done, todo.pending.len()), (0, 2));
    assert_eq!(todo.baselines_due, ["heuristic"]);
    let config = vec!["--sim-config".to_string(), "/a dir/sim.yaml".to_string()];
    let path = sweep::write_plan(&out, &todo, &sweep, &config).unwrap();
    let text = std::fs::read_to_string(path).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 3);
    let words = shell_words(lines[0]);
    let run0 = out.join("dqn/seed-0").display().to_string();
    assert_eq!(words[..2], ["mini-decision", "train"]);
    assert!(words.contains(&run0), "{words:?}");
    assert!(words.contains(&"/a dir/sim.yaml".to_string()), "{words:?}");
    let (cmd, file) = lines[2].split_once(" > ").unwrap();
    assert_eq!(shell_words(cmd)[1], "sim");
    assert_eq!(
        shell_words(file),
        [out.join("baselines/heuristic.json").display().to_string()]
    );
}

#[test]
fn a_sweep_runs_resumes_and_refuses_to_aggregate_what_is_missing() {
    let out = scratch("run");
    let sweep = tiny_sweep();
    sweep.save(&out).unwrap();
    let children = Children {
        exe: env!("CARGO_BIN_EXE_mini-decision").into(),
        jobs: 2,
        config_args: Vec::new(),
    };
    let todo = sweep::todo(&out, &sweep, &[], false).unwrap();
    let stop = AtomicBool::new(false);
    let (_, trained) = sweep::run(&out, &sweep, todo, &children, &stop).unwrap();
    assert_eq!(trained, 2);
    assert_eq!(sweep::todo(&out, &sweep, &[], false).unwrap().done, 2);

    // A cut metrics.csv is unfinished: moved aside (kept), trained again.
    let metrics = out.join("dqn/seed-1/metrics.csv");
    let text = std::fs::read_to_string(&metrics).unwrap();
    std::fs::write(&metrics, &text[..text.len() / 2]).unwrap();
    let again = sweep::todo(&out, &sweep, &[], false).unwrap();
    assert_eq!((again.done, again.pending.len()), (1, 1));
    assert!(out.join("aside/dqn-seed-1.1/metrics.csv").is_file());
    let err = sweep::aggregate_dir(&sweep, &out, false, None, None).unwrap_err();
    assert!(format!("{err:#}").contains("seed-1: missing"), "{err:#}");
    // --partial with nothing complete still refuses.
    assert!(sweep::aggregate_dir(&sweep, &out, true, None, None).is_err());
    let (_, trained) = sweep::run(&out, &sweep, again, &children, &stop).unwrap();
    assert_eq!(trained, 1);
}

#[test]
fn a_sweep_may_grow_its_runs_but_not_change_otherwise() {
    let out = scratch("grow");
    let there = tiny_sweep();
    let more = Sweep {
        runs: 5,
        ..tiny_sweep()
    };
    there.ensure_same(&there, &out).unwrap();
    // Run k is seed k whatever the count: the finished runs stay valid.
    there.ensure_same(&more, &out).unwrap();
    let err = more.ensure_same(&there, &out).unwrap_err().to_string();
    assert!(err.contains("runs: 5 there, 2 (a sweep may grow"), "{err}");
    let longer = Sweep {
        episodes: 3,
        ..tiny_sweep()
    };
    let err = there.ensure_same(&longer, &out).unwrap_err().to_string();
    assert!(err.contains("episodes: 2 there, 3 now"), "{err}");
}
