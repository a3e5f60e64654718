//! Sensors in, commands and states out: the topics, their QoS, late joiners, floods and remapped names.

use super::*;

#[test]
fn sensors_in_commands_and_states_out_and_a_late_joiner_gets_the_action() {
    let dir = temp_dir("io");
    let summary = beside_node(
        options(config(&dir), domains::SENSORS_AND_COMMANDS, None),
        |mut t| async move {
            let faces = writer::<msg::Detection2DArray>(&mut t, "/mini/faces", FACES_TYPE);
            let light = writer::<msg::Illuminance>(&mut t, "/mini/light", LIGHT_TYPE);
            let states = reader::<msg::DecisionState>(&mut t, "/mini/decision/state", STATE_TYPE);
            let diagnostics =
                reader::<msg::DiagnosticArray>(&mut t, "/diagnostics", DIAGNOSTICS_TYPE);
            let spinner = t.spinner().unwrap();
            tokio::spawn(spinner.spin());
            let mut states = std::pin::pin!(states.async_stream());
            let mut last: Option<msg::DecisionState> = None;
            let mut ticks = Vec::new();
            let deadline = tokio::time::Instant::now() + Duration::from_secs(20);
            while tokio::time::Instant::now() < deadline {
                let _ = faces.publish(face_msg(0.95));
                let _ = light.publish(msg::Illuminance {
                    header: msg::Header::at(wall_ns(), "light"),
                    illuminance: 400.0,
                    variance: 0.0,
                });
                if let Ok(Some(Ok((s, _)))) =
                    timeout(Duration::from_millis(50), states.next()).await
                {
                    ticks.push(s.tick);
                    let done = s.user > 20.0 && s.light == 80.0;
                    last = Some(s);
                    if done {
                        break;
                    }
                }
            }
            let last = last.expect("the node published its state");
            assert!(
                last.user > 20.0,
                "faces drove the user intensity: {}",
                last.user
            );
            assert_eq!(last.light, 80.0, "400 lux of 500 full scale");
            assert!(!last.face_stale && !last.light_stale);
            assert!(
                ticks.windows(2).all(|w| w[0] < w[1]),
                "ticks increase: {ticks:?}"
            );

            // Diagnostics the ROS way, with the loop's health figures.
            let (d, _) = timeout(Duration::from_secs(5), diagnostics.async_take())
                .await
                .expect("diagnostics are published")
                .unwrap();
            let status = &d.status[0];
            assert!(status.name.contains("mini_decision"));
            for key in [
                "tick_latency_p50_us",
                "tick_latency_p99_us",
                "policy_faults",
                "ticks_skipped",
                "active_policy",
                "face_stale",
            ] {
                assert!(
                    status.values.iter().any(|kv| kv.key == key),
                    "missing {key}"
                );
            }
            // Behaviour over time, as figures a person can read.
            for key in [
                "behaviour_running_s",
                "changes_per_minute",
                "behaviour_mean_s",
                "behaviour_median_s",
                "one_tick_behaviours",
            ] {
                let v = status.values.iter().find(|kv| kv.key == key);
                let v: f64 = v
                    .unwrap_or_else(|| panic!("missing {key}"))
                    .value
                    .parse()
                    .unwrap();
                assert!(v.is_finite() && v >= 0.0, "{key} = {v}");
            }

            // A behaviour layer that starts now still gets the current command.
            let late = latched_reader(&mut t, "/mini/decision/action");
            let (cmd, _) = timeout(Duration::from_secs(10), late.async_take())
                .await
                .expect("a late joiner receives the latched command")
                .unwrap();
            assert_eq!(
                cmd.action_name,
                mini_decision::decision::action_of_code(cmd.action)
                    .unwrap()
                    .name()
            );
            assert_eq!(cmd.action_values.len(), 10);
        },
    );
    assert!(summary.ticks > 0 && summary.commands > 0);
    assert_eq!(summary.policy_faults, 0);
    std::fs::remove_dir_all(&dir).ok();
}

