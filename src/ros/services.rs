//! The node's services: its parameters (`rcl_interfaces`, as rclcpp serves
//! them) and its managed lifecycle (`lifecycle_msgs`), in the request/reply
//! mapping of the middleware the rest of the robot runs.
//!
//! rmw_fastrtps_cpp (and rmw_connextdds) carry a request's identity in the
//! sample's inline QoS; rmw_cyclonedds_cpp puts a 16-byte header before the
//! payload. A client of one does not understand a server of the other, so
//! the node follows `RMW_IMPLEMENTATION`, which every ROS 2 process on the
//! robot reads.

use super::dds::reliable_qos;
use super::lifecycle;
use super::param_services::is_read_only;
use anyhow::Result;
use ros2_client::parameters::{ParameterDescriptor, raw};
use ros2_client::rcl_interfaces as rcl;
use ros2_client::service::{Server, ServiceMapping};
use ros2_client::{Message, Node, ParameterValue, Publisher};

/// The mapping for `RMW_IMPLEMENTATION` (unset: ROS 2's default, Fast DDS),
/// and a warning for a middleware the node does not know.
pub fn mapping_for(rmw: Option<&str>) -> (ServiceMapping, Option<String>) {
    match rmw.map(str::trim).unwrap_or("") {
        "rmw_cyclonedds_cpp" => (ServiceMapping::Cyclone, None),
        "" | "rmw_fastrtps_cpp" | "rmw_fastrtps_dynamic_cpp" | "rmw_connextdds" => {
            (ServiceMapping::Enhanced, None)
        }
        other => (
            ServiceMapping::Enhanced,
            Some(format!(
                "RMW_IMPLEMENTATION={other}: the node speaks DDS to rmw_fastrtps_cpp, \
                 rmw_cyclonedds_cpp and rmw_connextdds peers only; its services use Fast DDS's \
                 request/reply mapping"
            )),
        ),
    }
}

/// A service of the node (`~/service`), in `mapping`, with rclcpp's service
/// QoS (reliable, volatile, a queue of 10).
fn server<Q: Message + Clone + 'static, A: Message + 'static>(
    node: &mut Node,
    mapping: ServiceMapping,
    service: &str,
    ty: (&str, &str),
) -> Result<Server<Q, A>> {
    let fqn = node.fully_qualified_name();
    let name = ros2_client::Name::new(&fqn, service)
        .map_err(|e| anyhow::anyhow!("{fqn}/{service}: {e:?}"))?;
    node.create_server(
        mapping,
        &name,
        &ros2_client::ServiceTypeName::new(ty.0, ty.1),
        reliable_qos(10),
        reliable_qos(10),
    )
    .map_err(|e| anyhow::anyhow!("service {fqn}/{service}: {e:?}"))
}

/// The six parameter services of an rclcpp node. The values, the validation
/// of a set and the parameter events are ros2-client's; only the services
/// are served here, in the middleware's mapping (ros2-client serves its own
/// in Fast DDS's only).
pub struct ParameterServices {
    list: Server<rcl::ListParametersRequest, rcl::ListParametersResponse>,
    get: Server<rcl::GetParametersRequest, rcl::GetParametersResponse>,
    get_types: Server<rcl::GetParameterTypesRequest, rcl::GetParameterTypesResponse>,
    set: Server<rcl::SetParametersRequest, rcl::SetParametersResponse>,
    set_atomically: Server<rcl::SetParametersRequest, rcl::SetParametersAtomicallyResponse>,
    describe: Server<rcl::DescribeParametersRequest, rcl::DescribeParametersResponse>,
}

impl ParameterServices {
    pub fn new(node: &mut Node, mapping: ServiceMapping) -> Result<Self> {
        const P: &str = "rcl_interfaces";
        Ok(ParameterServices {
            list: server(node, mapping, "list_parameters", (P, "ListParameters"))?,
            get: server(node, mapping, "get_parameters", (P, "GetParameters"))?,
            get_types: server(
                node,
                mapping,
                "get_parameter_types",
                (P, "GetParameterTypes"),
            )?,
            set: server(node, mapping, "set_parameters", (P, "SetParameters"))?,
            set_atomically: server(
                node,
                mapping,
                "set_parameters_atomically",
                (P, "SetParametersAtomically"),
            )?,
            describe: server(
                node,
                mapping,
                "describe_parameters",
                (P, "DescribeParameters"),
            )?,
        })
    }

