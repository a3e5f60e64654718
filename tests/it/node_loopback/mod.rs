//! The node over real DDS on this machine: test nodes in this process
//! publish sensor messages, read the node's outputs and call its parameter
//! services. Each test uses its own ROS domain (`domains.rs`) so they run side by side.
//! This file holds the set-up the tests share; each module checks one side of the node.

use crate::domains;
use futures::StreamExt;
use mini_decision::clock::wall_ns;
use mini_decision::msg;
use mini_decision::msg::{
    ACTION_TYPE, AGENDA_TYPE, DIAGNOSTICS_TYPE, FACES_TYPE, LIGHT_TYPE, STATE_TYPE,
};
use mini_decision::policy::onnx::OnnxPolicy;
use mini_decision::ros::args::RosArgs;
use mini_decision::ros::dds::{
    self, DiscoveryRange, advertise, latched_qos, reliable_qos, sensor_qos, subscribe,
};
use mini_decision::ros::node::{self, NODE_NAME, RunOptions, RunSummary};
use mini_decision::ros::params::NodeConfig;
use mini_decision::ros::ticker::Ticker;
use ros2_client::qos::{Durability, History, QosProfile, WhenFull};
use ros2_client::rcl_interfaces::{
    GetParametersRequest, GetParametersResponse, SetParametersRequest, SetParametersResponse,
};
use ros2_client::{
    Name, Node, NodeName, NodeOptions, Parameter, ParameterValue, ServiceMapping, ServiceTypeName,
};
use std::path::{Path, PathBuf};
use std::time::Duration;
use tokio::sync::watch;
use tokio::time::{sleep, timeout};

mod faults;
mod lifecycle;
mod parameters;
mod recording;
mod services;
mod ticks;
mod topics;

pub(crate) fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mini-loopback-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

pub(crate) fn config(dir: &Path) -> NodeConfig {
    NodeConfig {
        tick_period_s: 0.1,
        // A loaded test machine can deschedule a tick for milliseconds; the
        // deadline's own behaviour is tested in tests/it/decision.rs, and these
        // tests must not depend on the scheduler.
        inference_deadline_ms: 1000.0,
        state_file: dir.join("state.json").display().to_string(),
        models_dir: dir.join("models").display().to_string(),
        ..NodeConfig::default()
    }
}

pub(crate) fn options(cfg: NodeConfig, domain_id: u16, max_ticks: Option<u64>) -> RunOptions {
    RunOptions {
        config: cfg,
        ros: RosArgs::default(),
        domain_id,
        discovery: DiscoveryRange::Localhost,
        rmw_implementation: None,
        max_ticks,
        status_line: false,
        record: None,
    }
}

fn tester(domain_id: u16) -> Node {
    dds::context(domain_id, DiscoveryRange::Localhost)
        .unwrap()
        .new_node(
            NodeName::new("/", "tester").unwrap(),
            NodeOptions::new()
                .enable_rosout(false)
                .start_parameter_services(false),
        )
        .unwrap()
}

/// Runs the node with `opts` beside `test`, which gets a tester node on the
/// same domain; the node stops when the test ends. Returns its summary.
pub(crate) fn beside_node<F, Fut>(opts: RunOptions, test: F) -> RunSummary
where
    F: FnOnce(Node) -> Fut,
    Fut: std::future::Future<Output = ()>,
{
    let domain = opts.domain_id;
    runtime().block_on(async {
        let (stop, mut stopped) = watch::channel(false);
        let node = node::run(opts, async move {
            let _ = stopped.wait_for(|s| *s).await;
        });
        let test = async {
            test(tester(domain)).await;
            let _ = stop.send(true);
        };
        let (summary, ()) = tokio::join!(node, test);
        summary.unwrap()
    })
}

pub(crate) fn name(n: &str) -> Name {
    Name::parse(n).unwrap()
}

/// A reliable reader of `topic` (depth 10), as the node's outputs are read.
pub(crate) fn reader<D: serde::de::DeserializeOwned + 'static>(
    t: &mut Node,
    topic: &str,
    ty: (&str, &str),
) -> ros2_client::Subscription<D> {
    subscribe::<D>(t, &name(topic), ty, reliable_qos(10)).unwrap()
}

/// A sensor-data writer of `topic`, as a driver publishes.
fn writer<D: serde::Serialize>(
    t: &mut Node,
    topic: &str,
    ty: (&str, &str),
) -> ros2_client::Publisher<D> {
    advertise::<D>(t, &name(topic), ty, sensor_qos()).unwrap()
}

/// A behaviour layer's transient-local reader of the commands.
fn latched_reader(t: &mut Node, topic: &str) -> ros2_client::Subscription<msg::ActionCommand> {
    subscribe::<msg::ActionCommand>(t, &name(topic), ACTION_TYPE, latched_qos()).unwrap()
}

/// A client of `node`'s parameter service `service` (type `ty`), in the
/// mapping `ros2 param` uses on Fast DDS.
fn param_client<
    Req: ros2_client::Message + Clone + 'static,
    Resp: ros2_client::Message + 'static,
>(
    t: &mut Node,
    node: &str,
    service: &str,
    ty: &str,
) -> ros2_client::service::Client<Req, Resp> {
    mapped_client(
        t,
        ServiceMapping::Enhanced,
        node,
        "rcl_interfaces",
        service,
        ty,
    )
}

