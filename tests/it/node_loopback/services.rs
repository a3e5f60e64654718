//! The parameter and lifecycle services in Cyclone DDS's request/reply mapping.

use super::*;

/// With `RMW_IMPLEMENTATION=rmw_cyclonedds_cpp` the parameter and lifecycle
/// services speak Cyclone DDS's request/reply mapping (a header before the
/// payload), as `ros2 param` and `ros2 lifecycle` do on that middleware.
#[test]
fn on_cyclone_dds_the_services_speak_its_mapping() {
    use mini_decision::ros::lifecycle::{Empty, GetStateResponse};
    use ros2_client::rcl_interfaces::{
        DescribeParametersRequest, DescribeParametersResponse, ListParametersRequest,
        ListParametersResponse,
    };
    let dir = temp_dir("cyclone");
    std::fs::create_dir_all(dir.join("models")).unwrap();
    let mut opts = options(config(&dir), domains::CYCLONE_SERVICES, None);
    opts.rmw_implementation = Some("rmw_cyclonedds_cpp".into());
    beside_node(opts, |mut t| async move {
        // The spinner first: it follows the clients' matches as they happen.
        let spinner = t.spinner().unwrap();
        tokio::spawn(spinner.spin());
        let cyclone = ServiceMapping::Cyclone;
        let node = "/mini_decision";
        let rcl = "rcl_interfaces";
        let list = mapped_client::<ListParametersRequest, ListParametersResponse>(
            &mut t,
            cyclone,
            node,
            rcl,
            "list_parameters",
            "ListParameters",
        );
        let describe = mapped_client::<DescribeParametersRequest, DescribeParametersResponse>(
            &mut t,
            cyclone,
            node,
            rcl,
            "describe_parameters",
            "DescribeParameters",
        );
        let setter = mapped_client(
            &mut t,
            cyclone,
            node,
            rcl,
            "set_parameters",
            "SetParameters",
        );
        let getter = mapped_client(
            &mut t,
            cyclone,
            node,
            rcl,
            "get_parameters",
            "GetParameters",
        );
        let state = mapped_client::<Empty, GetStateResponse>(
            &mut t,
            cyclone,
            node,
            "lifecycle_msgs",
            "get_state",
            "GetState",
        );

        let names = call(
            &t,
            &list,
            ListParametersRequest {
                prefixes: vec![],
                depth: 0,
            },
        )
        .await
        .result
        .names;
        for want in [
            "policy_path",
            "tick_period_s",
            "topics.faces",
            "use_sim_time",
        ] {
            assert!(names.iter().any(|n| n == want), "{want} not in {names:?}");
        }
        let described = call(
            &t,
            &describe,
            DescribeParametersRequest {
                names: vec!["models_dir".into(), "policy_path".into()],
            },
        )
        .await
        .values;
        assert!(described[0].read_only && !described[1].read_only);
        let (ok, reason) = set_param(&t, &setter, "policy_path", "missing.onnx").await;
        assert!(!ok && reason.contains("missing.onnx"), "{reason}");
        let (ok, reason) =
            set_value(&t, &setter, "tick_period_s", ParameterValue::Double(0.2)).await;
        assert!(ok, "{reason}");
        assert_eq!(
            get_param(&t, &getter, "tick_period_s").await,
            ParameterValue::Double(0.2)
        );
        let life = call(&t, &state, Empty::default()).await;
        assert_eq!(life.current_state.label, "active");
    });
    std::fs::remove_dir_all(&dir).ok();
}