/// A sensor flood: thousands of face messages at once. The reader keeps
/// the newest few (sensor-data QoS), the node counts the rest as missed on
/// /diagnostics, and the tick goes on.
#[test]
fn a_sensor_flood_is_counted_and_the_tick_goes_on() {
    let dir = temp_dir("flood");
    let mut cfg = config(&dir);
    cfg.diagnostics_period_s = 0.1;
    let summary = beside_node(
        options(cfg, domains::SENSOR_FLOOD, None),
        |mut t| async move {
            let faces = writer::<msg::Detection2DArray>(&mut t, "/mini/faces", FACES_TYPE);
            let states = reader::<msg::DecisionState>(&mut t, "/mini/decision/state", STATE_TYPE);
            let diagnostics =
                reader::<msg::DiagnosticArray>(&mut t, "/diagnostics", DIAGNOSTICS_TYPE);
            let spinner = t.spinner().unwrap();
            tokio::spawn(spinner.spin());
            let mut states = std::pin::pin!(states.async_stream());
            let mut diagnostics = std::pin::pin!(diagnostics.async_stream());
            // Until the node takes our faces: the writer is matched.
            let deadline = tokio::time::Instant::now() + Duration::from_secs(20);
            loop {
                assert!(tokio::time::Instant::now() < deadline, "faces never taken");
                let _ = faces.publish(face_msg(0.95));
                if let Ok(Some(Ok((s, _)))) =
                    timeout(Duration::from_millis(50), states.next()).await
                    && s.user > 0.0
                {
                    break;
                }
            }
            // The flood, written without yielding: the node's loop (on this
            // thread) takes nothing meanwhile.
            const FLOOD: u64 = 5000;
            for _ in 0..FLOOD {
                let _ = faces.publish(face_msg(0.95));
            }
            let flooded = wall_ns();
            let missed = timeout(Duration::from_secs(10), async {
                loop {
                    let (d, _) = diagnostics.next().await.unwrap().unwrap();
                    let value = |k: &str| {
                        d.status[0]
                            .values
                            .iter()
                            .find(|kv| kv.key == k)
                            .map(|kv| kv.value.parse::<u64>().unwrap())
                    };
                    let missed = value("missed_faces").expect("missed_faces reported");
                    if d.header.stamp.as_nanos() > flooded && missed > 0 {
                        return missed;
                    }
                }
            })
            .await
            .expect("the flood is reported");
            println!("flood: {missed} of {FLOOD} face messages missed");
            assert!(
                (FLOOD / 2..FLOOD).contains(&missed),
                "{missed} of {FLOOD} missed"
            );
            // The tick went on: three more ticks, in order, after the flood.
            let mut after = vec![next_state_after(&mut states, flooded).await.tick];
            for _ in 0..2 {
                after.push(next_state_after(&mut states, 0).await.tick);
            }
            assert!(after.windows(2).all(|w| w[0] < w[1]), "{after:?}");
        },
    );
    assert_eq!(summary.inputs_rejected, 0);
    std::fs::remove_dir_all(&dir).ok();
}