    /// Answers requests for ever (the caller drops the future to stop).
    /// A set runs the node's validator and set action, so a policy swap is
    /// loaded here, between ticks.
    pub async fn serve(&self, node: &Node) {
        loop {
            tokio::select! {
                Ok((id, q)) = self.list.async_receive_request() => {
                    let result = list(&node.list_parameters(), &q.prefixes, q.depth);
                    reply(&self.list, id, rcl::ListParametersResponse { result });
                }
                Ok((id, q)) = self.get.async_receive_request() => {
                    let values = q.names.iter().map(|n| raw_value(node, n)).collect();
                    reply(&self.get, id, rcl::GetParametersResponse { values });
                }
                Ok((id, q)) = self.get_types.async_receive_request() => {
                    let values = q.names.iter().map(|n| raw_value(node, n).ptype).collect();
                    reply(&self.get_types, id, rcl::GetParameterTypesResponse { values });
                }
                Ok((id, q)) = self.describe.async_receive_request() => {
                    let values = q.names.iter().map(|n| describe(node, n)).collect();
                    reply(&self.describe, id, rcl::DescribeParametersResponse { values });
                }
                Ok((id, q)) = self.set.async_receive_request() => {
                    let results = q.parameter.into_iter().map(|p| {
                        result(node.set_parameter(&p.name, p.value.into()))
                    }).collect();
                    reply(&self.set, id, rcl::SetParametersResponse { results });
                }
                Ok((id, q)) = self.set_atomically.async_receive_request() => {
                    let result = result(set_atomically(node, q.parameter));
                    reply(&self.set_atomically, id, rcl::SetParametersAtomicallyResponse { result });
                }
            }
        }
    }
}

fn reply<Q: Message + 'static, A: Message + 'static>(
    server: &Server<Q, A>,
    id: ros2_client::RmwRequestId,
    answer: A,
) {
    if let Err(e) = server.send_response(id, answer) {
        tracing::warn!("parameter service reply not sent: {e:?}");
    }
}

fn raw_value(node: &Node, name: &str) -> raw::ParameterValue {
    node.get_parameter(name)
        .unwrap_or(ParameterValue::NotSet)
        .into()
}

fn describe(node: &Node, name: &str) -> raw::ParameterDescriptor {
    let Some(value) = node.get_parameter(name) else {
        return ParameterDescriptor::unknown(name).into();
    };
    let mut d = ParameterDescriptor::from_value(name, &value);
    d.read_only = is_read_only(name);
    d.description = if d.read_only {
        "read at start only".into()
    } else {
        String::new()
    };
    d.into()
}

fn result(r: Result<(), String>) -> raw::SetParametersResult {
    match r {
        Ok(()) => raw::SetParametersResult {
            successful: true,
            reason: String::new(),
        },
        Err(reason) => raw::SetParametersResult {
            successful: false,
            reason,
        },
    }
}

/// All or nothing: each value is tried on the store in turn, and the ones
/// already set are put back when one is refused.
fn set_atomically(node: &Node, params: Vec<raw::Parameter>) -> Result<(), String> {
    let mut done: Vec<(String, ParameterValue)> = Vec::new();
    for p in params {
        let before = node
            .get_parameter(&p.name)
            .unwrap_or(ParameterValue::NotSet);
        if let Err(why) = node.set_parameter(&p.name, p.value.into()) {
            for (name, value) in done.into_iter().rev() {
                let _ = node.set_parameter(&name, value);
            }
            return Err(format!("{}: {why}", p.name));
        }
        done.push((p.name, before));
    }
    Ok(())
}

