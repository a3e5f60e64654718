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
use futures::stream::{LocalBoxStream, Stream, StreamExt};
use ros2_client::dds::rustdds::DomainParticipant;
use ros2_client::parameters::{ParameterDescriptor, raw};
use ros2_client::rcl_interfaces as rcl;
use ros2_client::service::{Server, ServiceMapping};
use ros2_client::{Message, Node, ParameterValue, Publisher, RmwRequestId};
use std::time::Duration;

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
    pub async fn serve(&self, node: &Node, replies: &Replies) {
        // Each stream lives as long as the loop: a receive future made
        // afresh in every select! can lose the wake-up of a request that
        // came while another branch ran.
        let mut list = std::pin::pin!(self.list.receive_request_stream());
        let mut get = std::pin::pin!(self.get.receive_request_stream());
        let mut get_types = std::pin::pin!(self.get_types.receive_request_stream());
        let mut describe_s = std::pin::pin!(self.describe.receive_request_stream());
        let mut set = std::pin::pin!(self.set.receive_request_stream());
        let mut set_atomically_s = std::pin::pin!(self.set_atomically.receive_request_stream());
        loop {
            tokio::select! {
                Some(Ok((id, q))) = list.next() => {
                    let result = list_names(&node.list_parameters(), &q.prefixes, q.depth);
                    let answer = rcl::ListParametersResponse { result };
                    replies.send(&self.list, "list_parameters", id, answer).await;
                }
                Some(Ok((id, q))) = get.next() => {
                    let values = q.names.iter().map(|n| raw_value(node, n)).collect();
                    let answer = rcl::GetParametersResponse { values };
                    replies.send(&self.get, "get_parameters", id, answer).await;
                }
                Some(Ok((id, q))) = get_types.next() => {
                    let values = q.names.iter().map(|n| raw_value(node, n).ptype).collect();
                    let answer = rcl::GetParameterTypesResponse { values };
                    replies.send(&self.get_types, "get_parameter_types", id, answer).await;
                }
                Some(Ok((id, q))) = describe_s.next() => {
                    let values = q.names.iter().map(|n| describe(node, n)).collect();
                    let answer = rcl::DescribeParametersResponse { values };
                    replies.send(&self.describe, "describe_parameters", id, answer).await;
                }
                Some(Ok((id, q))) = set.next() => {
                    let results = q
                        .parameter
                        .into_iter()
                        .map(|p| result(node.set_parameter(&p.name, p.value.into())))
                        .collect();
                    let answer = rcl::SetParametersResponse { results };
                    replies.send(&self.set, "set_parameters", id, answer).await;
                }
                Some(Ok((id, q))) = set_atomically_s.next() => {
                    let result = result(set_atomically(node, q.parameter));
                    let answer = rcl::SetParametersAtomicallyResponse { result };
                    replies.send(&self.set_atomically, "set_parameters_atomically", id, answer).await;
                }
                else => break,
            }
        }
    }
}

/// Sends the replies of the node's services. A client's response reader
/// can be discovered a little after its request arrives, and a reply sent
/// before then is lost (the topic is volatile): `ros2 lifecycle get` would
/// wait for ever. So a reply waits, at most [`Replies::WAIT`], until that
/// reader is known, as rmw_fastrtps_cpp's and rmw_cyclonedds_cpp's servers
/// do.
pub struct Replies {
    participant: DomainParticipant,
    /// The node's fully qualified name.
    fqn: String,
    /// Cyclone DDS's mapping: requests name the client's participant only.
    cyclone: bool,
    /// The (reply topic, client reader) pairs answered already.
    answered: std::cell::RefCell<std::collections::HashSet<(String, [u8; 16])>>,
}

impl Replies {
    pub const WAIT: Duration = Duration::from_millis(500);
    const MATCH_GRACE: Duration = Duration::from_millis(50);

    pub fn new(participant: DomainParticipant, node: &Node, mapping: ServiceMapping) -> Self {
        Replies {
            participant,
            fqn: node.fully_qualified_name(),
            cyclone: mapping == ServiceMapping::Cyclone,
            answered: Default::default(),
        }
    }

