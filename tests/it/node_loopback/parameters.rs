//! Policies swapped through parameters, refused when invalid, rolled back when they fault, and the saved state restored at restart.

use super::*;

#[test]
fn a_valid_policy_swaps_in_and_an_invalid_one_is_refused() {
    let dir = temp_dir("swap");
    let models = dir.join("models");
    std::fs::create_dir_all(&models).unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("models");
    std::fs::copy(root.join("rainbow.onnx"), models.join("rainbow.onnx")).unwrap();
    std::fs::copy(root.join("ddqn.onnx"), models.join("ddqn.onnx")).unwrap();
    std::fs::write(models.join("corrupt.onnx"), b"not a protobuf").unwrap();
    std::fs::copy(root.join("ddqn.onnx"), dir.join("outside.onnx")).unwrap();
    let rainbow = OnnxPolicy::load(&models.join("rainbow.onnx"))
        .unwrap()
        .id()
        .to_string();
    let ddqn = OnnxPolicy::load(&models.join("ddqn.onnx"))
        .unwrap()
        .id()
        .to_string();
    let mut cfg = config(&dir);
    cfg.policy_path = "rainbow.onnx".into();
    let active = ddqn.clone();
    let summary = beside_node(
        options(cfg, domains::POLICY_SWAP, None),
        |mut t| async move {
            let states = reader::<msg::DecisionState>(&mut t, "/mini/decision/state", STATE_TYPE);
            let setter = param_client(&mut t, "/mini_decision", "set_parameters", "SetParameters");
            let rosout = rosout_reader(&mut t);
            let getter = param_client(&mut t, "/mini_decision", "get_parameters", "GetParameters");
            let spinner = t.spinner().unwrap();
            tokio::spawn(spinner.spin());
            let mut states = std::pin::pin!(states.async_stream());
            timeout(Duration::from_secs(20), until_policy(&mut states, &rainbow))
                .await
                .expect("starts on rainbow");

            let (ok, reason) = set_param(&t, &setter, "policy_path", "ddqn.onnx").await;
            assert!(ok, "{reason}");
            // The first tick after the reply runs the new policy.
            let replied = wall_ns();
            let next = timeout(
                Duration::from_secs(10),
                first_state_after(&mut states, replied),
            )
            .await
            .expect("the node ticks after the swap");
            assert_eq!(next.policy_id, ddqn, "tick {} after the swap", next.tick);
            // The swap is logged, to /rosout too, with both policies' ids.
            let logged = format!("policy swapped: {rainbow} -> {ddqn}");
            timeout(Duration::from_secs(10), async {
                loop {
                    let (log, _) = rosout.async_take().await.unwrap();
                    if log.msg == logged {
                        assert_eq!(log.level, ros2_client::log::Log::INFO);
                        assert_eq!(log.name, "mini_decision");
                        return;
                    }
                }
            })
            .await
            .expect("the swap reaches /rosout");

            for (bad, why) in [
                ("corrupt.onnx", "corrupt.onnx"),
                ("missing.onnx", "missing.onnx"),
                ("../outside.onnx", "only files under"),
            ] {
                let (ok, reason) = set_param(&t, &setter, "policy_path", bad).await;
                assert!(!ok, "{bad} was accepted");
                assert!(reason.contains(why), "{bad}: {reason}");
            }
            // The refused files changed nothing: ddqn decides the next tick,
            // and the parameter still names it.
            let next = timeout(
                Duration::from_secs(10),
                first_state_after(&mut states, wall_ns()),
            )
            .await
            .expect("the node ticks after the refusals");
            assert_eq!(next.policy_id, ddqn);
            assert_eq!(
                get_param(&t, &getter, "policy_path").await,
                ParameterValue::String("ddqn.onnx".into())
            );
            // A shadow runs beside the active policy and is reported, never acting.
            let (ok, reason) = set_param(&t, &setter, "shadow_policy_path", "rainbow.onnx").await;
            assert!(ok, "{reason}");
            let shadowed = timeout(Duration::from_secs(10), async {
                loop {
                    let (s, _) = states.next().await.unwrap().unwrap();
                    if s.shadow_policy_id == rainbow {
                        return s;
                    }
                }
            })
            .await
            .expect("the shadow is reported");
            assert_eq!(shadowed.policy_id, ddqn, "the shadow never acts");
            assert!((0.0..=1.0).contains(&shadowed.shadow_agreement));
            let (ok, reason) = set_param(&t, &setter, "models_dir", "/tmp").await;
            assert!(!ok && reason.contains("restart"), "{reason}");
            // The period is live too: from 0.1 s to 0.3 s (a loaded machine
            // can only lengthen the gaps, never shorten them).
            let (ok, reason) =
                set_value(&t, &setter, "tick_period_s", ParameterValue::Double(0.3)).await;
            assert!(ok, "{reason}");
            let mut stamps = vec![next_state_after(&mut states, wall_ns()).await];
            for _ in 0..4 {
                stamps.push(next_state_after(&mut states, 0).await);
            }
            let mut gaps: Vec<i64> = stamps
                .windows(2)
                .map(|w| w[1].header.stamp.as_nanos() - w[0].header.stamp.as_nanos())
                .collect();
            gaps.sort_unstable();
            assert!(gaps[gaps.len() / 2] >= 250_000_000, "gaps {gaps:?} ns");
            let (ok, _) =
                set_value(&t, &setter, "tick_period_s", ParameterValue::Double(-1.0)).await;
            assert!(!ok, "a negative period is refused");
        },
    );
    assert_eq!(summary.policy_id, active);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_restart_restores_the_saved_state() {
    let dir = temp_dir("restart");
    let rt = runtime();
    let run = |ticks| {
        rt.block_on(node::run(
            options(config(&dir), domains::RESTART, Some(ticks)),
            std::future::pending(),
        ))
        .unwrap()
    };
    let first = run(5);
    assert_eq!(first.ticks, 5);
    let saved = mini_decision::decision::SavedState::load(&dir.join("state.json")).unwrap();
    assert_eq!(saved.tick, 5);
    run(3);
    let saved = mini_decision::decision::SavedState::load(&dir.join("state.json")).unwrap();
    assert_eq!(saved.tick, 8, "the second run continued from tick 5");
    // Saved every save_every_ticks while running, not only at the end.
    let mut cfg = config(&dir);
    cfg.save_every_ticks = 3;
    let state = dir.join("state.json");
    let before = std::fs::metadata(&state).unwrap().modified().unwrap();
    let saved_while_running = rt.block_on(node::run(options(cfg, domains::RESTART, None), async {
        loop {
            sleep(Duration::from_millis(5)).await;
            let fresh = std::fs::metadata(&state).is_ok_and(|m| m.modified().unwrap() > before);
            if let (true, Ok(s)) = (fresh, mini_decision::decision::SavedState::load(&state)) {
                // 8 at the start; the first save is at the next multiple of 3.
                assert_eq!(s.tick, 9, "saved at a multiple of save_every_ticks");
                break;
            }
        }
    }));
    let ran = saved_while_running.unwrap().ticks;
    let saved = mini_decision::decision::SavedState::load(&state).unwrap();
    assert_eq!(saved.tick, 8 + ran, "and on shutdown");
    // A corrupt state file means a fresh start, not a crash.
    std::fs::write(dir.join("state.json"), b"{ half a file").unwrap();
    run(2);
    let saved = mini_decision::decision::SavedState::load(&dir.join("state.json")).unwrap();
    assert_eq!(saved.tick, 2);
    std::fs::remove_dir_all(&dir).ok();
}

/// Never a crash loop: a policy file that fails at start is refused loudly
/// (ERROR on /rosout and /diagnostics) and the embedded policy decides; a
/// live swap whose policy keeps falling back is rolled back by itself.
#[test]
fn a_bad_policy_at_start_is_refused_loudly_and_a_faulting_swap_rolls_back() {
    let dir = temp_dir("rollback");
    let models = dir.join("models");
    std::fs::create_dir_all(&models).unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("models");
    std::fs::copy(root.join("ddqn.onnx"), models.join("ddqn.onnx")).unwrap();
    std::fs::write(models.join("corrupt.onnx"), b"not a protobuf").unwrap();
    let embedded = OnnxPolicy::shipped().unwrap().id().to_string();
    let ddqn = OnnxPolicy::load(&models.join("ddqn.onnx"))
        .unwrap()
        .id()
        .to_string();
    let mut cfg = config(&dir);
    cfg.policy_path = "corrupt.onnx".into();
    cfg.diagnostics_period_s = 0.1;
    cfg.tick_period_s = 0.05;
    let summary = beside_node(
        options(cfg, domains::BAD_POLICY_AT_START, None),
        |mut t| async move {
            let diagnostics =
                reader::<msg::DiagnosticArray>(&mut t, "/diagnostics", DIAGNOSTICS_TYPE);
            let setter = param_client(&mut t, "/mini_decision", "set_parameters", "SetParameters");
            let getter = param_client(&mut t, "/mini_decision", "get_parameters", "GetParameters");
            let rosout = rosout_reader(&mut t);
            let spinner = t.spinner().unwrap();
            tokio::spawn(spinner.spin());
            let mut diagnostics = std::pin::pin!(diagnostics.async_stream());
            // The first /diagnostics status published after `since`.
            let mut status = async |since: i64| {
                timeout(Duration::from_secs(10), async {
                    loop {
                        let (d, _) = diagnostics.next().await.unwrap().unwrap();
                        if d.header.stamp.as_nanos() > since {
                            return d.status[0].clone();
                        }
                    }
                })
                .await
                .expect("/diagnostics keeps coming")
            };
            let value = |s: &msg::DiagnosticStatus, k: &str| {
                s.values
                    .iter()
                    .find(|kv| kv.key == k)
                    .unwrap()
                    .value
                    .clone()
            };

            // Started, on the embedded policy, with the refusal as an error.
            let s = status(0).await;
            assert_eq!(s.level, msg::DiagnosticStatus::ERROR, "{}", s.message);
            assert!(
                s.message.contains("corrupt.onnx refused at start"),
                "{}",
                s.message
            );
            assert_eq!(value(&s, "active_policy"), embedded);
            let log = logged(&rosout, "corrupt.onnx refused at start").await;
            assert_eq!(log.level, ros2_client::log::Log::ERROR);
            assert_eq!(
                get_param(&t, &getter, "policy_path").await,
                ParameterValue::String(String::new()),
                "the parameter names what decides"
            );

            // A valid file clears the error.
            let (ok, reason) = set_param(&t, &setter, "policy_path", "ddqn.onnx").await;
            assert!(ok, "{reason}");
            let s = status(wall_ns()).await;
            assert!(s.level < msg::DiagnosticStatus::ERROR, "{}", s.message);
            assert_eq!(value(&s, "active_policy"), ddqn);

            // On probation, ddqn now overruns every tick: it is rolled back to
            // the embedded policy, which the parameter names again.
            let (ok, reason) = set_value(
                &t,
                &setter,
                "inference_deadline_ms",
                ParameterValue::Double(1e-4),
            )
            .await;
            assert!(ok, "{reason}");
            let log = logged(&rosout, "rolled back").await;
            assert_eq!(log.level, ros2_client::log::Log::ERROR);
            assert!(
                log.msg
                    .contains(&format!("policy {ddqn} rolled back to {embedded}")),
                "{}",
                log.msg
            );
            let s = status(wall_ns()).await;
            assert_eq!(s.level, msg::DiagnosticStatus::ERROR);
            assert!(s.message.contains("rolled back"), "{}", s.message);
            assert_eq!(value(&s, "active_policy"), embedded);
            assert_eq!(
                get_param(&t, &getter, "policy_path").await,
                ParameterValue::String(String::new())
            );
            let (ok, reason) = set_value(
                &t,
                &setter,
                "inference_deadline_ms",
                ParameterValue::Double(1000.0),
            )
            .await;
            assert!(ok, "{reason}");
        },
    );
    assert!(summary.ticks > 20, "it decided throughout: {summary:?}");
    std::fs::remove_dir_all(&dir).ok();
}
