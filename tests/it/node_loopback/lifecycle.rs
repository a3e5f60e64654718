//! The managed lifecycle, as `ros2 lifecycle` drives it.

use super::*;

/// A client of one of the node's `lifecycle_msgs` services, in the mapping
/// `ros2 lifecycle` uses on Fast DDS.
fn lifecycle_client<
    Req: ros2_client::Message + Clone + 'static,
    Resp: ros2_client::Message + 'static,
>(
    t: &mut Node,
    service: &str,
    ty: &str,
) -> ros2_client::service::Client<Req, Resp> {
    let mapping = ServiceMapping::Enhanced;
    mapped_client(t, mapping, "/mini_decision", "lifecycle_msgs", service, ty)
}

/// The managed lifecycle, as `ros2 lifecycle` drives it: a node started
/// with `autostart: false` waits unconfigured and silent; configure and
/// activate start the commands; deactivate sends the safe command (no
/// action) and stops ticking; activate commands again; shutdown ends the
/// node. Every transition is published on `~/transition_event`.
#[test]
fn the_lifecycle_configures_activates_deactivates_and_shuts_down() {
    use mini_decision::ros::lifecycle::*;
    let dir = temp_dir("lifecycle");
    let mut cfg = config(&dir);
    cfg.autostart = false;
    let summary = beside_node(options(cfg, domains::LIFECYCLE, None), |mut t| async move {
        let change = lifecycle_client::<ChangeStateRequest, ChangeStateResponse>(
            &mut t,
            "change_state",
            "ChangeState",
        );
        let get = lifecycle_client::<Empty, GetStateResponse>(&mut t, "get_state", "GetState");
        let available = lifecycle_client::<Empty, GetAvailableTransitionsResponse>(
            &mut t,
            "get_available_transitions",
            "GetAvailableTransitions",
        );
        let states = reader::<msg::DecisionState>(&mut t, "/mini/decision/state", STATE_TYPE);
        let commands = latched_reader(&mut t, "/mini/decision/action");
        let events = subscribe::<TransitionEvent>(
            &mut t,
            &name("/mini_decision/transition_event"),
            ("lifecycle_msgs", "TransitionEvent"),
            reliable_qos(10),
        )
        .unwrap();
        let spinner = t.spinner().unwrap();
        tokio::spawn(spinner.spin());
        let mut states = std::pin::pin!(states.async_stream());
        let mut events = std::pin::pin!(events.async_stream());
        let state_of = async |get: &ros2_client::service::Client<Empty, GetStateResponse>| {
            call(&t, get, Empty::default()).await.current_state.label
        };
        let set = async |label: &str| {
            call(
                &t,
                &change,
                ChangeStateRequest {
                    transition: Transition {
                        id: 0,
                        label: label.into(),
                    },
                },
            )
            .await
            .success
        };
        assert_eq!(state_of(&get).await, "unconfigured");
        assert!(
            timeout(Duration::from_millis(600), states.next())
                .await
                .is_err(),
            "an unconfigured node does not tick"
        );
        let labels: Vec<String> = call(&t, &available, Empty::default())
            .await
            .available_transitions
            .into_iter()
            .map(|d| d.transition.label)
            .collect();
        assert_eq!(labels, ["configure", "shutdown"]);
        assert!(!set("activate").await, "activate needs configure first");
        assert!(set("configure").await);
        assert_eq!(state_of(&get).await, "inactive");
        assert!(set("activate").await);
        assert_eq!(state_of(&get).await, "active");
        // The events of both transitions, in order.
        let mut seen = Vec::new();
        while seen.len() < 4 {
            let (e, _) = timeout(Duration::from_secs(10), events.next())
                .await
                .expect("transition events")
                .unwrap()
                .unwrap();
            seen.push(e.goal_state.label);
        }
        assert_eq!(seen, ["configuring", "inactive", "activating", "active"]);
        let (first, _) = timeout(Duration::from_secs(10), commands.async_take())
            .await
            .expect("an active node commands")
            .unwrap();
        assert_ne!(first.action, msg::ActionCommand::ACTION_NONE);
        next_state_after(&mut states, 0).await;

        // The commands until the safe one (no action), within 10 s.
        let until_none = async |when: &str| {
            timeout(Duration::from_secs(10), async {
                loop {
                    let (c, _) = commands.async_take().await.unwrap();
                    if c.action == msg::ActionCommand::ACTION_NONE {
                        return c;
                    }
                }
            })
            .await
            .unwrap_or_else(|_| panic!("no safe command at {when}"))
        };
        // Deactivate: the safe command first, then silence.
        assert!(set("deactivate").await);
        let none = until_none("deactivate").await;
        assert_eq!(none.action_name, "none");
        while timeout(Duration::from_millis(300), states.next())
            .await
            .is_ok()
        {}
        assert!(
            timeout(Duration::from_millis(600), states.next())
                .await
                .is_err(),
            "an inactive node does not tick"
        );
        // Active again: the command is sent again.
        assert!(set("activate").await);
        let (again, _) = timeout(Duration::from_secs(10), commands.async_take())
            .await
            .expect("commands again")
            .unwrap();
        assert_ne!(again.action, msg::ActionCommand::ACTION_NONE);
        // Shutdown from active: the safe command, then the node ends.
        assert!(set("shutdown").await);
        until_none("shutdown").await;
        // The test stops the node anyway when it returns; wait for it to
        // have gone by itself first.
        sleep(Duration::from_millis(800)).await;
    });
    assert!(summary.ticks >= 2, "{summary:?}");
    std::fs::remove_dir_all(&dir).ok();
}

/// With `remote_control: false` nothing outside changes the node: a
/// lifecycle transition and a parameter set are refused, with the reason,
/// and the node goes on deciding; reading it still works.
#[test]
fn with_remote_control_closed_others_can_read_the_node_but_not_change_it() {
    use mini_decision::ros::lifecycle::*;
    let dir = temp_dir("remote-closed");
    let mut cfg = config(&dir);
    cfg.remote_control = false;
    beside_node(
        options(cfg, domains::REMOTE_CLOSED, None),
        |mut t| async move {
            let change = lifecycle_client::<ChangeStateRequest, ChangeStateResponse>(
                &mut t,
                "change_state",
                "ChangeState",
            );
            let get = lifecycle_client::<Empty, GetStateResponse>(&mut t, "get_state", "GetState");
            let setter = param_client(&mut t, "/mini_decision", "set_parameters", "SetParameters");
            let states = reader::<msg::DecisionState>(&mut t, "/mini/decision/state", STATE_TYPE);
            let spinner = t.spinner().unwrap();
            tokio::spawn(spinner.spin());
            let mut states = std::pin::pin!(states.async_stream());
            next_state_after(&mut states, 0).await;
            let asked = ChangeStateRequest {
                transition: Transition {
                    id: 0,
                    label: "deactivate".into(),
                },
            };
            assert!(!call(&t, &change, asked).await.success);
            let state = call(&t, &get, Empty::default()).await.current_state.label;
            assert_eq!(state, "active");
            let (ok, reason) =
                set_value(&t, &setter, "face_timeout_s", ParameterValue::Double(2.0)).await;
            assert!(!ok);
            assert!(reason.contains("remote control is closed"), "{reason}");
            // Still deciding.
            let a = next_state_after(&mut states, 0).await;
            let b = next_state_after(&mut states, 0).await;
            assert!(b.tick > a.tick, "{} then {}", a.tick, b.tick);
        },
    );
}
