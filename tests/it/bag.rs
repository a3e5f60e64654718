//! MCAP bags: synthetic sessions, deterministic replay, bad files.

use mini_decision::bag::replay::{ReplayOptions, replay};
use mini_decision::bag::{BagWriter, InputTopics, read_inputs, synth};
use mini_decision::decision::InputConfig;
use mini_decision::model::{Model, ModelConfig};
use mini_decision::msg::Topics;
use mini_decision::policy::Policy;
use mini_decision::policy::onnx::OnnxPolicy;
use mini_decision::world::SimConfig;
use std::path::{Path, PathBuf};

fn temp(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("mini-bag-{}-{name}", std::process::id()))
}

fn model() -> Model {
    Model::new(ModelConfig::default())
}

fn topics() -> InputTopics {
    InputTopics::from(&Topics::default())
}

fn policy() -> Box<dyn Policy> {
    Box::new(OnnxPolicy::shipped().unwrap())
}

fn session(path: &Path, minutes: f64, seed: u64) -> Vec<u8> {
    let m = model();
    let sim =
        SimConfig::from_yaml(mini_decision::world::sim::DEFAULT_SIM_YAML, "sim.yaml", &m).unwrap();
    let mut w = BagWriter::create(path).unwrap();
    let s = synth::synth(
        &mut w,
        &topics(),
        &m,
        sim,
        policy(),
        InputConfig::default(),
        minutes,
        seed,
    )
    .unwrap();
    w.finish().unwrap();
    s.decisions
}

fn replayed(path: &Path) -> (Vec<u8>, mini_decision::bag::replay::ReplaySummary) {
    let (ticks, s) = replay_ticks(&read_inputs(path, &topics()).unwrap());
    (ticks.into_iter().map(|(_, a)| a).collect(), s)
}

/// Each tick's time and action, replayed with the shipped policy at 2 Hz.
fn replay_ticks(
    bag: &mini_decision::bag::BagInputs,
) -> (Vec<(i64, u8)>, mini_decision::bag::replay::ReplaySummary) {
    let mut ticks = Vec::new();
    let opts = ReplayOptions {
        tick_ns: 500_000_000,
        start_s: None,
        end_s: None,
    };
    let s = replay(
        bag,
        model(),
        policy(),
        InputConfig::default(),
        &opts,
        |t, out| {
            ticks.push((t, out.state.action));
            Ok(())
        },
    )
    .unwrap();
    (ticks, s)
}

#[test]
fn replaying_a_synthetic_session_reproduces_the_robots_decisions() {
    let path = temp("synth.mcap");
    let decided = session(&path, 3.0, 5);
    assert_eq!(decided.len(), 360);
    let (actions, summary) = replayed(&path);
    assert_eq!(summary.ticks, 360);
    assert_eq!(
        actions, decided,
        "replay must decide what the robot decided"
    );
    assert!(summary.actions.len() >= 4, "{:?}", summary.actions);
    assert_eq!(summary.undecodable + summary.inputs_rejected, 0);
    // The same seed writes the same bytes.
    let again = temp("synth2.mcap");
    session(&again, 3.0, 5);
    assert_eq!(
        std::fs::read(&path).unwrap(),
        std::fs::read(&again).unwrap()
    );
    std::fs::remove_file(path).ok();
    std::fs::remove_file(again).ok();
}

