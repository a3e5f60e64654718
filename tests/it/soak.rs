//! The node with its simulated robot over DDS for a stretch of simulated
//! time, the black-box recorder on and periodic saves: resident memory
//! sampled, the state file read back at every sample, ticks counted, and
//! every recorded file replayed to the live node's decisions. `cargo test
//! --release --test it soak:: -- --ignored` runs ten simulated minutes (CI
//! runs it); with `MINI_DECISION_SOAK_HOURS=24` a day (at 100x, about 15
//! minutes).

use mini_decision::bag::replay::{ReplayOptions, replay};
use mini_decision::bag::{InputTopics, read_inputs};
use mini_decision::decision::SavedState;
use mini_decision::model::Model;
use mini_decision::msg::{self, Topics, cdr};
use mini_decision::policy::onnx::OnnxPolicy;
use mini_decision::ros::params::NodeConfig;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn rss_kb(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

#[test]
#[ignore = "slow: 10 simulated minutes of the node, recorded and replayed (CI runs it)"]
fn a_long_run_keeps_memory_flat_and_every_recording_replays() {
    let hours: f64 = std::env::var("MINI_DECISION_SOAK_HOURS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(10.0 / 60.0);
    let speed = if hours > 1.0 { 100.0 } else { 50.0 };
    let ticks = (hours * 7200.0).round() as u64;
    let dir = std::env::temp_dir().join(format!("mini-soak-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let state = dir.join("state.json");
    let started = Instant::now();
    let child = Command::new(env!("CARGO_BIN_EXE_mini-decision"))
        .args(["node", "--simulated-robot", "--speed", &speed.to_string()])
        .args(["--ticks", &ticks.to_string(), "--record"])
        .arg(dir.join("rec"))
        .args(["--ros-args", "-p"])
        .arg(format!("state_file:={}", state.display()))
        .env("ROS_DOMAIN_ID", crate::domains::SOAK.to_string())
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let pid = child.id();
    // RSS every second of wall time; the state file must parse whenever it exists.
    let mut rss = Vec::new();
    let sampler = std::thread::spawn({
        let state = state.clone();
        move || {
            let mut bad_states = 0;
            while let Some(kb) = rss_kb(pid) {
                rss.push((started.elapsed().as_secs_f64(), kb));
                if state.exists() && SavedState::load(&state).is_err() {
                    bad_states += 1;
                }
                std::thread::sleep(Duration::from_secs(1));
            }
            (rss, bad_states)
        }
    });
    let out = child.wait_with_output().unwrap();
    let wall = started.elapsed().as_secs_f64();
    assert!(out.status.success());
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let (rss, bad_states) = sampler.join().unwrap();
    assert_eq!(
        bad_states, 0,
        "the state file was unreadable at some sample"
    );
    assert_eq!(summary["ticks"], ticks);
    let skipped = summary["ticks_skipped"].as_u64().unwrap();

    // Every file replays to what the live node decided in it.
    let mut files: Vec<_> = std::fs::read_dir(dir.join("rec"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    let topics = InputTopics::from(&Topics::default());
    let tick_ns = (500_000_000.0 / speed) as i64;
    // The node's inputs as `--speed` scales them.
    let mut cfg = NodeConfig::default();
    cfg.face_timeout_s /= speed;
    cfg.light_timeout_s /= speed;
    let inputs = cfg.inputs();
    let (mut live, mut replayed) = (Vec::new(), Vec::new());
    for f in &files {
        let bytes = std::fs::read(f).unwrap();
        for m in mcap::MessageStream::new(&bytes).unwrap() {
            let m = m.unwrap();
            if m.channel.topic == "/mini/decision/state" {
                let s: msg::DecisionState = cdr::decode(&m.data).unwrap();
                live.push((s.tick, s.action));
            }
        }
        let bag = read_inputs(f, &topics).unwrap();
        let opts = ReplayOptions {
            tick_ns,
            start_s: None,
            end_s: None,
        };
        replay(
            &bag,
            Model::default(),
            Box::new(OnnxPolicy::shipped().unwrap()),
            inputs.clone(),
            &opts,
            |_, t| {
                replayed.push((t.state.tick, t.state.action));
                Ok(())
            },
        )
        .unwrap();
    }
    assert_eq!(live.len() as u64, ticks, "every tick recorded");
    let differ: Vec<_> = live
        .iter()
        .zip(&replayed)
        .filter(|(a, b)| a != b)
        .take(5)
        .collect();
    let agree = live == replayed;
    if !agree {
        println!(
            "first differences (live, replayed): {differ:?}; lengths {} {}",
            live.len(),
            replayed.len()
        );
    }

    // Memory: the last third of the run against the node warmed up. RSS
    // rises by some 4 MB over the first minute (measured with and without
    // --record: DDS discovery, the allocator's arenas, the recorder's first
    // chunks) and is flat after, so the baseline is taken at a minute (a
    // third of a shorter run).
    let warm = (wall / 3.0).min(60.0);
    let settle = rss
        .iter()
        .find(|(t, _)| *t >= warm)
        .or(rss.last())
        .unwrap()
        .1;
    let tail: Vec<u64> = rss[rss.len() * 2 / 3..].iter().map(|r| r.1).collect();
    let (max, last) = (*tail.iter().max().unwrap(), *tail.last().unwrap());
    println!(
        "soak: {hours:.2} simulated h ({ticks} ticks at {speed}x) in {wall:.0} s wall; \
         ticks skipped {skipped}; RSS {:.1} MB after {warm:.0} s, {:.1} MB at the end, \
         {:.1} MB at most in the last third ({} samples); {} recordings, \
         replay equals the live decisions: {agree}",
        settle as f64 / 1024.0,
        last as f64 / 1024.0,
        max as f64 / 1024.0,
        rss.len(),
        files.len()
    );
    assert!(
        agree,
        "replay of the recordings decides as the live node did"
    );
    assert!(
        max <= settle + 4 * 1024,
        "RSS grew from {settle} kB to {max} kB"
    );
    std::fs::remove_dir_all(dir).ok();
}

/// A disk that stalls does not stall the decisions: the state file's
/// temporary file is a FIFO, so the first save blocks in `open` until this
/// test reads it, 8 s later. The ticks must go on meanwhile (when saves ran
/// on the tick, this run skipped hundreds of them), and once the disk comes
/// back the last tick's state is written before the node exits.
#[test]
#[ignore = "slow: the node against a stalled disk for seconds (CI runs it)"]
fn a_stalled_state_file_write_does_not_hold_up_the_ticks() {
    let dir = std::env::temp_dir().join(format!("mini-stall-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let state = dir.join("state.json");
    let fifo = dir.join("state.json.tmp");
    let made = Command::new("mkfifo").arg(&fifo).status().unwrap();
    assert!(made.success(), "mkfifo");
    // 200 ticks of 25 ms: 5 s of deciding, a save every 4 ticks.
    let child = Command::new(env!("CARGO_BIN_EXE_mini-decision"))
        .args([
            "node",
            "--simulated-robot",
            "--speed",
            "20",
            "--ticks",
            "200",
        ])
        .args(["--ros-args", "-p", "save_every_ticks:=4", "-p"])
        .arg(format!("state_file:={}", state.display()))
        .env("ROS_DOMAIN_ID", crate::domains::STALLED_DISK.to_string())
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_secs(8));
    // The disk comes back: reading the FIFO lets the blocked save finish.
    let drained = std::fs::read(&fifo).unwrap();
    assert!(!drained.is_empty(), "the blocked save wrote its state");
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success());
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(summary["ticks"], 200);
    let skipped = summary["ticks_skipped"].as_u64().unwrap();
    assert!(
        skipped < 20,
        "{skipped} ticks skipped while a save was blocked"
    );
    let saved = SavedState::load(&state).unwrap();
    assert_eq!(saved.tick, 200, "the last tick's state is on disk");
    std::fs::remove_dir_all(dir).ok();
}
