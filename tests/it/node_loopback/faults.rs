//! Faults from outside: a policy that emits NaN, undecodable and malformed samples, reordered and future stamps, a clock that steps back, a peer that vanishes, a peer of another distribution.

use super::*;

/// A policy that passes validation (finite on every probe state) but gives
/// NaN whenever a pending agenda event has priority 1 or 2 (no probe has):
/// a ReLU bump on `agenda_priority`, blown up to +inf and -inf advantages.
fn nan_on_moderate_priority() -> Vec<u8> {
    use mini_decision::policy::export::{Dense, Head, PolicyGraph};
    let mut w1 = vec![0.0f32; 11 * 4];
    for k in 0..4 {
        w1[10 * 4 + k] = 1.0; // every unit reads agenda_priority
    }
    let layer1 = Dense {
        inputs: 11,
        outputs: 4,
        w: w1,
        b: vec![-0.5, -1.0, -2.5, -3.0],
    };
    // bump = h1 - h2 - h3 + h4: 0 at priorities 0 and 3, 0.5 at 1 and 2.
    let bump = [1.0, -1.0, -1.0, 1.0];
    let mut w2 = vec![0.0f32; 4 * 2];
    for k in 0..4 {
        w2[k * 2] = bump[k] * 1e38;
        w2[k * 2 + 1] = bump[k] * 1e38;
    }
    let layer2 = Dense {
        inputs: 4,
        outputs: 2,
        w: w2,
        b: vec![0.0; 2],
    };
    // Dueling head: one advantage +inf and one -inf make their mean NaN,
    // and so every action value (written unfolded: folded, the head gives
    // +inf and -inf, not NaN).
    let mut w3 = vec![0.0f32; 2 * 10];
    w3[0] = 1e38;
    w3[1] = -1e38;
    PolicyGraph {
        mask: None,
        shift: vec![0.0; 11],
        scale: vec![1.0; 11],
        trunk: vec![layer1, layer2],
        head: Head::Dueling {
            value: Dense {
                inputs: 2,
                outputs: 1,
                w: vec![0.0; 2],
                b: vec![0.0],
            },
            advantage: Dense {
                inputs: 2,
                outputs: 10,
                w: w3,
                b: vec![0.0; 10],
            },
        },
        actions: 10,
        support: None,
    }
    .to_onnx_unfolded(&[
        ("algorithm", "nan-test".into()),
        ("model_config_sha256", "test".into()),
    ])
}

/// A message under Detection2DArray's type name that is not one: its
/// bytes end where the detections sequence should begin.
#[derive(serde::Serialize)]
struct NotFaces {
    frame: u8,
}

