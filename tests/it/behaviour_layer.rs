//! The node as a client of the behaviour layer's action, over real DDS: a
//! scripted behaviour layer serves `mini_decision_msgs/action/Behave`,
//! refuses one action, runs the others and finishes each late. The node
//! reports what ran, stops asking for the refused action, and its recording
//! replays to the same credited states.

use crate::domains;
use crate::node_loopback::{beside_node, config, name, options, reader, temp_dir};
use mini_decision::bag::recorder::RecorderConfig;
use mini_decision::bag::replay::{ReplayOptions, replay};
use mini_decision::bag::{InputTopics, read_inputs};
use mini_decision::decision::InputConfig;
use mini_decision::model::{Model, ModelConfig};
use mini_decision::msg::{
    self, ACTION_TYPE, BEHAVE_ACTION, BEHAVIOUR_TYPE, BehaveFeedback, BehaveGoal, BehaveResult,
    BehaviourReport, DIAGNOSTICS_TYPE, cdr,
};
use mini_decision::policy::onnx::OnnxPolicy;
use mini_decision::ros::dds::reliable_qos;
use mini_decision::ros::params::NodeConfig;
use ros2_client::action::{
    ActionServer, ActionServerQosPolicies, GetResultResponse, GoalId, GoalInfo, GoalStatusEnum,
    SendGoalResponse,
};
use ros2_client::action_msgs::{
    CancelGoalResponse, CancelGoalResponseEnum, GoalStatus, GoalStatusArray,
};
use ros2_client::qos::Durability;
use ros2_client::{ActionTypeName, Node, RmwRequestId, ServiceMapping};
use std::time::{Duration, Instant};
use tokio::time::sleep;

/// How long the scripted layer runs a behaviour before it ends it.
const RUNS_FOR: Duration = Duration::from_millis(500);

type Server = ActionServer<BehaveGoal, BehaveResult, BehaveFeedback>;

fn server(t: &mut Node) -> Server {
    let status = reliable_qos(1).durability(Durability::TransientLocal);
    let qos = ActionServerQosPolicies {
        goal_service: reliable_qos(10),
        result_service: reliable_qos(10),
        cancel_service: reliable_qos(10),
        feedback_publisher: reliable_qos(10),
        status_publisher: status,
    };
    t.create_action_server(
        ServiceMapping::Enhanced,
        &name("/mini/behaviour"),
        &ActionTypeName::new(BEHAVE_ACTION.0, BEHAVE_ACTION.1),
        qos,
    )
    .unwrap()
}

struct Goal {
    id: GoalId,
    action: u8,
    since: Instant,
    status: GoalStatusEnum,
    result_asked: Option<RmwRequestId>,
    result_sent: bool,
}

/// The script: refuses the first action it is asked for, accepts the
/// others (a new goal preempts the running one, which ends cancelled) and
/// succeeds each after `runs_for`.
struct Layer {
    refused: Option<u8>,
    goals: Vec<Goal>,
    runs_for: Duration,
}

impl Layer {
    fn step(&mut self, s: &Server) {
        let stamp = ros2_client::builtin_interfaces::Time::now();
        let mut changed = false;
        while let Ok(Some((req, g))) = s.receive_goal() {
            let refuse = *self.refused.get_or_insert(g.goal.action) == g.goal.action;
            s.send_goal_response(
                req,
                SendGoalResponse {
                    accepted: !refuse,
                    stamp,
                },
            )
            .unwrap();
            if refuse {
                continue;
            }
            for old in &mut self.goals {
                if old.status == GoalStatusEnum::Executing {
                    old.status = GoalStatusEnum::Canceled;
                }
            }
            self.goals.push(Goal {
                id: g.goal_id,
                action: g.goal.action,
                since: Instant::now(),
                status: GoalStatusEnum::Executing,
                result_asked: None,
                result_sent: false,
            });
            changed = true;
        }
        while let Ok(Some((req, r))) = s.receive_result_request() {
            if let Some(g) = self.goals.iter_mut().find(|g| g.id == r.goal_id) {
                g.result_asked = Some(req);
            }
        }
        // Cancels come with each new goal, which preempts anyway; each is
        // answered, as every action server does (the node's probes name a
        // goal that does not exist, and only the answer counts).
        while let Ok(Some((req, _))) = s.receive_cancel_request() {
            let answer = CancelGoalResponse {
                return_code: CancelGoalResponseEnum::UnknownGoal,
                goals_canceling: Vec::new(),
            };
            s.send_cancel_response(req, answer).unwrap();
        }
        for g in &mut self.goals {
            if g.status == GoalStatusEnum::Executing && g.since.elapsed() >= self.runs_for {
                g.status = GoalStatusEnum::Succeeded;
                changed = true;
            }
            if g.status != GoalStatusEnum::Executing
                && !g.result_sent
                && let Some(req) = g.result_asked
            {
                let message = format!("done with {}", g.action);
                let result = GetResultResponse {
                    status: g.status,
                    result: BehaveResult { message },
                };
                s.send_result(req, result).unwrap();
                g.result_sent = true;
            }
        }
        if changed {
            let status_list = self
                .goals
                .iter()
                .map(|g| GoalStatus {
                    goal_info: GoalInfo {
                        goal_id: g.id,
                        stamp,
                    },
                    status: g.status,
                })
                .collect();
            s.send_goal_statuses(GoalStatusArray { status_list })
                .unwrap();
        }
    }
}