    /// Answers request `id` of `~/service`.
    pub async fn send<Q: Message + 'static, A: Message + 'static>(
        &self,
        server: &Server<Q, A>,
        service: &str,
        id: RmwRequestId,
        answer: A,
    ) {
        let topic = format!("rr{}/{service}Reply", self.fqn);
        // Whom the reply is for. A Fast DDS client names its response
        // reader in the request (its related sample identity); a client
        // that does not, and Cyclone DDS's header, give only the client's
        // participant (the GUID prefix's first 8 bytes, in every mapping).
        let gid = id.writer_gid.to_bytes16();
        let is_reader = |g: &[u8]| {
            self.participant.discovered_readers().iter().any(|r| {
                r.subscription_topic_data.topic_name == topic
                    && r.reader_proxy.remote_reader_guid.to_bytes()[..g.len()] == *g
            })
        };
        // Only a Fast DDS mapping's request can name a reader.
        let names_a_writer = || {
            self.participant
                .discovered_writers()
                .iter()
                .any(|w| w.writer_proxy.remote_writer_guid.to_bytes() == gid)
        };
        let whom: &[u8] = if self.cyclone || names_a_writer() {
            &gid[..8]
        } else {
            &gid
        };
        // A reader answered before is matched; a participant answered
        // before may have made a new reader for this request (rclpy and the
        // CI's Cyclone DDS peer make one per call), so it always waits.
        let mut key = [0u8; 16];
        key[..whom.len()].copy_from_slice(whom);
        let exact = whom.len() == 16;
        if !exact || !self.answered.borrow().contains(&(topic.clone(), key)) {
            let deadline = tokio::time::Instant::now() + Self::WAIT;
            while !is_reader(whom) && tokio::time::Instant::now() < deadline {
                tokio::time::sleep(Duration::from_millis(5)).await;
            }
            // A first reply to this reader: discovered is not yet matched
            // (the writer learns of the reader a moment after the discovery
            // database does), so it waits a little more.
            tokio::time::sleep(Self::MATCH_GRACE).await;
            let mut answered = self.answered.borrow_mut();
            if answered.len() >= 4096 {
                answered.clear(); // every `ros2` command is a new participant
            }
            if exact {
                answered.insert((topic.clone(), key));
            }
        }
        if let Err(e) = server.send_response(id, answer) {
            tracing::warn!("{}/{service} reply not sent: {e:?}", self.fqn);
        }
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
pub fn list_names(names: &[String], prefixes: &[String], depth: u64) -> rcl::ListParametersResult {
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

/// A request to the lifecycle services.
pub enum LifecycleRequest {
    ChangeState(RmwRequestId, lifecycle::Transition),
    GetState(RmwRequestId),
    AvailableStates(RmwRequestId),
    AvailableTransitions(RmwRequestId),
    TransitionGraph(RmwRequestId),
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

    /// Every request to the five services, as one stream (made once: see
    /// [`ParameterServices::serve`]). Undecodable requests are dropped.
    pub fn requests(&self) -> impl Stream<Item = LifecycleRequest> + Unpin + '_ {
        use LifecycleRequest as R;
        fn each<'a, Q: Message + 'static, A: Message + 'static>(
            server: &'a Server<Q, A>,
            make: impl Fn(RmwRequestId, Q) -> LifecycleRequest + 'a,
        ) -> LocalBoxStream<'a, LifecycleRequest> {
            server
                .receive_request_stream()
                .filter_map(move |r| std::future::ready(r.ok().map(|(id, q)| make(id, q))))
                .boxed_local()
        }
        futures::stream::select_all([
            each(&self.change_state, |id, q| R::ChangeState(id, q.transition)),
            each(&self.get_state, |id, _| R::GetState(id)),
            each(&self.get_available_states, |id, _| R::AvailableStates(id)),
            each(&self.get_available_transitions, |id, _| {
                R::AvailableTransitions(id)
            }),
            each(&self.get_transition_graph, |id, _| R::TransitionGraph(id)),
        ])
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
        let all = list_names(&names, &[], 0);
        assert_eq!(all.names, names);
        assert_eq!(all.prefixes, ["topics", "x.y"]);
        assert_eq!(list_names(&names, &[], 1).names, ["a"]);
        assert_eq!(
            list_names(&names, &[], 2).names,
            ["a", "topics.faces", "topics.light"]
        );
        let topics = list_names(&names, &["topics".into()], 0);
        assert_eq!(topics.names, ["topics.faces", "topics.light"]);
        assert_eq!(
            list_names(&names, &["topics".into()], 1).names,
            Vec::<String>::new()
        );
        assert_eq!(
            list_names(&names, &["x".into()], 2).names,
            Vec::<String>::new()
        );
        assert_eq!(list_names(&names, &["x".into()], 3).names, ["x.y.z"]);
    }
}
