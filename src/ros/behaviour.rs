//! The behaviour layer's action: with `behaviour_action` set, the node is a
//! client of `mini_decision_msgs/action/Behave` under that name. Each new
//! command goes out as a goal, and the goal it replaces is cancelled; what
//! the server answers (accepted or not, then the goal's status) becomes a
//! [`BehaviourReport`] that the decision loop credits (`decision::feedback`).
//!
//! Everything is polled once per tick, just before it: the loop credits
//! behaviours by the step, so an answer seen sooner would change nothing.
//! Goals wait until the server is on the graph (a goal sent before would be
//! lost); a goal it does not answer within [`ANSWER_WITHIN`] counts as
//! refused. Results are asked for as soon as a goal is accepted: servers
//! answer them when the goal ends, and ros2-client's only then publish
//! the end.
//!
//! A layer that dies (killed, not shut down) stays on the graph until its
//! participant's lease runs out, 20 s on Fast DDS, and its goals' statuses
//! simply stop. So while a goal runs the client asks the server, every
//! tick, to cancel a goal that does not exist: every action server answers
//! that at once (`ERROR_UNKNOWN_GOAL_ID`) and nothing is cancelled. No
//! answer for [`LOST_AFTER`] means the layer is gone: its goals are
//! reported cancelled, and the probes go on each tick until a server
//! answers again, which then gets the current decision at once. A goal
//! left unanswered while the probes are too was sent to a layer that is
//! gone, not refused by it.

use crate::msg::{ActionCommand, BehaveFeedback, BehaveGoal, BehaveResult, BehaviourReport};
use crate::ros::dds::reliable_qos;
use anyhow::Result;
use ros2_client::RmwRequestId;
use ros2_client::action::{ActionClient, ActionClientQosPolicies, GoalId, GoalStatusEnum};
use ros2_client::service::ServiceMapping;
use ros2_client::{ActionTypeName, Name, Node};
use std::time::{Duration, Instant};

impl ros2_client::Message for BehaveGoal {}
impl ros2_client::Message for BehaveResult {}
impl ros2_client::Message for BehaveFeedback {}

/// Longest a goal waits for the server's answer before it counts as
/// refused.
pub const ANSWER_WITHIN: Duration = Duration::from_secs(2);

/// Longest a running goal's server may leave a probe unanswered before it
/// counts as gone.
pub const LOST_AFTER: Duration = Duration::from_millis(900);

/// Goals kept waiting for their end: a server that never ends replaced
/// goals must not grow the list for the life of the node.
const GOALS_KEPT: usize = 16;

struct Goal {
    id: GoalId,
    /// The goal request, until answered.
    request: Option<RmwRequestId>,
    /// The result request, once accepted.
    result: Option<RmwRequestId>,
    cmd: ActionCommand,
    sent: Instant,
    /// The last status reported for it (0 before any).
    reported: u8,
}

pub struct BehaviourClient {
    client: ActionClient<BehaveGoal, BehaveResult, BehaveFeedback>,
    participant: ros2_client::dds::rustdds::DomainParticipant,
    /// The goal service's DDS topics, to see the server on the graph.
    request_topic: String,
    reply_topic: String,
    /// The action's resolved name.
    pub name: String,
    /// The server was seen (on two polls in a row: the discovery that
    /// lists it may run just ahead of our writer's match with it).
    pub ready: bool,
    seen: bool,
    /// Goals sent and not ended, the current one last.
    goals: Vec<Goal>,
    /// The latest command, while no server has been seen (or since the
    /// server was lost).
    unsent: Option<ActionCommand>,
    /// The first probe not yet answered, when it was sent.
    probing_since: Option<Instant>,
    /// The server stopped answering, at this time: probes go on each poll.
    lost: Option<Instant>,
}

/// A change in the server's presence, seen by a poll.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Presence {
    /// Seen on the graph for the first time.
    Found,
    /// Stopped answering for this long while a goal ran.
    Lost(Duration),
    /// Answers again, this long after it was lost.
    Back(Duration),
}

/// The report of `cmd` with `status`.
fn report(cmd: &ActionCommand, status: u8, message: String) -> BehaviourReport {
    BehaviourReport {
        header: cmd.header.clone(),
        tick: cmd.tick,
        action: cmd.action,
        action_name: cmd.action_name.clone(),
        status,
        message,
    }
}