#[test]
fn a_policy_emitting_nan_falls_back_and_undecodable_messages_are_counted() {
    let dir = temp_dir("nan");
    let models = dir.join("models");
    std::fs::create_dir_all(&models).unwrap();
    let bytes = nan_on_moderate_priority();
    let policy = OnnxPolicy::from_bytes(&bytes, "nan.onnx").expect("passes validation");
    let obs = |p: f32| {
        let mut s = [0.0f32; 11];
        s[9] = 1.0;
        s[10] = p;
        s
    };
    let v = policy.action_values(&obs(2.0)).unwrap();
    assert!(v[0].is_nan(), "{v:?}");
    assert!(policy.action_values(&obs(3.0)).unwrap()[0].is_finite());
    std::fs::write(models.join("nan.onnx"), &bytes).unwrap();
    let mut cfg = config(&dir);
    cfg.policy_path = "nan.onnx".into();
    let summary = beside_node(
        options(cfg, domains::NAN_POLICY, None),
        |mut t| async move {
            let agenda = advertise::<msg::AgendaEvent>(
                &mut t,
                &name("/mini/agenda"),
                AGENDA_TYPE,
                reliable_qos(32),
            )
            .unwrap();
            let junk =
                advertise::<NotFaces>(&mut t, &name("/mini/faces"), FACES_TYPE, sensor_qos())
                    .unwrap();
            let states = reader::<msg::DecisionState>(&mut t, "/mini/decision/state", STATE_TYPE);
            let commands = latched_reader(&mut t, "/mini/decision/action");
            let spinner = t.spinner().unwrap();
            tokio::spawn(spinner.spin());
            let mut states = std::pin::pin!(states.async_stream());
            let mut commands = std::pin::pin!(commands.async_stream());
            let deadline = tokio::time::Instant::now() + Duration::from_secs(20);
            let mut fell_back = None;
            let mut rejected = 0;
            while tokio::time::Instant::now() < deadline && (fell_back.is_none() || rejected == 0) {
                let _ = agenda.publish(msg::AgendaEvent {
                    header: msg::Header::at(wall_ns(), "agenda"),
                    kind: msg::AgendaEvent::KIND_REMINDER,
                    priority: msg::AgendaEvent::PRIORITY_MODERATE,
                    id: "r1".into(),
                    text: "take a break".into(),
                });
                let _ = junk.publish(NotFaces { frame: 1 });
                if let Ok(Some(Ok((s, _)))) =
                    timeout(Duration::from_millis(100), states.next()).await
                {
                    rejected = rejected.max(s.inputs_rejected);
                    if s.fallback && fell_back.is_none() {
                        fell_back = Some(s);
                    }
                }
            }
            let s = fell_back.expect("the NaN policy made the heuristic decide");
            assert_eq!(s.policy_id, mini_decision::decision::HEURISTIC_ID);
            assert!(s.policy_faults >= 1);
            assert_eq!(s.agenda_priority, 2);
            assert!(rejected >= 1, "undecodable faces were counted");
            // Commands kept coming: the behaviour layer is never left without one.
            let mut got_heuristic_command = false;
            while let Ok(Some(Ok((c, _)))) = timeout(Duration::from_secs(2), commands.next()).await
            {
                if c.fallback {
                    got_heuristic_command = true;
                    assert!(c.action_values.is_empty());
                    break;
                }
            }
            assert!(
                got_heuristic_command,
                "the heuristic's decision was published as a command"
            );
        },
    );
    assert!(summary.policy_faults >= 1);
    assert!(summary.inputs_rejected >= 1);
    std::fs::remove_dir_all(&dir).ok();
}

