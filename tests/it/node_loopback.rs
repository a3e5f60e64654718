//! The node over real DDS on this machine: test nodes in this process
//! publish sensor messages, read the node's outputs and call its parameter
//! services. Each test uses its own ROS domain (`domains.rs`) so they run side by side.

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

/// Ticks that fall behind are skipped and counted, never bunched: on a
/// paused clock, when the loop is held up 3.5 periods after the tick at
/// 0.5 s, the slot at 1.0 s runs once, late, the slots at 1.5 and 2.0 s are
/// skipped (and counted), and the next tick waits for 2.5 s.
#[test]
fn late_ticks_are_skipped_not_bunched() {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_time()
        .start_paused(true)
        .build()
        .unwrap();
    rt.block_on(async {
        // The node's own schedule (node::run ticks with it).
        let period = Duration::from_millis(500);
        let start = tokio::time::Instant::now();
        let mut ticker = Ticker::new(period);
        assert_eq!(ticker.tick().await, 0);
        assert_eq!(ticker.tick().await, 0);
        // The work of a tick takes 3.5 periods.
        tokio::time::advance(period * 7 / 2).await;
        assert_eq!(ticker.tick().await, 0, "the missed slot runs once, late");
        let ran_late_at = tokio::time::Instant::now();
        assert_eq!(ticker.tick().await, 2, "the slots passed are counted");
        assert!(
            tokio::time::Instant::now() - ran_late_at >= period / 4,
            "no burst: the next tick waited for its slot"
        );
        assert_eq!(tokio::time::Instant::now() - start, period * 5);
        assert_eq!(ticker.tick().await, 0);
    });
}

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

/// A peer of the other ROS 2 distribution (its `ros_discovery_info` in the
/// other Gid layout) cannot see the node: the node says so on /rosout,
/// naming the peer's nodes and the build that would match them.
#[test]
fn a_peer_of_another_distribution_is_named_in_the_log() {
    use mini_decision::ros::distro::{self, ParticipantEntities, layouts};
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
            let json = serde_json::json!({
                "gid": {"data": vec![9u8; if layouts::OTHER == "humble" { 24 } else { 16 }]},
                "node_entities_info_seq": [{
                    "node_namespace": "/",
                    "node_name": "face_detector",
                    "reader_gid_seq": [],
                    "writer_gid_seq": [],
                }],
            });
            let entry: ParticipantEntities<_> = serde_json::from_value(json).unwrap();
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
