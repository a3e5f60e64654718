//! The black box: a recording of the live node replays to its decisions.

use super::*;

/// The black box: a recording of the live node replays to the same
/// decisions, tick for tick — here a node that restored a saved state, far
/// from a fresh start, so replay must start from it too, and whose
/// recording rotates every second, so that each file must replay on its
/// own from the state (inputs' memory included) it starts with.
#[test]
fn a_recording_replays_to_the_live_nodes_decisions() {
    use mini_decision::bag::replay::{ReplayOptions, replay};
    use mini_decision::bag::{InputTopics, read_inputs};
    use mini_decision::decision::{DecisionLoop, InputConfig};
    use mini_decision::msg::cdr;
    let dir = temp_dir("record");
    let rec = dir.join("rec");
    let model = || mini_decision::model::Model::new(mini_decision::model::ModelConfig::default());
    let mut saved = DecisionLoop::new(
        model(),
        Box::new(OnnxPolicy::shipped().unwrap()),
        InputConfig::default(),
        None,
    )
    .snapshot(model().config_sha256());
    saved.tick = 500;
    saved.values = [20.0, 80.0, 35.0, 60.0, 90.0, 15.0, 70.0];
    saved.save(&dir.join("state.json")).unwrap();
    let mut opts = options(config(&dir), domains::RECORDING_REPLAYS, None);
    opts.record = Some(mini_decision::bag::recorder::RecorderConfig {
        dir: rec.clone(),
        max_bytes: 64 << 20,
        max_age: Duration::from_secs(1),
    });
    let summary = beside_node(opts, |mut t| async move {
        let faces = writer::<msg::Detection2DArray>(&mut t, "/mini/faces", FACES_TYPE);
        let light = writer::<msg::Illuminance>(&mut t, "/mini/light", LIGHT_TYPE);
        let spinner = t.spinner().unwrap();
        tokio::spawn(spinner.spin());
        // Four seconds of a user coming and going.
        for k in 0..80u32 {
            let score = if (k / 20) % 2 == 0 { 0.95 } else { 0.1 };
            let _ = faces.publish(face_msg(score));
            // The light only in the first half second: later files
            // know it only from the memory they start with.
            if k < 10 {
                let _ = light.publish(msg::Illuminance {
                    header: msg::Header::at(wall_ns(), "light"),
                    illuminance: 400.0,
                    variance: 0.0,
                });
            }
            sleep(Duration::from_millis(50)).await;
        }
    });
    assert!(summary.ticks >= 20);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&rec)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    // mini_decision_<ms>_<part>.mcap: name order is recording order.
    files.sort();
    assert!(files.len() >= 3, "rotated every second: {files:?}");
    let topics = InputTopics::from(&NodeConfig::default().topics);
    let model = model();
    let opts = ReplayOptions {
        tick_ns: 100_000_000,
        start_s: None,
        end_s: None,
    };
    let (mut live, mut replayed) = (Vec::new(), Vec::new());
    let mut inputs = 0;
    for (k, f) in files.iter().enumerate() {
        // What the live node decided, as it recorded it in this file.
        let bytes = std::fs::read(f).unwrap();
        let mut here = Vec::new();
        for m in mcap::MessageStream::new(&bytes).unwrap() {
            let m = m.unwrap();
            if m.channel.topic == "/mini/decision/state" {
                let s: msg::DecisionState = cdr::decode(&m.data).unwrap();
                here.push((s.tick, s.action, s.user, s.light, s.light_stale));
            }
        }
        let Ok(bag) = read_inputs(f, &topics) else {
            // The last file may have closed before any input reached it.
            assert_eq!(k, files.len() - 1, "{} has no inputs", f.display());
            continue;
        };
        inputs += bag.messages.len();
        let start = bag
            .start_state
            .as_ref()
            .expect("each file starts with its state");
        if k == 0 {
            assert_eq!(start.tick, 500, "the node continued from the saved state");
        }
        let Some(first) = here.first() else {
            // Stopped between the rotation and the next tick: inputs only,
            // which replay would tick on the period's grid instead.
            assert_eq!(k, files.len() - 1, "{} has no ticks", f.display());
            continue;
        };
        if k > 0 {
            // A file starts at a tick boundary: its first tick follows its state's.
            assert_eq!(first.0, start.tick + 1, "{}", f.display());
        }
        replay(
            &bag,
            model.clone(),
            Box::new(OnnxPolicy::shipped().unwrap()),
            InputConfig::default(),
            &opts,
            |_, t| {
                replayed.push((
                    t.state.tick,
                    t.state.action,
                    t.state.user,
                    t.state.light,
                    t.state.light_stale,
                ));
                Ok(())
            },
        )
        .unwrap();
        live.extend(here);
    }
    assert!(live.len() >= 20);
    assert_eq!(live[0].0, 501, "the node continued from the saved state");
    assert!(inputs >= 80, "inputs recorded: {inputs}");
    assert_eq!(
        replayed, live,
        "replay of the recording, file by file, decides as the live node did"
    );
    assert!(live.iter().any(|l| l.2 > 0.0), "the faces reached the node");
    std::fs::remove_dir_all(&dir).ok();
}