impl BehaviourClient {
    /// A client of the action `name` (resolved: absolute).
    pub fn new(
        node: &mut Node,
        participant: ros2_client::dds::rustdds::DomainParticipant,
        name: &str,
        mapping: ServiceMapping,
    ) -> Result<Self> {
        let parsed =
            Name::parse(name).map_err(|e| anyhow::anyhow!("behaviour action {name}: {e:?}"))?;
        let (pkg, ty) = crate::msg::BEHAVE_ACTION;
        // rclpy's defaults: services and feedback reliable and volatile, the
        // status reliable and transient local with the latest array.
        let status = reliable_qos(1).durability(ros2_client::qos::Durability::TransientLocal);
        let qos = ActionClientQosPolicies {
            goal_service: reliable_qos(10),
            result_service: reliable_qos(10),
            cancel_service: reliable_qos(10),
            feedback_subscription: reliable_qos(10),
            status_subscription: status,
        };
        let client = node
            .create_action_client(mapping, &parsed, &ActionTypeName::new(pkg, ty), qos)
            .map_err(|e| anyhow::anyhow!("behaviour action client {name}: {e:?}"))?;
        Ok(BehaviourClient {
            client,
            participant,
            request_topic: format!("rq{name}/_action/send_goalRequest"),
            reply_topic: format!("rr{name}/_action/send_goalReply"),
            name: name.to_string(),
            ready: false,
            seen: false,
            goals: Vec::new(),
            unsent: None,
            probing_since: None,
            lost: None,
        })
    }

    /// Whether a server of the action is on the graph.
    fn server_seen(&self) -> bool {
        let reads = self
            .participant
            .discovered_readers()
            .iter()
            .any(|r| r.subscription_topic_data.topic_name() == &self.request_topic);
        reads
            && self
                .participant
                .discovered_writers()
                .iter()
                .any(|w| w.publication_topic_data.topic_name == self.reply_topic)
    }

    /// A new command: sent as a goal (once a server is seen), and the goal
    /// it replaces cancelled.
    pub fn command(&mut self, cmd: &ActionCommand) {
        if let Some(old) = self.goals.last()
            && let Err(e) = self.client.cancel_goal(old.id)
        {
            tracing::warn!("behaviour action {}: cancel not sent: {e:?}", self.name);
        }
        if cmd.action == ActionCommand::ACTION_NONE {
            self.unsent = None;
            return;
        }
        if !self.ready {
            self.unsent = Some(cmd.clone());
            return;
        }
        let goal = BehaveGoal {
            action: cmd.action,
            action_name: cmd.action_name.clone(),
            tick: cmd.tick,
            agenda_id: cmd.agenda_id.clone(),
        };
        match self.client.send_goal(goal) {
            Ok((request, id)) => {
                if self.goals.len() >= GOALS_KEPT {
                    self.goals.remove(0);
                }
                self.goals.push(Goal {
                    id,
                    request: Some(request),
                    result: None,
                    cmd: cmd.clone(),
                    sent: Instant::now(),
                    reported: 0,
                });
            }
            Err(e) => tracing::warn!("behaviour action {}: goal not sent: {e:?}", self.name),
        }
    }

    /// What the server said since the last poll, as reports in the order
    /// it said it, and a change in its presence.
    pub fn poll(&mut self) -> (Vec<BehaviourReport>, Option<Presence>) {
        let mut out = Vec::new();
        let mut presence = None;
        if !self.ready && self.lost.is_none() {
            let seen = self.server_seen();
            if seen && self.seen {
                presence = Some(Presence::Found);
                self.serve_unsent();
            }
            self.seen = seen;
        }
        let answered = self.cancel_answers();
        if let Some(since) = self.lost
            && answered
        {
            self.lost = None;
            presence = Some(Presence::Back(since.elapsed()));
            self.serve_unsent();
        }
        self.answers(&mut out);
        // Results before statuses: an end that both tell comes with the
        // layer's message.
        self.results(&mut out);
        self.statuses(&mut out);
        self.unanswered(&mut out);
        if let Some(silent) = self.liveness() {
            presence = Some(Presence::Lost(silent));
            self.lose(&mut out);
        }
        (out, presence)
    }

    /// A server is there (found, or back): the command that waited for
    /// one goes out at once.
    fn serve_unsent(&mut self) {
        self.ready = true;
        if let Some(cmd) = self.unsent.take() {
            self.command(&cmd);
        }
    }

    /// Whether the server answered a cancel request (a probe or a real
    /// one) since the last poll.
    fn cancel_answers(&mut self) -> bool {
        let mut any = false;
        loop {
            match self.client.cancel_client().receive_response() {
                Ok(Some(_)) => any = true,
                Ok(None) => break,
                Err(e) => {
                    tracing::debug!(
                        "behaviour action {}: unreadable cancel answer: {e:?}",
                        self.name
                    );
                }
            }
        }
        if any {
            self.probing_since = None;
        }
        any
    }

    /// Sends this poll's probe, while a goal runs or the server is lost;
    /// how long the server has been silent, when that makes it lost.
    fn liveness(&mut self) -> Option<Duration> {
        let busy = self
            .goals
            .iter()
            .any(|g| g.reported == BehaviourReport::STATUS_RUNNING || g.request.is_some());
        if !(busy || self.lost.is_some()) {
            self.probing_since = None;
            return None;
        }
        // A goal id that names no goal: the server answers, and cancels
        // nothing.
        if let Err(e) = self.client.cancel_goal(GoalId::new_random()) {
            tracing::debug!("behaviour action {}: probe not sent: {e:?}", self.name);
        }
        let since = *self.probing_since.get_or_insert_with(Instant::now);
        let silent = since.elapsed();
        (self.lost.is_none() && silent > LOST_AFTER).then_some(silent)
    }