/// A client of `node`'s service `service` (type `pkg/ty`) in `mapping`.
fn mapped_client<
    Req: ros2_client::Message + Clone + 'static,
    Resp: ros2_client::Message + 'static,
>(
    t: &mut Node,
    mapping: ServiceMapping,
    node: &str,
    pkg: &str,
    service: &str,
    ty: &str,
) -> ros2_client::service::Client<Req, Resp> {
    t.create_client::<Req, Resp>(
        mapping,
        &Name::new(node, service).unwrap(),
        &ServiceTypeName::new(pkg, ty),
        reliable_qos(10),
        reliable_qos(10),
    )
    .unwrap()
}

/// The node's log, as `ros2 topic echo /rosout` reads it.
fn rosout_reader(t: &mut Node) -> ros2_client::Subscription<ros2_client::log::Log> {
    subscribe::<ros2_client::log::Log>(
        t,
        &name("/rosout"),
        ("rcl_interfaces", "Log"),
        QosProfile::subscription_default()
            .reliability_reliable(WhenFull::DEFAULT)
            .durability(Durability::TransientLocal)
            .history(History::KeepLast { depth: 100 }),
    )
    .unwrap()
}

/// The first /rosout entry that contains `needle`, or the test fails
/// within 20 s.
async fn logged(
    rosout: &ros2_client::Subscription<ros2_client::log::Log>,
    needle: &str,
) -> ros2_client::log::Log {
    timeout(Duration::from_secs(20), async {
        loop {
            let (log, _) = rosout.async_take().await.unwrap();
            if log.msg.contains(needle) {
                return log;
            }
        }
    })
    .await
    .unwrap_or_else(|_| panic!("/rosout never said {needle:?}"))
}

fn runtime() -> tokio::runtime::Runtime {
    tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap()
}

fn face_msg(score: f64) -> msg::Detection2DArray {
    msg::Detection2DArray {
        header: msg::Header::at(wall_ns(), "camera"),
        detections: vec![msg::Detection2D::face(score)],
    }
}

async fn set_param(
    t: &Node,
    client: &ros2_client::service::Client<SetParametersRequest, SetParametersResponse>,
    name: &str,
    value: &str,
) -> (bool, String) {
    set_value(t, client, name, ParameterValue::String(value.into())).await
}

async fn set_value(
    t: &Node,
    client: &ros2_client::service::Client<SetParametersRequest, SetParametersResponse>,
    name: &str,
    value: ParameterValue,
) -> (bool, String) {
    let req = SetParametersRequest {
        parameter: vec![
            Parameter {
                name: name.into(),
                value,
            }
            .into(),
        ],
    };
    let resp = call(t, client, req).await;
    let r = &resp.results[0];
    (r.successful, r.reason.clone())
}

/// The first state of a tick that started at or after `ns`.
async fn first_state_after<S>(states: &mut S, ns: i64) -> msg::DecisionState
where
    S: futures::Stream<
            Item = ros2_client::ReadResult<(msg::DecisionState, ros2_client::MessageInfo)>,
        > + Unpin,
{
    loop {
        let (s, _) = states.next().await.unwrap().unwrap();
        if s.header.stamp.as_nanos() >= ns {
            return s;
        }
    }
}

/// [`first_state_after`], or the test fails within 10 s.
async fn next_state_after<S>(states: &mut S, ns: i64) -> msg::DecisionState
where
    S: futures::Stream<
            Item = ros2_client::ReadResult<(msg::DecisionState, ros2_client::MessageInfo)>,
        > + Unpin,
{
    timeout(Duration::from_secs(10), first_state_after(states, ns))
        .await
        .expect("the node publishes its state")
}

async fn get_param(
    t: &Node,
    client: &ros2_client::service::Client<GetParametersRequest, GetParametersResponse>,
    name: &str,
) -> ParameterValue {
    let req = GetParametersRequest {
        names: vec![name.into()],
    };
    call(t, client, req).await.values[0].clone().into()
}

/// Reads states until `want` decides; returns that tick.
async fn until_policy<S>(states: &mut S, want: &str) -> u64
where
    S: futures::Stream<
            Item = ros2_client::ReadResult<(msg::DecisionState, ros2_client::MessageInfo)>,
        > + Unpin,
{
    loop {
        let (s, _) = states.next().await.unwrap().unwrap();
        if s.policy_id == want {
            return s.tick;
        }
    }
}

/// A service call: `req` sent until an answer comes (at most 20 s). A
/// request sent before the server has matched the client is not
/// delivered, and ros2-client's `wait_for_service` at times never sees the
/// match, so the call does not rely on it alone.
async fn call<Req: ros2_client::Message + Clone + 'static, Resp: ros2_client::Message + 'static>(
    t: &Node,
    client: &ros2_client::service::Client<Req, Resp>,
    req: Req,
) -> Resp {
    let _ = timeout(Duration::from_secs(2), client.wait_for_service(t)).await;
    let deadline = tokio::time::Instant::now() + Duration::from_secs(20);
    while tokio::time::Instant::now() < deadline {
        let id = client.async_send_request(req.clone()).await.unwrap();
        if let Ok(answer) = timeout(Duration::from_secs(1), client.async_receive_response(id)).await
        {
            return answer.unwrap();
        }
    }
    panic!("the service did not answer within 20 s")
}