#[test]
fn a_truncated_bag_replays_up_to_the_break() {
    let path = temp("full.mcap");
    session(&path, 4.0, 1);
    let bytes = std::fs::read(&path).unwrap();
    let cut = temp("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 6 / 10]).unwrap();
    let bag = read_inputs(&cut, &topics()).unwrap();
    assert!(bag.truncated.is_some(), "the break is reported");
    let full = read_inputs(&path, &topics()).unwrap();
    assert!(full.truncated.is_none());
    assert!(!bag.messages.is_empty() && bag.messages.len() < full.messages.len());
    assert_eq!(bag.messages[..], full.messages[..bag.messages.len()]);
    std::fs::remove_file(path).ok();
    std::fs::remove_file(cut).ok();
}

#[test]
fn bad_files_are_refused_with_their_name_and_problem() {
    let garbage = temp("garbage.mcap");
    std::fs::write(&garbage, b"this is not an mcap file at all").unwrap();
    let e = read_inputs(&garbage, &topics()).unwrap_err().to_string();
    assert!(e.contains("garbage.mcap"), "{e}");
    let empty = temp("empty.mcap");
    std::fs::write(&empty, b"").unwrap();
    assert!(read_inputs(&empty, &topics()).is_err());
    let e = read_inputs(&temp("missing.mcap"), &topics())
        .unwrap_err()
        .to_string();
    assert!(e.contains("missing.mcap"), "{e}");

    // A bag whose faces topic carries another type.
    let wrong = temp("wrong.mcap");
    let mut w = BagWriter::create(&wrong).unwrap();
    w.channel(
        "/mini/faces",
        "sensor_msgs/msg/Illuminance",
        &mini_decision::bag::offered_qos(false, false),
    )
    .unwrap();
    w.write(
        "/mini/faces",
        1,
        1,
        &mini_decision::msg::Illuminance::default(),
    )
    .unwrap();
    w.finish().unwrap();
    let e = read_inputs(&wrong, &topics()).unwrap_err().to_string();
    assert!(
        e.contains("/mini/faces") && e.contains("Illuminance"),
        "{e}"
    );

    // A bag without the input topics.
    let other = temp("other.mcap");
    let mut w = BagWriter::create(&other).unwrap();
    w.channel(
        "/elsewhere",
        "sensor_msgs/msg/Illuminance",
        &mini_decision::bag::offered_qos(false, false),
    )
    .unwrap();
    w.write(
        "/elsewhere",
        1,
        1,
        &mini_decision::msg::Illuminance::default(),
    )
    .unwrap();
    w.finish().unwrap();
    let e = read_inputs(&other, &topics()).unwrap_err().to_string();
    assert!(e.contains("none of the input topics"), "{e}");
    for p in [garbage, empty, wrong, other] {
        std::fs::remove_file(p).ok();
    }
}

/// The shipped policy's decisions on the fixture session. Regenerate with
/// `MINI_BLESS=1 cargo test --release --test it bag::golden` after an intended change.
#[test]
fn golden_decisions_of_the_shipped_policy_on_the_fixture() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data");
    let (actions, summary) = replayed(&dir.join("session-2min-seed3.mcap"));
    assert_eq!(summary.policy_id, "f94393cb37d6");
    let csv: String = std::iter::once("tick,action\n".to_string())
        .chain(actions.iter().enumerate().map(|(k, a)| {
            let name = mini_decision::decision::action_of_code(*a).unwrap().name();
            format!("{},{name}\n", k + 1)
        }))
        .collect();
    let golden = dir.join("session-2min-seed3.decisions.csv");
    if std::env::var_os("MINI_BLESS").is_some() {
        std::fs::write(&golden, &csv).unwrap();
    }
    let want = std::fs::read_to_string(&golden).unwrap();
    if let Some((k, (a, b))) = want
        .lines()
        .zip(csv.lines())
        .enumerate()
        .find(|(_, (a, b))| a != b)
    {
        panic!("line {}: expected `{a}`, replay decided `{b}`", k + 1);
    }
    assert_eq!(want.lines().count(), csv.lines().count());
}