#[test]
fn a_scripted_behaviour_layer_refuses_and_finishes_late_and_the_node_credits_what_ran() {
    let dir = temp_dir("behaviour");
    let rec = dir.join("rec");
    let mut cfg = config(&dir);
    cfg.behaviour_action = "mini/behaviour".into();
    let mut opts = options(cfg, domains::BEHAVIOUR_LAYER, None);
    opts.record = Some(RecorderConfig {
        dir: rec.clone(),
        max_bytes: 64 << 20,
        max_age: Duration::from_secs(3600),
    });
    let seen = std::sync::Arc::new(std::sync::Mutex::new((Vec::new(), Vec::new(), None)));
    let out = seen.clone();
    beside_node(opts, |mut t| async move {
        let s = server(&mut t);
        let reports = reader::<BehaviourReport>(&mut t, "/mini/decision/behaviour", BEHAVIOUR_TYPE);
        let commands = reader::<msg::ActionCommand>(&mut t, "/mini/decision/action", ACTION_TYPE);
        let mut layer = Layer {
            refused: None,
            goals: Vec::new(),
            runs_for: RUNS_FOR,
        };
        let started = Instant::now();
        while started.elapsed() < Duration::from_secs(6) {
            layer.step(&s);
            {
                let mut o = out.lock().unwrap();
                while let Ok(Some((r, _))) = reports.take() {
                    o.0.push(r);
                }
                while let Ok(Some((c, _))) = commands.take() {
                    o.1.push(c);
                }
                o.2 = layer.refused;
            }
            sleep(Duration::from_millis(10)).await;
        }
    });
    let (reports, commands, refused) = std::mem::take(&mut *seen.lock().unwrap());
    let refused = refused.expect("the layer was asked for something");
    let status = |st: u8| reports.iter().filter(move |r| r.status == st);
    // The refusal came back, once: the node did not ask again.
    let refusals: Vec<&BehaviourReport> = status(BehaviourReport::STATUS_REFUSED).collect();
    assert_eq!(refusals.len(), 1, "{reports:#?}");
    assert_eq!(refusals[0].action, refused);
    let after = commands
        .iter()
        .skip_while(|c| c.tick <= refusals[0].tick)
        .filter(|c| c.action == refused)
        .count();
    assert_eq!(
        after, 0,
        "the refused action was commanded again within 10 s"
    );
    // Others ran; some ended late by themselves, some were preempted.
    assert!(
        status(BehaviourReport::STATUS_RUNNING).count() >= 2,
        "{reports:#?}"
    );
    let finished: Vec<&BehaviourReport> = status(BehaviourReport::STATUS_FINISHED).collect();
    assert!(!finished.is_empty(), "{reports:#?}");
    // The layer's message, where its result came before its status.
    assert!(finished.iter().any(|r| r.message.starts_with("done with")));
    assert!(
        reports
            .iter()
            .all(|r| r.action != msg::ActionCommand::ACTION_NONE)
    );

    // The recording replays to the live node's credited states.
    let files: Vec<_> = std::fs::read_dir(&rec)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(files.len(), 1, "{files:?}");
    let bytes = std::fs::read(&files[0]).unwrap();
    let mut live = Vec::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        if m.channel.topic == "/mini/decision/state" {
            let s: msg::DecisionState = cdr::decode(&m.data).unwrap();
            live.push((s.tick, s.action, s.processes));
        }
    }
    let topics = InputTopics::from(&NodeConfig::default().topics);
    let bag = read_inputs(&files[0], &topics).unwrap();
    let recorded_reports = bag
        .messages
        .iter()
        .filter(|m| matches!(m.input, Some(mini_decision::decision::Input::Behaviour(_))))
        .count();
    assert_eq!(recorded_reports, reports.len());
    let mut replayed = Vec::new();
    replay(
        &bag,
        Model::new(ModelConfig::default()),
        Box::new(OnnxPolicy::shipped().unwrap()),
        InputConfig::default(),
        &ReplayOptions {
            tick_ns: 100_000_000,
            start_s: None,
            end_s: None,
        },
        |_, t| {
            replayed.push((t.state.tick, t.state.action, t.state.processes));
            Ok(())
        },
    )
    .unwrap();
    assert!(live.len() > 30, "{} ticks", live.len());
    assert_eq!(replayed, live);
    std::fs::remove_dir_all(dir).ok();
}

