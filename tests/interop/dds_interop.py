"""A non-Rust ROS 2 peer: Eclipse Cyclone DDS (Python binding) speaks to
`mini-decision node` with ROS 2's DDS type names on `rt/` topics, as rclcpp
and rclpy nodes do. It publishes faces and illuminance, and checks that the
node decoded them (DecisionState) and that its ActionCommand decodes here,
including the latched command a late subscriber receives. Then it sets the
node's `policy_path` parameter as `ros2 param set` does on Fast DDS (ROS 2's
default middleware: the request on `rq/mini_decision/set_parametersRequest`,
no header in the payload, the reply on `rr/...Reply`): a missing file is
refused with its reason and changes nothing, a valid one swaps in. Last, the
lifecycle, as `ros2 lifecycle` drives it on Fast DDS: active, then deactivate
(ACTION_NONE reaches the command topic) and activate again.

    ROS_DOMAIN_ID=N python dds_interop.py [SWAP_TO.onnx]   # node running on domain N
"""

import hashlib

import os
import sys
import time
from dataclasses import dataclass, field

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
import cyclonedds.idl.types as t
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration


@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: t.int32
    nanosec: t.uint32


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time
    frame_id: str


@dataclass
class Illuminance(IdlStruct, typename="sensor_msgs::msg::dds_::Illuminance_"):
    header: Header
    illuminance: t.float64
    variance: t.float64


@dataclass
class Point2D(IdlStruct, typename="vision_msgs::msg::dds_::Point2D_"):
    x: t.float64
    y: t.float64


@dataclass
class Pose2D(IdlStruct, typename="vision_msgs::msg::dds_::Pose2D_"):
    position: Point2D
    theta: t.float64


@dataclass
class BoundingBox2D(IdlStruct, typename="vision_msgs::msg::dds_::BoundingBox2D_"):
    center: Pose2D
    size_x: t.float64
    size_y: t.float64