/// The `--ros-args` that `ros2 run` and `ros2 launch` pass, end to end: the
/// node renamed and namespaced, an input remapped to a driver's name.
#[test]
fn remapped_names_are_the_ones_on_the_graph() {
    let dir = temp_dir("remap");
    let mut opts = options(config(&dir), domains::REMAPPED_NAMES, None);
    let args: Vec<String> = [
        "-r",
        "__node:=brain",
        "-r",
        "__ns:=/robot1",
        "-r",
        "mini/faces:=/camera/faces",
        "-r",
        "mini/decision/state:=decision_state",
    ]
    .map(String::from)
    .to_vec();
    opts.ros = RosArgs::parse(&args, NODE_NAME).unwrap();
    let summary = beside_node(opts, |mut t| async move {
        let faces = writer::<msg::Detection2DArray>(&mut t, "/camera/faces", FACES_TYPE);
        // A relative remap target lands in the node's namespace.
        let states = reader::<msg::DecisionState>(&mut t, "/robot1/decision_state", STATE_TYPE);
        let diagnostics = reader::<msg::DiagnosticArray>(&mut t, "/diagnostics", DIAGNOSTICS_TYPE);
        let getter = param_client(&mut t, "/robot1/brain", "get_parameters", "GetParameters");
        // The default names are relative: the namespace moves them.
        let commands = latched_reader(&mut t, "/robot1/mini/decision/action");
        let spinner = t.spinner().unwrap();
        tokio::spawn(spinner.spin());
        timeout(Duration::from_secs(20), commands.async_take())
            .await
            .expect("the commands under the namespace")
            .unwrap();
        let mut states = std::pin::pin!(states.async_stream());
        let deadline = tokio::time::Instant::now() + Duration::from_secs(20);
        loop {
            assert!(
                tokio::time::Instant::now() < deadline,
                "no state with our faces on /robot1/decision_state"
            );
            let _ = faces.publish(face_msg(0.95));
            if let Ok(Some(Ok((s, _)))) = timeout(Duration::from_millis(50), states.next()).await
                && s.user > 0.0
            {
                break;
            }
        }
        assert_eq!(
            get_param(&t, &getter, "tick_period_s").await,
            ParameterValue::Double(0.1),
            "the parameter services are /robot1/brain's"
        );
        let (d, _) = timeout(Duration::from_secs(5), diagnostics.async_take())
            .await
            .expect("diagnostics are published")
            .unwrap();
        assert_eq!(d.status[0].name, "brain: decision loop");
    });
    assert!(summary.ticks > 0);
    std::fs::remove_dir_all(&dir).ok();
}

/// A policy that always waits: one command, at the first tick.
fn always_wait() -> Vec<u8> {
    use mini_decision::policy::export::{Dense, Head, PolicyGraph};
    let mut b = vec![0.0f32; 10];
    b[mini_decision::model::Action::Wait.index()] = 1.0;
    PolicyGraph {
        mask: None,
        shift: vec![0.0; 11],
        scale: vec![1.0; 11],
        trunk: vec![Dense {
            inputs: 11,
            outputs: 4,
            w: vec![0.0; 44],
            b: vec![0.0; 4],
        }],
        head: Head::Plain(Dense {
            inputs: 4,
            outputs: 10,
            w: vec![0.0; 40],
            b,
        }),
        actions: 10,
        support: None,
    }
    .to_onnx(&[
        ("algorithm", "wait-test".into()),
        ("model_config_sha256", "test".into()),
    ])
}

/// The command a behaviour layer gets when it starts late is the one
/// decided before it subscribed (transient-local history), not the next.
#[test]
fn a_late_joiner_gets_the_command_decided_before_it_started() {
    let dir = temp_dir("latched");
    let models = dir.join("models");
    std::fs::create_dir_all(&models).unwrap();
    std::fs::write(models.join("wait.onnx"), always_wait()).unwrap();
    let mut cfg = config(&dir);
    cfg.policy_path = "wait.onnx".into();
    let summary = beside_node(
        options(cfg, domains::LATE_JOINER, None),
        |mut t| async move {
            let states = reader::<msg::DecisionState>(&mut t, "/mini/decision/state", STATE_TYPE);
            let spinner = t.spinner().unwrap();
            tokio::spawn(spinner.spin());
            let mut states = std::pin::pin!(states.async_stream());
            let tick = timeout(Duration::from_secs(20), async {
                loop {
                    let (s, _) = states.next().await.unwrap().unwrap();
                    if s.tick >= 10 {
                        return s.tick;
                    }
                }
            })
            .await
            .expect("the node ticks");
            let late = latched_reader(&mut t, "/mini/decision/action");
            let (cmd, _) = timeout(Duration::from_secs(10), late.async_take())
                .await
                .expect("a late joiner receives the latched command")
                .unwrap();
            assert_eq!(cmd.action_name, "wait");
            assert_eq!(cmd.tick, 1, "decided at the first tick, before tick {tick}");
        },
    );
    assert_eq!(summary.commands, 1, "wait, once");
    std::fs::remove_dir_all(&dir).ok();
}