/// A layer that stops answering while a behaviour runs (hung, or killed
/// while its participant's lease still runs) is noticed within 2 s: the
/// goal is reported lost, `/diagnostics` says that no server is there and
/// that nothing runs, and a layer that answers again gets the current
/// decision within 2 s, without waiting for the decision to change.
#[test]
fn a_layer_that_stops_answering_is_lost_and_the_next_one_gets_the_decision_at_once() {
    const SILENT: Duration = Duration::from_secs(4);
    let dir = temp_dir("layer-dies");
    let mut cfg = config(&dir);
    cfg.behaviour_action = "mini/behaviour".into();
    cfg.diagnostics_period_s = 0.5;
    let opts = options(cfg, domains::LAYER_STOPS, None);
    type Seen = (
        Vec<(Duration, BehaviourReport)>,
        Vec<(Duration, msg::DiagnosticArray)>,
    );
    let seen = std::sync::Arc::new(std::sync::Mutex::new(Seen::default()));
    let first_goal_after_back = std::sync::Arc::new(std::sync::Mutex::new(None));
    let (out, first) = (seen.clone(), first_goal_after_back.clone());
    beside_node(opts, |mut t| async move {
        let s = server(&mut t);
        let reports = reader::<BehaviourReport>(&mut t, "/mini/decision/behaviour", BEHAVIOUR_TYPE);
        let diags = reader::<msg::DiagnosticArray>(&mut t, "/diagnostics", DIAGNOSTICS_TYPE);
        // Behaviours that never end by themselves: a goal runs when the
        // layer falls silent.
        let fresh = || Layer {
            refused: Some(u8::MAX),
            goals: Vec::new(),
            runs_for: Duration::from_secs(600),
        };
        let mut layer = fresh();
        let started = Instant::now();
        let back = Duration::from_secs(3) + SILENT;
        while started.elapsed() < back + Duration::from_secs(3) {
            let now = started.elapsed();
            if now < Duration::from_secs(3) {
                layer.step(&s);
            } else if now >= back {
                if first.lock().unwrap().is_none() && !layer.goals.is_empty() {
                    *first.lock().unwrap() = Some(now - back);
                }
                layer.step(&s);
            } else if !layer.goals.is_empty() {
                layer = fresh(); // the next layer knows nothing of the last
            }
            {
                let mut o = out.lock().unwrap();
                while let Ok(Some((r, _))) = reports.take() {
                    o.0.push((now, r));
                }
                while let Ok(Some((d, _))) = diags.take() {
                    o.1.push((now, d));
                }
            }
            sleep(Duration::from_millis(10)).await;
        }
    });
    let (reports, diags) = std::mem::take(&mut *seen.lock().unwrap());
    let silent = Duration::from_secs(3);
    let running_at_silence = reports
        .iter()
        .rfind(|(t, _)| *t < silent)
        .map(|(_, r)| r.clone());
    assert_eq!(
        running_at_silence.as_ref().map(|r| r.status),
        Some(BehaviourReport::STATUS_RUNNING),
        "{reports:#?}"
    );
    let lost = reports
        .iter()
        .find(|(t, r)| *t >= silent && r.status == BehaviourReport::STATUS_CANCELED)
        .unwrap_or_else(|| panic!("no lost report: {reports:#?}"));
    assert!(lost.1.message.starts_with("lost"), "{:?}", lost.1);
    assert!(
        lost.0 <= silent + Duration::from_secs(2),
        "lost {:?} after the layer fell silent",
        lost.0 - silent
    );
    let value = |d: &msg::DiagnosticArray, key: &str| {
        d.status[0]
            .values
            .iter()
            .find(|kv| kv.key == key)
            .map(|kv| kv.value.clone())
            .unwrap_or_default()
    };
    let gap: Vec<_> = diags
        .iter()
        .filter(|(t, _)| *t >= silent + Duration::from_secs(2) && *t < silent + SILENT)
        .collect();
    assert!(gap.len() >= 2, "{} diagnostics in the gap", gap.len());
    for (_, d) in &gap {
        assert_eq!(value(d, "behaviour_feedback"), "no server");
        assert_eq!(value(d, "behaviour_reported_running"), "");
    }
    let first = first_goal_after_back
        .lock()
        .unwrap()
        .expect("no goal for the next layer");
    assert!(
        first <= Duration::from_secs(2),
        "the next layer waited {first:?}"
    );
    assert!(
        reports
            .iter()
            .any(|(t, r)| *t >= silent + SILENT && r.status == BehaviourReport::STATUS_RUNNING),
        "{reports:#?}"
    );
    std::fs::remove_dir_all(dir).ok();
}
