//! When a held decision ends early: the reasons a person accepts, read from
//! two consecutive observations (training, the simulator and the node share
//! them), and the frontier that `sim --hold-steps` runs are drawn on.

use mini_decision::model::{Action, CRITICAL_MOTIVATION, Model, ModelConfig, Observation};
use std::process::Command;

fn model() -> Model {
    Model::new(ModelConfig::default())
}

/// Motivations all low, lit, the user present, no agenda event.
fn calm() -> Observation {
    let mut o = [5.0f32; 11];
    o[7] = 1.0;
    o[8] = 1.0;
    o[9] = 0.0;
    o[10] = 0.0;
    o
}

#[test]
fn a_hold_runs_on_in_a_quiet_world() {
    let m = model();
    for a in Action::ALL {
        // Sleep cannot act in the light (below).
        assert_eq!(m.hold_ends(&calm(), &calm(), a), a == Action::Sleep, "{a}");
    }
}

#[test]
fn an_agenda_event_ends_any_hold() {
    let m = model();
    let mut now = calm();
    now[9] = 1.0;
    now[10] = 3.0;
    assert!(m.hold_ends(&calm(), &now, Action::PlayAlone));
    // Still the same event a tick later: no new reason.
    assert!(!m.hold_ends(&now, &now, Action::PlayAlone));
}

#[test]
fn a_critical_need_that_can_now_be_served_ends_a_hold() {
    let m = model();
    // Sleep (index 0) critical in the light: nothing to do about it yet.
    let mut lit = calm();
    lit[0] = CRITICAL_MOTIVATION + 10.0;
    assert!(!m.hold_ends(&lit, &lit, Action::PlayAlone));
    // The light goes out: the hold ends, and it would not for a mild need.
    let mut dark = lit;
    dark[7] = 0.0;
    assert!(m.hold_ends(&lit, &dark, Action::PlayAlone));
    let (mut mild_lit, mut mild_dark) = (calm(), dark);
    mild_lit[0] = 5.0;
    mild_dark[0] = 5.0;
    assert!(!m.hold_ends(&mild_lit, &mild_dark, Action::PlayAlone));
    // The user comes while a need that wants the user (index 1, play with
    // the user) is critical.
    let mut alone = calm();
    alone[8] = 0.0;
    alone[1] = CRITICAL_MOTIVATION + 10.0;
    let mut came = alone;
    came[8] = 1.0;
    assert!(m.hold_ends(&alone, &came, Action::PlayAlone));
    assert!(!m.hold_ends(&alone, &came, Action::PlayWithUser));
}

#[test]
fn a_behaviour_that_can_no_longer_act_ends() {
    let m = model();
    let mut gone = calm();
    gone[8] = 0.0;
    assert!(m.hold_ends(&calm(), &gone, Action::PlayWithUser));
    assert!(!m.hold_ends(&calm(), &gone, Action::PlayAlone));
    let mut dark = calm();
    dark[7] = 0.0;
    let mut lit = dark;
    lit[7] = 1.0;
    assert!(!m.hold_ends(&dark, &dark, Action::Sleep));
    assert!(m.hold_ends(&dark, &lit, Action::Sleep));
}

#[test]
fn done_ends_a_call_when_the_user_comes_and_an_agenda_action_once_served() {
    let m = model();
    let mut alone = calm();
    alone[8] = 0.0;
    assert!(m.hold_ends(&alone, &calm(), Action::CallUser));
    let mut pending = calm();
    pending[9] = 1.0;
    pending[10] = 2.0;
    assert!(m.hold_ends(&pending, &calm(), Action::PlannedActivity));
    assert!(!m.hold_ends(&pending, &pending, Action::PlannedActivity));
}

#[test]
fn another_need_turning_critical_ends_a_hold_but_the_one_served_does_not() {
    let m = model();
    let (mut before, mut now) = (calm(), calm());
    // Index 5 is stress; meditation serves it, play_alone does not.
    before[5] = CRITICAL_MOTIVATION - 1.0;
    now[5] = CRITICAL_MOTIVATION + 1.0;
    assert!(m.hold_ends(&before, &now, Action::PlayAlone));
    assert!(!m.hold_ends(&before, &now, Action::Meditate));
    // Already critical: no new reason.
    assert!(!m.hold_ends(&now, &now, Action::PlayAlone));
}

fn sim(args: &[&str]) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_mini-decision"))
        .args(args)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8(o.stdout).unwrap()
}

#[test]
fn the_frontier_tabulates_and_draws_sim_runs() {
    let dir = std::env::temp_dir().join(format!("mini-frontier-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut runs = Vec::new();
    let per_step = concat!(env!("CARGO_MANIFEST_DIR"), "/models/rainbow.onnx");
    let sim_with = |flag: &str, value: &str| {
        sim(&[
            "sim",
            "--policy",
            per_step,
            "--episodes",
            "3",
            "--seed",
            "7",
            flag,
            value,
            "--json",
        ])
    };
    for hold in ["1", "6"] {
        let path = dir.join(format!("rainbow-{hold}.json"));
        std::fs::write(&path, sim_with("--hold-steps", hold)).unwrap();
        runs.push(format!("rainbow={}", path.display()));
    }
    // A margin on the same policy's values: fewer changes, and the report
    // says what it cost to switch.
    let margin = dir.join("margin.json");
    let json = sim_with("--switch-cost", "0.5");
    std::fs::write(&margin, json).unwrap();
    runs.push(format!("margin={}", margin.display()));
    let png = dir.join("frontier.png");
    let mut args = vec![
        "frontier".to_string(),
        "--out".into(),
        png.display().to_string(),
        "--estimate-from".into(),
        "rainbow".into(),
    ];
    args.extend(runs);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let table = sim(&args);
    let rows: Vec<&str> = table
        .lines()
        .filter(|l| l.starts_with("| rainbow"))
        .collect();
    assert_eq!(rows.len(), 2, "{table}");
    let cell =
        |row: &str, k: usize| -> f64 { row.split('|').nth(k).unwrap().trim().parse().unwrap() };
    let cpm = |row: &str| cell(row, 7);
    // Held 6 ticks, the policy changes behaviour far less often.
    assert!(cpm(rows[1]) < cpm(rows[0]) / 3.0, "{table}");
    let row = table.lines().find(|l| l.starts_with("| margin")).unwrap();
    assert_eq!(cell(row, 3), 0.5, "{table}");
    assert!(cpm(row) < cpm(rows[0]) / 2.0, "{table}");
    // The estimate starts at the first rainbow run and falls with calm.
    let estimate = |at: &str| -> f64 {
        let row = table
            .lines()
            .find(|l| l.starts_with(&format!("| {at} |")))
            .unwrap_or_else(|| panic!("no estimate at {at}: {table}"));
        cell(row, 2)
    };
    assert!(
        table.contains("sawtooth estimate through rainbow"),
        "{table}"
    );
    assert!(
        estimate("20") < estimate("55") && estimate("55") < cell(rows[0], 5) + 0.1,
        "{table}"
    );
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    // Not a sim report: a clear error naming the file.
    let bad = dir.join("bad.json");
    std::fs::write(&bad, "{}").unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_mini-decision"))
        .args(["frontier", bad.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("bad.json") && e.contains("sim --json"), "{e}");
    // An estimate through a run that is not there.
    let o = Command::new(env!("CARGO_BIN_EXE_mini-decision"))
        .args([
            "frontier",
            "--estimate-from",
            "nobody",
            margin.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("nobody"), "{e}");
    std::fs::remove_dir_all(dir).ok();
}