/// `ListParameters` as rclcpp answers it: with no prefixes, the names with
/// fewer than `depth` separators (0: all); otherwise the names equal to a
/// prefix, or under it with fewer than `depth` separators after the prefix
/// (the first one counted). `prefixes` of the answer
/// are the distinct namespaces of the names listed.
pub fn list(names: &[String], prefixes: &[String], depth: u64) -> rcl::ListParametersResult {
    let levels = |s: &str| s.matches('.').count() as u64;
    let within = |s: &str| depth == 0 || levels(s) < depth;
    let mut out = rcl::ListParametersResult {
        names: vec![],
        prefixes: vec![],
    };
    for name in names {
        let wanted = if prefixes.is_empty() {
            within(name)
        } else {
            prefixes.iter().any(|p| {
                name == p
                    || name
                        .strip_prefix(p.as_str())
                        .and_then(|rest| rest.strip_prefix('.'))
                        .is_some_and(|rest| depth == 0 || levels(rest) + 1 < depth)
            })
        };
        if wanted {
            out.names.push(name.clone());
            if let Some((ns, _)) = name.rsplit_once('.')
                && !out.prefixes.iter().any(|p| p == ns)
            {
                out.prefixes.push(ns.to_string());
            }
        }
    }
    out
}

/// The `lifecycle_msgs` services of the node, and `~/transition_event`.
pub struct LifecycleServices {
    pub change_state: Server<lifecycle::ChangeStateRequest, lifecycle::ChangeStateResponse>,
    pub get_state: Server<lifecycle::Empty, lifecycle::GetStateResponse>,
    pub get_available_states: Server<lifecycle::Empty, lifecycle::GetAvailableStatesResponse>,
    pub get_available_transitions:
        Server<lifecycle::Empty, lifecycle::GetAvailableTransitionsResponse>,
    pub get_transition_graph: Server<lifecycle::Empty, lifecycle::GetAvailableTransitionsResponse>,
}

impl LifecycleServices {
    /// The services, and the publisher of `~/transition_event`.
    pub fn new(
        node: &mut Node,
        mapping: ServiceMapping,
    ) -> Result<(Self, Publisher<lifecycle::TransitionEvent>)> {
        const L: &str = "lifecycle_msgs";
        let fqn = node.fully_qualified_name();
        let events = ros2_client::Name::new(&fqn, "transition_event")
            .map_err(|e| anyhow::anyhow!("{fqn}/transition_event: {e:?}"))?;
        let events =
            super::dds::advertise(node, &events, (L, "TransitionEvent"), reliable_qos(10))?;
        let services = LifecycleServices {
            change_state: server(node, mapping, "change_state", (L, "ChangeState"))?,
            get_state: server(node, mapping, "get_state", (L, "GetState"))?,
            get_available_states: server(
                node,
                mapping,
                "get_available_states",
                (L, "GetAvailableStates"),
            )?,
            get_available_transitions: server(
                node,
                mapping,
                "get_available_transitions",
                (L, "GetAvailableTransitions"),
            )?,
            get_transition_graph: server(
                node,
                mapping,
                "get_transition_graph",
                (L, "GetAvailableTransitions"),
            )?,
        };
        Ok((services, events))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_mapping_follows_the_middleware() {
        assert!(matches!(
            mapping_for(Some("rmw_cyclonedds_cpp")),
            (ServiceMapping::Cyclone, None)
        ));
        for rmw in [
            None,
            Some(""),
            Some("rmw_fastrtps_cpp"),
            Some("rmw_connextdds"),
        ] {
            assert!(matches!(mapping_for(rmw), (ServiceMapping::Enhanced, None)));
        }
        let (m, warning) = mapping_for(Some("rmw_zenoh_cpp"));
        assert!(matches!(m, ServiceMapping::Enhanced));
        assert!(warning.unwrap().contains("rmw_zenoh_cpp"));
    }

    #[test]
    fn listing_follows_rclcpp_depth_and_prefixes() {
        let names: Vec<String> = ["a", "topics.faces", "topics.light", "x.y.z"]
            .map(String::from)
            .into();
        let all = list(&names, &[], 0);
        assert_eq!(all.names, names);
        assert_eq!(all.prefixes, ["topics", "x.y"]);
        assert_eq!(list(&names, &[], 1).names, ["a"]);
        assert_eq!(
            list(&names, &[], 2).names,
            ["a", "topics.faces", "topics.light"]
        );
        let topics = list(&names, &["topics".into()], 0);
        assert_eq!(topics.names, ["topics.faces", "topics.light"]);
        assert_eq!(
            list(&names, &["topics".into()], 1).names,
            Vec::<String>::new()
        );
        assert_eq!(list(&names, &["x".into()], 2).names, Vec::<String>::new());
        assert_eq!(list(&names, &["x".into()], 3).names, ["x.y.z"]);
    }
}