    /// The server is gone: its goals end, reported cancelled (they ran
    /// until it went), and the current command waits for a server that
    /// answers.
    fn lose(&mut self, out: &mut Vec<BehaviourReport>) {
        self.lost = Some(Instant::now());
        self.ready = false;
        for g in self.goals.drain(..) {
            if g.reported == BehaviourReport::STATUS_RUNNING {
                out.push(report(
                    &g.cmd,
                    BehaviourReport::STATUS_CANCELED,
                    format!("lost: {} stopped answering", self.name),
                ));
            }
            self.unsent = Some(g.cmd);
        }
    }

    /// The goal service's answers: accepted (running) or refused.
    fn answers(&mut self, out: &mut Vec<BehaviourReport>) {
        loop {
            let (request, answer) = match self.client.goal_client().receive_response() {
                Ok(Some(r)) => r,
                Ok(None) => break,
                Err(e) => {
                    tracing::debug!("behaviour action {}: unreadable answer: {e:?}", self.name);
                    continue;
                }
            };
            let Some(k) = self.goals.iter().position(|g| g.request == Some(request)) else {
                continue;
            };
            let g = &mut self.goals[k];
            g.request = None;
            if answer.accepted {
                // A server answers the result once the goal ends (and
                // ros2-client's publishes the end only then).
                match self.client.request_result(g.id) {
                    Ok(r) => g.result = Some(r),
                    Err(e) => tracing::warn!("behaviour action: result not asked: {e:?}"),
                }
                if g.reported == 0 {
                    g.reported = BehaviourReport::STATUS_RUNNING;
                    out.push(report(&g.cmd, g.reported, String::new()));
                }
            } else {
                out.push(report(
                    &g.cmd,
                    BehaviourReport::STATUS_REFUSED,
                    "the behaviour layer refused the goal".into(),
                ));
                self.goals.remove(k);
            }
        }
    }

    /// The goals' statuses: running, then finished, aborted or cancelled.
    fn statuses(&mut self, out: &mut Vec<BehaviourReport>) {
        while let Ok(Some(array)) = self.client.receive_status() {
            for s in array.status_list {
                if let Some(k) = self.goals.iter().position(|g| g.id == s.goal_info.goal_id) {
                    self.status(k, s.status, String::new(), out);
                }
            }
        }
        while let Ok(Some(f)) = self.client.feedback_subscription().take() {
            tracing::debug!("behaviour: {}", f.0.feedback.phase);
        }
    }

    /// The results of ended goals, with the layer's message.
    fn results(&mut self, out: &mut Vec<BehaviourReport>) {
        loop {
            let (request, r) = match self.client.result_client().receive_response() {
                Ok(Some(r)) => r,
                Ok(None) => break,
                Err(e) => {
                    tracing::debug!("behaviour action {}: unreadable result: {e:?}", self.name);
                    continue;
                }
            };
            if let Some(k) = self.goals.iter().position(|g| g.result == Some(request)) {
                self.status(k, r.status, r.result.message, out);
            }
        }
    }

    /// Goal `k`'s status as the server gave it: reported when it changed,
    /// and the goal forgotten once it ended.
    fn status(
        &mut self,
        k: usize,
        status: GoalStatusEnum,
        message: String,
        out: &mut Vec<BehaviourReport>,
    ) {
        let current = k + 1 == self.goals.len();
        let status = match status {
            GoalStatusEnum::Accepted | GoalStatusEnum::Executing => BehaviourReport::STATUS_RUNNING,
            GoalStatusEnum::Succeeded => BehaviourReport::STATUS_FINISHED,
            // A goal the node replaced ended because it was replaced,
            // whatever status the server gave it.
            GoalStatusEnum::Aborted if current => BehaviourReport::STATUS_ABORTED,
            GoalStatusEnum::Aborted | GoalStatusEnum::Canceled => BehaviourReport::STATUS_CANCELED,
            GoalStatusEnum::Unknown | GoalStatusEnum::Canceling => return,
        };
        let g = &mut self.goals[k];
        if g.reported == status {
            return;
        }
        g.reported = status;
        out.push(report(&g.cmd, status, message));
        if status != BehaviourReport::STATUS_RUNNING {
            self.goals.remove(k);
        }
    }

    /// Goals the server never answered while it answered probes: refused.
    fn unanswered(&mut self, out: &mut Vec<BehaviourReport>) {
        if self.probing_since.is_some() {
            return;
        }
        let name = &self.name;
        self.goals.retain(|g| {
            let late = g.reported == 0 && g.sent.elapsed() > ANSWER_WITHIN;
            if late {
                out.push(report(
                    &g.cmd,
                    BehaviourReport::STATUS_REFUSED,
                    format!("no answer from {name} within {} s", ANSWER_WITHIN.as_secs()),
                ));
            }
            !late
        });
    }
}