/// Faults at the DDS level, one after another on one running node: a peer
/// that sends malformed samples, reorders, stamps ahead of the clock, whose
/// clock steps back an hour, and that vanishes and returns. Each phase's
/// `/diagnostics` figures are printed (docs/reliability.md holds them) and
/// checked, and the tick goes on through all of them.
#[test]
fn dds_faults_show_on_diagnostics_and_the_node_keeps_deciding() {
    let dir = temp_dir("faults");
    let mut cfg = config(&dir);
    cfg.diagnostics_period_s = 0.1;
    let summary = beside_node(
        options(cfg, domains::DDS_FAULTS, None),
        |mut t| async move {
            let faces = writer::<msg::Detection2DArray>(&mut t, "/mini/faces", FACES_TYPE);
            let light = writer::<msg::Illuminance>(&mut t, "/mini/light", LIGHT_TYPE);
            let junk =
                advertise::<NotFaces>(&mut t, &name("/mini/faces"), FACES_TYPE, sensor_qos())
                    .unwrap();
            let diagnostics =
                reader::<msg::DiagnosticArray>(&mut t, "/diagnostics", DIAGNOSTICS_TYPE);
            let spinner = t.spinner().unwrap();
            tokio::spawn(spinner.spin());
            let mut diagnostics = std::pin::pin!(diagnostics.async_stream());
            let lux = |ns: i64| msg::Illuminance {
                header: msg::Header::at(ns, "light"),
                illuminance: 200.0,
                variance: 0.0,
            };
            // The latest /diagnostics values published after `since`, as text.
            let mut report = async |since: i64| {
                timeout(Duration::from_secs(10), async {
                    loop {
                        let (d, _) = diagnostics.next().await.unwrap().unwrap();
                        if d.header.stamp.as_nanos() > since {
                            let s = &d.status[0];
                            let v: std::collections::BTreeMap<String, String> = s
                                .values
                                .iter()
                                .map(|kv| (kv.key.clone(), kv.value.clone()))
                                .collect();
                            return (s.message.clone(), v);
                        }
                    }
                })
                .await
                .expect("/diagnostics keeps coming")
            };
            let n = |v: &std::collections::BTreeMap<String, String>, k: &str| -> u64 {
                v[k].parse().unwrap()
            };
            // Healthy: both streams flowing until neither is stale.
            let deadline = tokio::time::Instant::now() + Duration::from_secs(20);
            let (_, healthy) = loop {
                assert!(tokio::time::Instant::now() < deadline, "inputs never taken");
                let _ = faces.publish(face_msg(0.95));
                let _ = light.publish(lux(wall_ns()));
                sleep(Duration::from_millis(50)).await;
                let r = report(wall_ns()).await;
                if r.1["face_stale"] == "false" && r.1["light_stale"] == "false" {
                    break r;
                }
            };
            let mut rows = vec![("healthy", healthy.clone())];
            let keep_faces = |faces: &ros2_client::Publisher<msg::Detection2DArray>| {
                let _ = faces.publish(face_msg(0.95));
            };

            // Malformed samples on the faces topic.
            for _ in 0..20 {
                let _ = junk.publish(NotFaces { frame: 1 });
                keep_faces(&faces);
                sleep(Duration::from_millis(10)).await;
            }
            let (_, v) = report(wall_ns()).await;
            assert!(n(&v, "rejected_undecodable") >= 10, "{v:?}");
            rows.push(("20 malformed face samples", v));

            // Reordered: light stamped a second before the last accepted one.
            let now = wall_ns();
            let _ = light.publish(lux(now));
            for _ in 0..5 {
                let _ = light.publish(lux(now - 1_000_000_000));
                keep_faces(&faces);
                sleep(Duration::from_millis(10)).await;
            }
            let (_, v) = report(wall_ns()).await;
            assert!(
                n(&v, "rejected_out_of_order") >= n(&healthy, "rejected_out_of_order") + 4,
                "{v:?}"
            );
            rows.push(("5 light samples 1 s out of order", v));

            // Stamped ahead: ten seconds in the future (the limit is one).
            for _ in 0..5 {
                let _ = light.publish(lux(wall_ns() + 10_000_000_000));
                keep_faces(&faces);
                sleep(Duration::from_millis(10)).await;
            }
            let (_, v) = report(wall_ns()).await;
            assert!(n(&v, "rejected_future_stamp") >= 4, "{v:?}");
            rows.push(("5 light samples stamped 10 s ahead", v));

            // The peer's clock steps back an hour and stays there: after a run
            // of such samples the stream restarts from the new clock.
            let before = n(&rows.last().unwrap().1, "stamp_clock_steps");
            for _ in 0..30 {
                let _ = light.publish(lux(wall_ns() - 3_600_000_000_000));
                keep_faces(&faces);
                sleep(Duration::from_millis(10)).await;
            }
            let (_, v) = report(wall_ns()).await;
            assert!(n(&v, "stamp_clock_steps") > before, "{v:?}");
            assert_eq!(v["light_stale"], "false", "{v:?}");
            rows.push(("light clock stepped back 1 h (30 samples)", v));

            // The peer vanishes: faces stale after face_timeout_s (1 s)...
            sleep(Duration::from_millis(1500)).await;
            let (message, v) = report(wall_ns()).await;
            assert_eq!(v["face_stale"], "true", "{v:?}");
            assert!(message.contains("faces stale"), "{message}");
            let tick_gone: u64 = n(&v, "tick");
            rows.push(("faces silent 1.5 s", v));
            // ...and returns: fresh again, and the tick went on throughout.
            let deadline = tokio::time::Instant::now() + Duration::from_secs(10);
            let v = loop {
                assert!(
                    tokio::time::Instant::now() < deadline,
                    "faces never fresh again"
                );
                keep_faces(&faces);
                sleep(Duration::from_millis(50)).await;
                let (_, v) = report(wall_ns()).await;
                if v["face_stale"] == "false" {
                    break v;
                }
            };
            assert!(n(&v, "tick") > tick_gone, "{v:?}");
            assert!(n(&v, "tick") > n(&healthy, "tick") + 20, "{v:?}");
            rows.push(("faces back", v));

            let keys = [
                "tick",
                "face_stale",
                "light_stale",
                "rejected_undecodable",
                "rejected_out_of_order",
                "rejected_future_stamp",
                "stamp_clock_steps",
                "missed_faces",
                "ticks_skipped",
            ];
            println!("| phase | {} |", keys.join(" | "));
            println!("|---|{}", "---|".repeat(keys.len()));
            for (phase, v) in &rows {
                let cells: Vec<&str> = keys.iter().map(|k| v[*k].as_str()).collect();
                println!("| {phase} | {} |", cells.join(" | "));
            }
        },
    );
    assert!(summary.inputs_rejected >= 10);
    std::fs::remove_dir_all(&dir).ok();
}

