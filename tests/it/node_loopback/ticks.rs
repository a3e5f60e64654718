//! Time: late ticks skipped, simulated time from a peer's `/clock`, a clock that jumps back.

use super::*;

/// Ticks that fall behind are skipped and counted, never bunched: when the
/// loop is held up 3.5 periods after a tick, the missed slot runs once,
/// late, the two slots after it are skipped (and counted), and the next
/// tick waits for its own slot. On the wall clock, with periods long enough
/// (0.3 s) that a busy machine's scheduling does not move a tick into
/// another slot; no paused clock, whose tokio feature would rebuild the
/// crate for the tests.
#[test]
fn late_ticks_are_skipped_not_bunched() {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_time()
        .build()
        .unwrap();
    rt.block_on(async {
        // The node's own schedule (node::run ticks with it).
        let period = Duration::from_millis(300);
        let start = tokio::time::Instant::now();
        let mut ticker = Ticker::new(period);
        assert_eq!(ticker.tick().await, 0);
        assert_eq!(ticker.tick().await, 0);
        // The work of a tick takes 3.5 periods.
        std::thread::sleep(period * 7 / 2);
        assert_eq!(ticker.tick().await, 0, "the missed slot runs once, late");
        let ran_late_at = tokio::time::Instant::now();
        assert_eq!(ticker.tick().await, 2, "the slots passed are counted");
        assert!(
            tokio::time::Instant::now() - ran_late_at >= period / 4,
            "no burst: the next tick waited for its slot"
        );
        let at = tokio::time::Instant::now() - start;
        assert!(at >= period * 5 && at < period * 11 / 2, "{at:?}");
        assert_eq!(ticker.tick().await, 0);
    });
}

/// A peer's `/clock` (`rosgraph_msgs/Clock`), as `ros2 bag play --clock` or
/// a simulator publishes it.
fn clock_writer(t: &mut Node) -> ros2_client::Publisher<msg::Clock> {
    advertise::<msg::Clock>(t, &name("/clock"), msg::CLOCK_TYPE, sensor_qos()).unwrap()
}

fn clock_at(ns: i64) -> msg::Clock {
    msg::Clock {
        clock: msg::Time::from_nanos(ns),
    }
}

/// 2001-01-01, far from the wall clock: a stamp near it is simulated time.
const SIM_EPOCH: i64 = 978_307_200_000_000_000;