@dataclass
class Point(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    x: t.float64
    y: t.float64
    z: t.float64


@dataclass
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: t.float64
    y: t.float64
    z: t.float64
    w: t.float64


@dataclass
class Pose(IdlStruct, typename="geometry_msgs::msg::dds_::Pose_"):
    position: Point
    orientation: Quaternion


@dataclass
class PoseWithCovariance(IdlStruct, typename="geometry_msgs::msg::dds_::PoseWithCovariance_"):
    pose: Pose
    covariance: t.array[t.float64, 36]


@dataclass
class ObjectHypothesis(IdlStruct, typename="vision_msgs::msg::dds_::ObjectHypothesis_"):
    class_id: str
    score: t.float64


@dataclass
class ObjectHypothesisWithPose(
    IdlStruct, typename="vision_msgs::msg::dds_::ObjectHypothesisWithPose_"
):
    hypothesis: ObjectHypothesis
    pose: PoseWithCovariance


@dataclass
class Detection2D(IdlStruct, typename="vision_msgs::msg::dds_::Detection2D_"):
    header: Header
    results: t.sequence[ObjectHypothesisWithPose]
    bbox: BoundingBox2D
    id: str


@dataclass
class Detection2DArray(IdlStruct, typename="vision_msgs::msg::dds_::Detection2DArray_"):
    header: Header
    detections: t.sequence[Detection2D]


@dataclass
class ActionCommand(IdlStruct, typename="mini_decision_msgs::msg::dds_::ActionCommand_"):
    header: Header
    action: t.uint8
    action_name: str
    tick: t.uint64
    action_values: t.sequence[t.float32]
    policy_id: str
    fallback: bool
    agenda_id: str
    agenda_kind: t.uint8
    agenda_priority: t.uint8
    agenda_text: str


@dataclass
class DecisionState(IdlStruct, typename="mini_decision_msgs::msg::dds_::DecisionState_"):
    header: Header
    tick: t.uint64
    processes: t.array[t.float64, 7]
    deficits: t.array[t.float64, 7]
    motivations: t.array[t.float64, 7]
    dominant_motivation: t.uint8
    light: t.float64
    user: t.float64
    agenda_kind: t.uint8
    agenda_priority: t.uint8
    agenda_queued: t.uint32
    physiological_wellbeing: t.float64
    social_reward: t.float64
    social_wellbeing: t.float64
    action: t.uint8
    action_name: str
    policy_id: str
    fallback: bool
    shadow_policy_id: str
    shadow_action: t.uint8
    shadow_agreement: t.float64
    face_stale: bool
    light_stale: bool
    ticks_skipped: t.uint64
    policy_faults: t.uint64
    inputs_rejected: t.uint64


@dataclass
class ParameterValue(IdlStruct, typename="rcl_interfaces::msg::dds_::ParameterValue_"):
    type: t.uint8
    bool_value: bool = False
    integer_value: t.int64 = 0
    double_value: t.float64 = 0.0
    string_value: str = ""
    byte_array_value: t.sequence[t.uint8] = field(default_factory=list)
    bool_array_value: t.sequence[bool] = field(default_factory=list)
    integer_array_value: t.sequence[t.int64] = field(default_factory=list)
    double_array_value: t.sequence[t.float64] = field(default_factory=list)
    string_array_value: t.sequence[str] = field(default_factory=list)


@dataclass
class Parameter(IdlStruct, typename="rcl_interfaces::msg::dds_::Parameter_"):
    name: str
    value: ParameterValue


@dataclass
class SetParametersRequest(IdlStruct, typename="rcl_interfaces::srv::dds_::SetParameters_Request_"):
    parameters: t.sequence[Parameter]


@dataclass
class SetParametersResult(IdlStruct, typename="rcl_interfaces::msg::dds_::SetParametersResult_"):
    successful: bool
    reason: str


@dataclass
class SetParametersResponse(IdlStruct, typename="rcl_interfaces::srv::dds_::SetParameters_Response_"):
    results: t.sequence[SetParametersResult]


PARAMETER_STRING = 4

@dataclass
class LifecycleState(IdlStruct, typename="lifecycle_msgs::msg::dds_::State_"):
    id: t.uint8
    label: str


@dataclass
class LifecycleTransition(IdlStruct, typename="lifecycle_msgs::msg::dds_::Transition_"):
    id: t.uint8
    label: str


@dataclass
class GetStateRequest(IdlStruct, typename="lifecycle_msgs::srv::dds_::GetState_Request_"):
    structure_needs_at_least_one_member: t.uint8 = 0


@dataclass
class GetStateResponse(IdlStruct, typename="lifecycle_msgs::srv::dds_::GetState_Response_"):
    current_state: LifecycleState


@dataclass
class ChangeStateRequest(IdlStruct, typename="lifecycle_msgs::srv::dds_::ChangeState_Request_"):
    transition: LifecycleTransition


@dataclass
class ChangeStateResponse(IdlStruct, typename="lifecycle_msgs::srv::dds_::ChangeState_Response_"):
    success: bool


# ActionCommand's ACTION_ constants: 0 is no action.
ACTIONS = ["none", "sleep", "wait", "play_with_user", "play_alone", "talk", "meditate",
           "request_affect", "call_user", "planned_activity", "tell_reminder"]


def stamp():
    ns = time.time_ns()
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def face(score):
    hyp = ObjectHypothesisWithPose(
        hypothesis=ObjectHypothesis(class_id="face", score=score),
        pose=PoseWithCovariance(
            pose=Pose(position=Point(0, 0, 0), orientation=Quaternion(0, 0, 0, 1)),
            covariance=[0.0] * 36,
        ),
    )
    bbox = BoundingBox2D(center=Pose2D(position=Point2D(320, 240), theta=0.0), size_x=120, size_y=150)
    return Detection2D(header=Header(stamp(), "camera"), results=[hyp], bbox=bbox, id="user")


def main():
    domain = int(os.environ.get("ROS_DOMAIN_ID", "0"))
    dp = DomainParticipant(domain)
    best_effort = Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(5))
    reliable = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.History.KeepLast(10))
    # A behaviour layer that must see a dead node asks for a liveliness lease:
    # it matches only a writer that offers one at least as short (the node
    # offers 2 s), and its liveliness-changed event then fires on a death.
    latched = Qos(
        Policy.Reliability.Reliable(duration(seconds=1)),
        Policy.Durability.TransientLocal,
        Policy.History.KeepLast(1),
        Policy.Liveliness.Automatic(duration(seconds=3)),
    )
    faces = DataWriter(dp, Topic(dp, "rt/mini/faces", Detection2DArray), best_effort)
    light = DataWriter(dp, Topic(dp, "rt/mini/light", Illuminance), best_effort)
    states = DataReader(dp, Topic(dp, "rt/mini/decision/state", DecisionState), reliable)
    action_topic = Topic(dp, "rt/mini/decision/action", ActionCommand)

    deadline = time.time() + 30
    seen = None
    while time.time() < deadline:
        faces.write(Detection2DArray(header=Header(stamp(), "camera"), detections=[face(0.95)]))
        light.write(Illuminance(header=Header(stamp(), "light"), illuminance=400.0, variance=0.0))
        for s in states.take(N=10):
            seen = s
        if seen is not None and seen.user > 20.0 and seen.light == 80.0:
            break
        time.sleep(0.05)
    if seen is None:
        sys.exit("no DecisionState from the node: is it running on domain %d?" % domain)
    if not (seen.user > 20.0 and seen.light == 80.0):
        sys.exit("the node did not take our inputs: user %.1f light %.1f" % (seen.user, seen.light))
    print("DecisionState tick %d: user %.1f, light %.1f, action %s"
          % (seen.tick, seen.user, seen.light, seen.action_name))

    # A late subscriber receives the current command (transient local).
    actions = DataReader(dp, action_topic, latched)
    deadline = time.time() + 10
    cmd = None
    while time.time() < deadline and cmd is None:
        got = actions.take(N=1)
        cmd = got[0] if got else None
        time.sleep(0.05)
    if cmd is None:
        sys.exit("no latched ActionCommand for a late subscriber asking a 3 s liveliness lease")
    if ACTIONS[cmd.action] != cmd.action_name or len(cmd.action_values) != 10:
        sys.exit("ActionCommand decoded wrong: %r" % (cmd,))
    print("ActionCommand: %s (tick %d, policy %s)" % (cmd.action_name, cmd.tick, cmd.policy_id))

    if len(sys.argv) > 1:
        swap_policy(dp, reliable, states, sys.argv[1], cmd.policy_id)
    lifecycle(dp, reliable, actions)