/// A peer of the other ROS 2 distribution (its `ros_discovery_info` in the
/// other Gid layout) cannot see the node: the node says so on /rosout,
/// naming the peer's nodes and the build that would match them.
#[test]
fn a_peer_of_another_distribution_is_named_in_the_log() {
    use mini_decision::ros::distro::{self, NodeEntities, ParticipantEntities, layouts};
    use ros2_client::dds::rustdds::{DomainParticipantBuilder, TopicKind};
    let dir = temp_dir("distro");
    beside_node(
        options(config(&dir), domains::OTHER_DISTRIBUTION, None),
        |mut t| async move {
            let rosout = rosout_reader(&mut t);
            let spinner = t.spinner().unwrap();
            tokio::spawn(spinner.spin());
            // A bare participant that writes its nodes as the other distribution does.
            let dp = DomainParticipantBuilder::new(domains::OTHER_DISTRIBUTION)
                .with_only_networks([std::net::IpAddr::from([127, 0, 0, 1])])
                .build()
                .unwrap();
            let qos = dds::discovery_qos();
            let topic = dp
                .create_topic(
                    distro::TOPIC.into(),
                    distro::TYPE.into(),
                    &qos,
                    TopicKind::NoKey,
                )
                .unwrap();
            let writer = dp
                .create_publisher(&qos)
                .unwrap()
                .create_datawriter_no_key_cdr::<layouts::Other>(&topic, None)
                .unwrap();
            let gid = vec![9u8; if layouts::OTHER == "humble" { 24 } else { 16 }];
            let json = serde_json::json!({"gid": {"data": gid}, "node_entities_info_seq": []});
            let mut entry: ParticipantEntities<_> = serde_json::from_value(json).unwrap();
            entry.node_entities_info_seq.push(NodeEntities {
                node_namespace: "/".into(),
                node_name: "face_detector".into(),
                reader_gid_seq: Vec::new(),
                writer_gid_seq: Vec::new(),
            });
            writer.write(entry, None).unwrap();
            let log = logged(&rosout, "discovery format").await;
            assert_eq!(log.level, ros2_client::log::Log::WARN);
            assert!(log.msg.contains("/face_detector"), "{}", log.msg);
            assert!(
                !log.msg.contains("tester"),
                "a peer of this build's distribution: {}",
                log.msg
            );
            assert!(log.msg.contains(layouts::OTHER_FEATURES), "{}", log.msg);
            drop(writer);
        },
    );
    std::fs::remove_dir_all(&dir).ok();
}