/// With `use_sim_time`, ticks follow a peer's `/clock` (every 0.1 s of ROS
/// time, stamped in it), inputs are received in it, a stopped clock ticks
/// nothing, and the recording replays to the live decisions.
#[test]
fn simulated_time_drives_the_ticks_and_replays_to_the_same_decisions() {
    use mini_decision::bag::replay::{ReplayOptions, replay};
    use mini_decision::bag::{InputTopics, read_inputs};
    use mini_decision::decision::InputConfig;
    let dir = temp_dir("simtime");
    let rec = dir.join("rec");
    let mut cfg = config(&dir);
    cfg.use_sim_time = true;
    let mut opts = options(cfg, domains::SIMULATED_TIME, None);
    opts.record = Some(mini_decision::bag::recorder::RecorderConfig {
        dir: rec.clone(),
        max_bytes: 64 << 20,
        max_age: Duration::from_secs(3600),
    });
    beside_node(opts, |mut t| async move {
        let clock = clock_writer(&mut t);
        let faces = writer::<msg::Detection2DArray>(&mut t, "/mini/faces", FACES_TYPE);
        let light = writer::<msg::Illuminance>(&mut t, "/mini/light", LIGHT_TYPE);
        let states = reader::<msg::DecisionState>(&mut t, "/mini/decision/state", STATE_TYPE);
        let spinner = t.spinner().unwrap();
        tokio::spawn(spinner.spin());
        let mut states = std::pin::pin!(states.async_stream());
        // Until the node hears the clock (discovery), then 4 s of ROS time
        // in 0.025 s steps, twice as fast as the wall clock.
        let mut now = SIM_EPOCH;
        let first = timeout(Duration::from_secs(20), async {
            loop {
                let _ = clock.publish(clock_at(now));
                if let Ok(Some(Ok((s, _)))) =
                    timeout(Duration::from_millis(50), states.next()).await
                {
                    return s;
                }
            }
        })
        .await
        .expect("the node ticks on /clock");
        assert_eq!(
            first.header.stamp.as_nanos(),
            SIM_EPOCH,
            "stamped in ROS time"
        );
        for k in 0..160i64 {
            now += 25_000_000;
            let score = if (k / 40) % 2 == 0 { 0.95 } else { 0.1 };
            let mut f = face_msg(score);
            f.header.stamp = msg::Time::from_nanos(now);
            let _ = faces.publish(f);
            if k % 8 == 0 {
                let _ = light.publish(msg::Illuminance {
                    header: msg::Header::at(now, "light"),
                    illuminance: 400.0,
                    variance: 0.0,
                });
            }
            let _ = clock.publish(clock_at(now));
            sleep(Duration::from_millis(12)).await;
        }
        while let Ok(Some(Ok(_))) = timeout(Duration::from_millis(500), states.next()).await {}
        // The clock stopped: no tick for a second of wall time.
        assert!(
            timeout(Duration::from_secs(1), states.next())
                .await
                .is_err(),
            "a stopped clock ticks nothing"
        );
    });
    let files: Vec<PathBuf> = std::fs::read_dir(&rec)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(files.len(), 1, "{files:?}");
    let bag = read_inputs(&files[0], &InputTopics::from(&NodeConfig::default().topics)).unwrap();
    let ticks = &bag.tick_times;
    assert!(
        ticks.len() >= 30,
        "{} ticks in 4 s of ROS time",
        ticks.len()
    );
    assert!(
        ticks
            .iter()
            .all(|t| (SIM_EPOCH..SIM_EPOCH + 5_000_000_000).contains(t))
    );
    assert!(
        ticks.windows(2).all(|w| (w[1] - w[0]) % 100_000_000 == 0),
        "ticks on the 0.1 s grid of ROS time: {ticks:?}"
    );
    assert!(
        bag.messages
            .iter()
            .all(|m| m.log_ns >= SIM_EPOCH && m.log_ns < SIM_EPOCH + 5_000_000_000)
    );
    let mut live = Vec::new();
    let bytes = std::fs::read(&files[0]).unwrap();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        if m.channel.topic == "/mini/decision/state" {
            let s: msg::DecisionState = msg::cdr::decode(&m.data).unwrap();
            live.push((s.tick, s.action, s.user, s.light));
        }
    }
    let mut replayed = Vec::new();
    let model = mini_decision::model::Model::new(mini_decision::model::ModelConfig::default());
    replay(
        &bag,
        model,
        Box::new(OnnxPolicy::shipped().unwrap()),
        InputConfig::default(),
        &ReplayOptions {
            tick_ns: 100_000_000,
            start_s: None,
            end_s: None,
        },
        |_, t| {
            replayed.push((t.state.tick, t.state.action, t.state.user, t.state.light));
            Ok(())
        },
    )
    .unwrap();
    assert_eq!(replayed, live, "replay decides as the node did on ROS time");
    assert!(live.iter().any(|l| l.2 > 0.0) && live.iter().any(|l| l.3 > 0.0));
    std::fs::remove_dir_all(&dir).ok();
}

/// A clock that jumps back (a bag played again from its start) restarts the
/// schedule from the new time, with a warning; ticks go on in it.
#[test]
fn a_simulated_clock_that_jumps_back_restarts_the_schedule() {
    let dir = temp_dir("simback");
    let mut cfg = config(&dir);
    cfg.use_sim_time = true;
    beside_node(
        options(cfg, domains::CLOCK_JUMPS_BACK, None),
        |mut t| async move {
            let clock = clock_writer(&mut t);
            let states = reader::<msg::DecisionState>(&mut t, "/mini/decision/state", STATE_TYPE);
            let rosout = rosout_reader(&mut t);
            let spinner = t.spinner().unwrap();
            tokio::spawn(spinner.spin());
            let mut states = std::pin::pin!(states.async_stream());
            let mut now = SIM_EPOCH + 3_600_000_000_000;
            // Ticking in the later hour...
            timeout(Duration::from_secs(20), async {
                loop {
                    now += 50_000_000;
                    let _ = clock.publish(clock_at(now));
                    if let Ok(Some(Ok((s, _)))) =
                        timeout(Duration::from_millis(30), states.next()).await
                        && s.tick >= 3
                    {
                        return;
                    }
                }
            })
            .await
            .expect("ticks on /clock");
            // ...then back to the epoch: ticks resume there.
            now = SIM_EPOCH;
            let back = timeout(Duration::from_secs(10), async {
                loop {
                    now += 50_000_000;
                    let _ = clock.publish(clock_at(now));
                    if let Ok(Some(Ok((s, _)))) =
                        timeout(Duration::from_millis(30), states.next()).await
                        && s.header.stamp.as_nanos() < SIM_EPOCH + 3_600_000_000_000
                    {
                        return s;
                    }
                }
            })
            .await
            .expect("ticks after the clock went back");
            assert!(back.header.stamp.as_nanos() >= SIM_EPOCH);
            let log = logged(&rosout, "/clock went back 3600").await;
            assert_eq!(log.level, ros2_client::log::Log::WARN);
        },
    );
    std::fs::remove_dir_all(&dir).ok();
}