#[test]
fn the_recorder_rotates_and_every_file_is_a_complete_bag() {
    use mini_decision::bag::recorder::{Recorder, RecorderConfig};
    use mini_decision::msg;
    let dir = temp("rec");
    let lp = mini_decision::decision::DecisionLoop::new(
        Model::new(ModelConfig::default()),
        Box::new(OnnxPolicy::shipped().unwrap()),
        InputConfig::default(),
        None,
    );
    let mut state = lp.snapshot("hash");
    let mut r = Recorder::new(
        RecorderConfig {
            dir: dir.clone(),
            max_bytes: 1, // every message starts a new file
            max_age: std::time::Duration::from_secs(3600),
        },
        Topics::default(),
        &state,
    )
    .unwrap();
    for k in 0..3i64 {
        if k > 0 {
            // A "tick": files rotate here, and the next starts from its state.
            state.tick = 10 * k as u64;
            r.set_state(state.clone()).unwrap();
        }
        let m = msg::Illuminance {
            header: msg::Header::at(k, "lux"),
            illuminance: 100.0 * k as f64,
            variance: 0.0,
        };
        r.write("/mini/light", k + 1, k + 1, &m).unwrap();
    }
    let files = r.finish().unwrap();
    assert_eq!(files.len(), 3);
    for (k, f) in files.iter().enumerate() {
        let bag = read_inputs(f, &topics()).unwrap();
        assert!(bag.truncated.is_none(), "{} is complete", f.display());
        assert_eq!(bag.messages.len(), 1);
        assert_eq!(bag.messages[0].log_ns, k as i64 + 1);
        let start = bag.start_state.expect("each file starts with its state");
        assert_eq!(start.tick, 10 * k as u64, "{}", f.display());
    }
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn the_background_writer_writes_the_same_file_and_reports_its_errors() {
    use mini_decision::bag::background::BackgroundWriter;
    use mini_decision::msg::ActionCommand;
    let t = Topics::default();
    let commands: Vec<ActionCommand> = (0..5000u32)
        .map(|k| ActionCommand {
            action: (k % 10) as u8,
            action_name: format!("action {k}"),
            ..Default::default()
        })
        .collect();
    let write = |path: &Path, background: bool| {
        let mut w = BagWriter::create(path).unwrap();
        w.declare_outputs(&t.action, &t.state).unwrap();
        if background {
            let mut b = BackgroundWriter::spawn(w);
            for (k, c) in commands.iter().enumerate() {
                b.write(&t.action, k as i64 * 1000, k as i64 * 1000, c)
                    .unwrap();
            }
            let e = b.write("/undeclared", 0, 0, &commands[0]).unwrap_err();
            assert!(
                e.to_string().contains("topic /undeclared was not declared"),
                "{e}"
            );
            b.finish().unwrap();
        } else {
            for (k, c) in commands.iter().enumerate() {
                w.write(&t.action, k as i64 * 1000, k as i64 * 1000, c)
                    .unwrap();
            }
            w.finish().unwrap();
        }
        std::fs::read(path).unwrap()
    };
    let (direct, threaded) = (temp("direct.mcap"), temp("threaded.mcap"));
    let a = write(&direct, false);
    let b = write(&threaded, true);
    assert!(a.len() > 10_000);
    assert!(a == b, "the threaded writer's file differs");

    // A disk that fills up half way: the error comes back at a later write
    // or at the end, never silently.
    struct FullAfter {
        inner: std::io::Cursor<Vec<u8>>,
        room: usize,
    }
    impl std::io::Write for FullAfter {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            if self.inner.get_ref().len() + buf.len() > self.room {
                return Err(std::io::Error::other("no space left on device"));
            }
            self.inner.write(buf)
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }
    impl std::io::Seek for FullAfter {
        fn seek(&mut self, pos: std::io::SeekFrom) -> std::io::Result<u64> {
            self.inner.seek(pos)
        }
    }
    let disk = FullAfter {
        inner: std::io::Cursor::new(Vec::new()),
        room: a.len() / 2,
    };
    let mut w = BagWriter::new(disk, Path::new("full.mcap")).unwrap();
    w.declare_outputs(&t.action, &t.state).unwrap();
    let mut b = BackgroundWriter::spawn(w);
    let mut failed = None;
    for (k, c) in commands.iter().enumerate() {
        if let Err(e) = b.write(&t.action, k as i64, k as i64, c) {
            failed = Some(e);
            break;
        }
    }
    let e = failed.unwrap_or_else(|| b.finish().unwrap_err());
    assert!(e.to_string().contains("full.mcap"), "{e}");
    std::fs::remove_file(direct).ok();
    std::fs::remove_file(threaded).ok();
}

/// A receive time years away (a corrupt bag) is jumped over, not ticked
/// through: replay of a bag of inputs ends, with the silence counted.
#[test]
fn a_far_off_receive_time_is_jumped_over_not_ticked_through() {
    use mini_decision::bag::{BagInput, BagInputs};
    use mini_decision::decision::Input;
    use mini_decision::msg;
    let light = |log_ns: i64| BagInput {
        log_ns,
        input: Some(Input::Light(msg::Illuminance {
            header: msg::Header::at(log_ns, "light"),
            illuminance: 300.0,
            variance: 0.0,
        })),
    };
    let second = 1_000_000_000;
    for far in [3_600 * second * 2, 86_400 * second * 365 * 30, i64::MAX] {
        let bag = BagInputs {
            messages: vec![light(0), light(second), light(far)],
            ..BagInputs::default()
        };
        let (ticks, s) = replay_ticks(&bag);
        let times: Vec<i64> = ticks.iter().map(|(t, _)| *t).collect();
        assert_eq!(s.silences_skipped, 1, "{far}");
        // (The very last slot before i64::MAX ns is before that message.)
        assert_eq!(s.messages, if far == i64::MAX { 2 } else { 3 }, "{far}");
        // Two ticks per second up to the silence, then the slot of the last message.
        assert_eq!(times[..3], [0, 500_000_000, 1_000_000_000], "{far}");
        assert!(times.len() <= 5, "{far}: {} ticks", times.len());
        assert!(*times.last().unwrap() <= far && far - times.last().unwrap() < 500_000_000);
    }
}

/// Two files from a byte-flipping trial that made the mcap crate's reader
/// abort (a 7.5e17-byte allocation) or panic (capacity overflow): now an
/// error that says why, or a replay up to the break.
#[test]
fn files_that_crashed_the_reader_are_errors_or_truncations() {
    let err = read_inputs(
        Path::new("tests/data/corrupt-record-length.mcap"),
        &topics(),
    )
    .map(|b| b.truncated)
    .unwrap_err()
    .to_string();
    assert!(err.contains("exceeds limit"), "{err}");
    let cut = read_inputs(
        Path::new("tests/data/corrupt-chunk-capacity.mcap"),
        &topics(),
    )
    .map(|b| b.truncated)
    .unwrap();
    assert!(cut.unwrap().contains("exceeds limit"));
}

/// A chunk that claims an absurd uncompressed size (a few changed bytes) is
/// refused as such; it once made the mcap crate abort on a 7.5e17-byte
/// allocation.
#[test]
fn an_absurd_chunk_size_is_an_error_not_an_abort() {
    let fixture = std::fs::read("tests/data/session-2min-seed3.mcap").unwrap();
    let path = temp("absurd-chunk.mcap");
    for claim in [751_660_686_532_239_739u64, u64::MAX - 7] {
        let mut bytes = fixture.clone();
        // Records after the 8-byte magic: opcode, u64 length, body; a chunk
        // (opcode 6) starts with its start and end times, then its
        // uncompressed size.
        let mut at = 8;
        while bytes[at] != 6 {
            at += 9 + u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
        }
        let size = at + 9 + 16;
        bytes[size..size + 8].copy_from_slice(&claim.to_le_bytes());
        std::fs::write(&path, &bytes).unwrap();
        // Refused, or read up to the chunk and reported as cut there.
        match read_inputs(&path, &topics()).map(|b| b.truncated) {
            Err(e) => assert!(e.to_string().contains("exceeds limit"), "{claim}: {e}"),
            Ok(truncated) => assert!(truncated.is_some(), "{claim}: read as whole"),
        }
    }
    std::fs::remove_file(path).ok();
}

/// The bag's `rosbag2` metadata names the distribution this build speaks.
#[test]
fn bags_record_the_distribution_of_the_build() {
    let path = temp("distro.mcap");
    session(&path, 0.1, 1);
    let bytes = std::fs::read(&path).unwrap();
    let at = bytes
        .windows(10)
        .position(|w| w == b"ROS_DISTRO")
        .expect("ROS_DISTRO metadata");
    let want = if cfg!(feature = "humble") {
        "humble"
    } else {
        "jazzy"
    };
    assert_eq!(mini_decision::bag::ROS_DISTRO, want);
    let after = &bytes[at + 10..(at + 40).min(bytes.len())];
    assert!(
        after.windows(want.len()).any(|w| w == want.as_bytes()),
        "{:?}",
        String::from_utf8_lossy(after)
    );
    std::fs::remove_file(path).ok();
}
