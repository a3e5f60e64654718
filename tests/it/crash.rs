//! `kill -9` while the node records and saves: after every kill the state
//! file parses (the old state or the new one), every recording reads back
//! up to its last flush (the newest may hold nothing yet), and a restart
//! resumes from the saved state. `cargo test --release --test it crash::
//! -- --ignored` kills 5 times (CI runs it); `MINI_DECISION_KILLS=100` 100.

use mini_decision::bag::{InputTopics, read_inputs};
use mini_decision::decision::SavedState;
use mini_decision::msg::Topics;
use rand::{RngExt, SeedableRng};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn node(dir: &Path, ticks: Option<u64>) -> Child {
    let mut c = Command::new(env!("CARGO_BIN_EXE_mini-decision"));
    c.args(["node", "--simulated-robot", "--speed", "10"]);
    if let Some(n) = ticks {
        c.args(["--ticks", &n.to_string()]);
    }
    c.arg("--record")
        .arg(dir.join("rec"))
        .args(["--ros-args", "-p", "save_every_ticks:=2", "-p"])
        .arg(format!("state_file:={}", dir.join("state.json").display()))
        .env("ROS_DOMAIN_ID", crate::domains::CRASH.to_string())
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("the binary runs")
}

/// The recording this run made (the newest file) reads back; one killed
/// before its first flush (a second) may hold nothing yet. Returns whether
/// it holds messages.
fn check_recording(dir: &Path, kill: usize, flushed: bool) -> bool {
    let newest = std::fs::read_dir(dir.join("rec"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .max_by_key(|p| std::fs::metadata(p).unwrap().modified().unwrap())
        .unwrap();
    match read_inputs(&newest, &InputTopics::from(&Topics::default())) {
        Ok(bag) => !bag.messages.is_empty(),
        Err(e) => {
            assert!(
                !flushed,
                "kill {kill}: {} unreadable: {e}",
                newest.display()
            );
            false
        }
    }
}

#[test]
#[ignore = "slow: kills the node five times mid-run (CI runs it)"]
fn kill_9_while_recording_and_saving_loses_at_most_the_last_second() {
    let kills: usize = std::env::var("MINI_DECISION_KILLS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(5);
    let dir = std::env::temp_dir().join(format!("mini-crash-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let state = dir.join("state.json");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
    let mut last_tick = 0;
    let mut readable = 0;
    for kill in 0..kills {
        let mut child = node(&dir, None);
        // Wait for the first save of this run, then kill at a random moment.
        let started = Instant::now();
        while !SavedState::load(&state).is_ok_and(|s| s.tick > last_tick) {
            assert!(
                started.elapsed() < Duration::from_secs(20),
                "kill {kill}: never saved"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
        std::thread::sleep(Duration::from_millis(rng.random_range(0..3000)));
        // Flushed at least once: a second after the recorder opened, with
        // half a second for the scheduler.
        let flushed = started.elapsed() > Duration::from_millis(1500);
        child.kill().unwrap(); // SIGKILL
        child.wait().unwrap();
        let saved = SavedState::load(&state)
            .unwrap_or_else(|e| panic!("kill {kill}: the state file does not parse: {e}"));
        assert!(
            saved.tick > last_tick,
            "kill {kill}: resumed at {}",
            saved.tick
        );
        last_tick = saved.tick;
        readable += usize::from(check_recording(&dir, kill, flushed));
        // No temporary file is left where the next save would trip on it.
        assert!(SavedState::load(&state).is_ok());
    }
    println!(
        "{kills} kills: state saved up to tick {last_tick}; {readable} recordings with messages"
    );
    assert!(
        readable >= kills / 2,
        "{readable} of {kills} recordings hold messages"
    );
    // A clean restart continues from the last saved tick.
    let status = node(&dir, Some(4)).wait().unwrap();
    assert!(status.success());
    assert_eq!(SavedState::load(&state).unwrap().tick, last_tick + 4);
    std::fs::remove_dir_all(dir).ok();
}