def call(dp, reliable, service, request, response_type, accept=lambda r: True):
    """One call of the node's service `service`, as Fast DDS carries it
    (re-sent until the node's server has matched us and answers)."""
    req_type = type(request)
    requests = DataWriter(dp, Topic(dp, "rq/mini_decision/%sRequest" % service, req_type), reliable)
    replies = DataReader(
        dp, Topic(dp, "rr/mini_decision/%sReply" % service, response_type), reliable)
    deadline = time.time() + 15
    while time.time() < deadline:
        requests.write(request)
        end = time.time() + 1
        while time.time() < end:
            for reply in replies.take(N=10):
                if accept(reply):
                    return reply
            time.sleep(0.02)
    sys.exit("no %s reply from the node" % service)


def lifecycle(dp, reliable, actions):
    """`ros2 lifecycle get/set` on the node: active (autostart), then
    deactivate (the safe command, ACTION_NONE, reaches the behaviour layer)
    and activate again."""
    state = call(dp, reliable, "get_state", GetStateRequest(), GetStateResponse)
    if state.current_state.label != "active" or state.current_state.id != 3:
        sys.exit("lifecycle state %r, not active" % (state.current_state,))
    for ask, want in (("deactivate", "inactive"), ("activate", "active")):
        reply = call(dp, reliable, "change_state",
                     ChangeStateRequest(transition=LifecycleTransition(id=0, label=ask)),
                     ChangeStateResponse)
        if not reply.success:
            sys.exit("lifecycle %s refused" % ask)
        got = call(dp, reliable, "get_state", GetStateRequest(), GetStateResponse,
                   accept=lambda r: r.current_state.label == want)
        print("lifecycle: %s -> %s" % (ask, got.current_state.label))
        if ask == "deactivate":
            deadline = time.time() + 10
            none = None
            while time.time() < deadline and none is None:
                none = next((c for c in actions.take(N=10) if c.action == 0), None)
                time.sleep(0.05)
            if none is None or none.action_name != "none":
                sys.exit("no ACTION_NONE command after deactivate")
            print("ActionCommand after deactivate: %s (%d)" % (none.action_name, none.action))


def swap_policy(dp, reliable, states, path, active_id):
    """`ros2 param set /mini_decision policy_path ...`, as Fast DDS carries it."""
    requests = DataWriter(
        dp, Topic(dp, "rq/mini_decision/set_parametersRequest", SetParametersRequest), reliable
    )
    replies = DataReader(
        dp, Topic(dp, "rr/mini_decision/set_parametersReply", SetParametersResponse), reliable
    )

    def set_policy(value, stale):
        """The reply to setting `value`; replies for which `stale` holds (to a
        re-sent earlier request) are skipped."""
        param = Parameter("policy_path", ParameterValue(type=PARAMETER_STRING, string_value=value))
        deadline = time.time() + 15
        while time.time() < deadline:
            # Re-sent until the node's server has matched us and answers.
            requests.write(SetParametersRequest(parameters=[param]))
            end = time.time() + 1
            while time.time() < end:
                for reply in replies.take(N=10):
                    if not stale(reply.results):
                        return reply.results
                time.sleep(0.02)
        sys.exit("no SetParameters reply from the node")

    def states_after(reply_time, seconds=10):
        """The policy ids of the states stamped after `reply_time`."""
        deadline = time.time() + seconds
        while time.time() < deadline:
            for s in states.take(N=10):
                if s.header.stamp.sec + s.header.stamp.nanosec * 1e-9 > reply_time:
                    yield s.policy_id
            time.sleep(0.05)

    results = set_policy("no-such-policy.onnx", lambda r: False)
    if len(results) != 1 or results[0].successful or "no-such-policy.onnx" not in results[0].reason:
        sys.exit("a missing policy file was not refused with its name: %r" % (results,))
    after = list(states_after(time.time(), seconds=1))
    if not after or any(p != active_id for p in after):
        sys.exit("a refused policy changed the active one: %r" % (after,))
    print("policy_path refused: %s" % results[0].reason)

    want = hashlib.sha256(open(path, "rb").read()).hexdigest()[:12]
    refused = lambda r: len(r) == 1 and "no-such-policy.onnx" in r[0].reason
    results = set_policy(os.path.basename(path), refused)
    if len(results) != 1 or not results[0].successful:
        sys.exit("a valid policy was refused: %r" % (results,))
    after = next(states_after(time.time()), None)
    if after != want:
        sys.exit("the first tick after the reply ran policy %s, not %s" % (after, want))
    print("policy_path set: the node now runs policy %s" % want)


if __name__ == "__main__":
    main()
