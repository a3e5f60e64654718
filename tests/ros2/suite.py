"""The node among a real ROS 2, on the middleware RMW_IMPLEMENTATION names.

The rclpy checks run wherever rclpy does: rclpy publishers of the sensor and
agenda messages, subscribers of the node's outputs, the graph as rclpy sees
it, QoS, the parameter and lifecycle services called from rclpy clients, a
late joiner of the latched command, five peers that come and go, simulated
time, behaviour layers that refuse, abort and die. Where the ros2 CLI is
installed (a full installation, tests/ros2/run.sh) the CLI checks run too:
topic, node, param, lifecycle and service commands, ros2 run, ros2 launch,
ros2 bag play --clock of a recorded session, and a build for another
distribution. With rclpy from wheels (tests/ros2/wheels.sh) there is no CLI,
and the node runs from --bin.

Run inside a network namespace, with rclpy and this repository's messages
importable. Every check prints PASS or FAIL; the last line says whether all
passed.

    python3 tests/ros2/suite.py --models DIR --work DIR [--bin NODE_BINARY]
"""

import argparse
import os
import shutil
import subprocess
import sys
import time

import rclpy
import yaml
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetAvailableTransitions, GetState
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import DescribeParameters, GetParameters, ListParameters, SetParameters
from mini_decision_msgs.msg import ActionCommand, AgendaEvent, Touch
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from suite_common import (CLI, NODE, RMW, Peer, call, change_state, check,
                          current_state, eventually, first_calls, node_seen, policy_id,
                          results, ros2, start, stop, string_param)
from suite_behaviour import behaviour_layer, broken_layer


def rclpy_graph(peer):
    """The node, its topics with their types and its QoS, as rclpy sees them."""
    check("rclpy's graph shows %s" % NODE, node_seen(peer, NODE))
    name, ns = NODE.rsplit("/", 1)[1], "/"
    deadline, pubs, subs, srvs = time.time() + 10, {}, {}, {}
    want_pubs = {"/mini/decision/action": "mini_decision_msgs/msg/ActionCommand",
                 "/mini/decision/state": "mini_decision_msgs/msg/DecisionState",
                 "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
                 "/rosout": "rcl_interfaces/msg/Log"}
    want_subs = {"/mini/faces": "vision_msgs/msg/Detection2DArray",
                 "/mini/light": "sensor_msgs/msg/Illuminance",
                 "/mini/touch": "mini_decision_msgs/msg/Touch",
                 "/mini/agenda": "mini_decision_msgs/msg/AgendaEvent"}
    want_srvs = {NODE + "/get_parameters": "rcl_interfaces/srv/GetParameters",
                 NODE + "/set_parameters": "rcl_interfaces/srv/SetParameters",
                 NODE + "/change_state": "lifecycle_msgs/srv/ChangeState",
                 NODE + "/get_state": "lifecycle_msgs/srv/GetState"}
    has = lambda got, want: all(t in got.get(k, []) for k, t in want.items())
    while time.time() < deadline:
        pubs = dict(peer.node.get_publisher_names_and_types_by_node(name, ns))
        subs = dict(peer.node.get_subscriber_names_and_types_by_node(name, ns))
        srvs = dict(peer.node.get_service_names_and_types_by_node(name, ns))
        if has(pubs, want_pubs) and has(subs, want_subs) and has(srvs, want_srvs):
            break
        time.sleep(0.3)
    check("rclpy: the node's publishers and their types", has(pubs, want_pubs), repr(pubs))
    check("rclpy: the node's subscriptions and their types", has(subs, want_subs), repr(subs))
    check("rclpy: the node's parameter and lifecycle services", has(srvs, want_srvs),
          repr(srvs))
    info = peer.node.get_publishers_info_by_topic("/mini/decision/action")
    qos = [(i.qos_profile.reliability, i.qos_profile.durability) for i in info]
    check("rclpy: the command is reliable and latched (transient local)",
          qos == [(ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL)], repr(qos))
    info = peer.node.get_subscriptions_info_by_topic("/mini/faces")
    check("rclpy: the faces subscription is best effort, as sensor data",
          [i.qos_profile.reliability for i in info if i.node_name == name]
          == [ReliabilityPolicy.BEST_EFFORT], repr(info))


def sensors_in_commands_out(peer):
    """Faces, light, touch and agenda from rclpy reach the node's state; its
    commands, /diagnostics and /rosout reach rclpy."""
    for _ in range(20):
        peer.publish_sensors()
        time.sleep(0.1)
    s = peer.wait(peer.states, lambda s: s.user > 0 and s.light > 0)
    check("rclpy faces and light reach the node's state", s is not None,
          "states seen: %d" % peer.count(peer.states))
    # 400 lux on the default full scale of 500 lux (lux_full_scale) is 80.
    s = peer.wait(peer.states, lambda s: abs(s.light - 80.0) < 1e-9, seconds=5)
    check("an rclpy Illuminance of 400 lux is DecisionState.light 80", s is not None,
          "light %r" % (peer.states[-1].light if peer.states else None))
    ev = AgendaEvent(kind=AgendaEvent.KIND_REMINDER, priority=AgendaEvent.PRIORITY_HIGH,
                     id="pills-1", text="take your pills")
    ev.header.stamp = peer.node.get_clock().now().to_msg()
    peer.agenda.publish(ev)
    touch = Touch(sensor=Touch.SENSOR_BELLY, pressed=True)
    touch.header.stamp = ev.header.stamp
    peer.touch.publish(touch)
    s = peer.wait(peer.states, lambda s: s.agenda_kind == AgendaEvent.KIND_REMINDER, seconds=10)
    check("an rclpy AgendaEvent is pending in the state", s is not None)
    deadline = time.time() + 30
    served = None
    while time.time() < deadline and served is None:
        peer.publish_sensors()
        served = peer.wait(peer.commands, lambda c: c.agenda_id == "pills-1", seconds=0.5)
    check("the command that serves the reminder carries it",
          served is not None and served.action == ActionCommand.ACTION_TELL_REMINDER
          and served.agenda_text == "take your pills", repr(served))
    d = peer.wait(peer.diagnostics, lambda a: any("mini_decision" in st.name for st in a.status))
    check("rclpy reads /diagnostics", d is not None)
    log = peer.wait(peer.logs, lambda m: m.name == "mini_decision" and "started" in m.msg)
    check("rclpy reads the node's start on /rosout", log is not None)


def rclpy_parameters(args, peer):
    """Get, list, describe and set from rclpy clients: a refused value with
    its reason, a policy swap the next ticks run."""
    r = call(peer, GetParameters, NODE + "/get_parameters",
             GetParameters.Request(names=["tick_period_s"]))
    check("rclpy get_parameters: tick_period_s is 0.5",
          r is not None and [v.double_value for v in r.values] == [0.5], repr(r))
    r = call(peer, ListParameters, NODE + "/list_parameters", ListParameters.Request())
    names = list(r.result.names) if r else []
    check("rclpy list_parameters",
          all(n in names for n in ["policy_path", "topics.faces", "use_sim_time"]), repr(names))
    r = call(peer, DescribeParameters, NODE + "/describe_parameters",
             DescribeParameters.Request(names=["models_dir"]))
    check("rclpy describe_parameters: models_dir is read-only",
          r is not None and [d.read_only for d in r.descriptors] == [True], repr(r))
    r = call(peer, SetParameters, NODE + "/set_parameters",
             SetParameters.Request(parameters=[string_param("policy_path", "missing.onnx")]))
    check("rclpy set_parameters refuses a missing policy with its reason",
          r is not None and not r.results[0].successful and "missing.onnx" in r.results[0].reason,
          repr(r))
    ddqn = policy_id(os.path.join(args.models_copy, "ddqn.onnx"))
    since = peer.count(peer.logs)
    r = call(peer, SetParameters, NODE + "/set_parameters",
             SetParameters.Request(parameters=[string_param("policy_path", "ddqn.onnx")]))
    check("rclpy set_parameters swaps a valid policy in",
          r is not None and r.results[0].successful, repr(r))
    s = peer.wait(peer.states, lambda s: s.policy_id == ddqn, seconds=10)
    check("the next ticks run the new policy", s is not None)
    log = peer.wait(peer.logs, lambda m: "policy swapped" in m.msg, since=since, seconds=10)
    check("rclpy reads the swap on /rosout", log is not None and log.name == "mini_decision",
          repr(log))
    call(peer, SetParameters, NODE + "/set_parameters",
         SetParameters.Request(parameters=[string_param("policy_path", "rainbow.onnx")]))


def rclpy_lifecycle(peer):
    """The lifecycle services from rclpy: state, transitions, deactivate
    (ACTION_NONE) and activate again."""
    check("rclpy get_state: active", current_state(peer) == "active")
    r = call(peer, GetAvailableTransitions, NODE + "/get_available_transitions",
             GetAvailableTransitions.Request())
    labels = [t.transition.label for t in r.available_transitions] if r else []
    check("rclpy get_available_transitions from active", "deactivate" in labels, repr(labels))
    since = peer.count(peer.commands)
    r = change_state(peer, Transition.TRANSITION_DEACTIVATE, "deactivate")
    check("rclpy change_state deactivate", r is not None and r.success, repr(r))
    none = peer.wait(peer.commands, lambda c: c.action == ActionCommand.ACTION_NONE, since=since)
    check("deactivate publishes ACTION_NONE", none is not None)
    check("rclpy get_state: inactive", current_state(peer) == "inactive")
    since = peer.count(peer.commands)
    r = change_state(peer, Transition.TRANSITION_ACTIVATE, "activate")
    cmd = peer.wait(peer.commands, lambda c: c.action != ActionCommand.ACTION_NONE, since=since)
    check("activate commands again", r is not None and r.success and cmd is not None, repr(r))


def late_joiner(peer):
    """A subscriber that joins late, with the command's QoS, gets the
    current command."""
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    for _ in range(10):  # commands flow for a while first
        peer.publish_sensors()
        time.sleep(0.3)
    got = []
    sub = peer.node.create_subscription(ActionCommand, "/mini/decision/action",
                                        got.append, latched)
    time.sleep(2.0)
    with peer.lock:
        current = peer.commands[-1] if peer.commands else None
    peer.node.destroy_subscription(sub)
    stale = [c.tick for c in got[:-1]]
    print("  late joiner: %d samples, the ticks before the last: %r" % (len(got), stale),
          flush=True)
    check("a late joiner gets the current command",
          got and current is not None and got[-1].tick == current.tick,
          "got ticks %r, current %r" % ([c.tick for c in got], current and current.tick))


# A peer that comes and goes: its own rclpy participant, which reads the
# node's state and publishes light for a few seconds, then leaves.
PASSER_BY = r"""
import sys, time, rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from mini_decision_msgs.msg import DecisionState
from sensor_msgs.msg import Illuminance
rclpy.init()
n = rclpy.create_node("passer_by_%s" % sys.argv[1])
got = []
n.create_subscription(DecisionState, "/mini/decision/state", got.append, 10)
light = n.create_publisher(Illuminance, "/mini/light",
                           QoSProfile(depth=5, reliability=ReliabilityPolicy.BEST_EFFORT))
end = time.time() + 4
while time.time() < end:
    rclpy.spin_once(n, timeout_sec=0.1)
    m = Illuminance()
    m.header.stamp = n.get_clock().now().to_msg()
    m.illuminance = 300.0
    light.publish(m)
print(len(got), flush=True)
n.destroy_node()
rclpy.shutdown()
"""


def peers_come_and_go():
    """Five rclpy participants join one after another, each hears the node
    and leaves: healthy peers, whose coming and going the node's log must not
    remark on (quiet_log reads it)."""
    procs = []
    for k in range(5):
        procs.append(subprocess.Popen([sys.executable, "-c", PASSER_BY, str(k)],
                                      stdout=subprocess.PIPE, text=True))
        time.sleep(1.5)
    heard = []
    for p in procs:
        try:
            out = p.communicate(timeout=30)[0].strip()
        except subprocess.TimeoutExpired:
            p.kill()
            out = ""
        heard.append(int(out) if out.isdigit() else 0)
    check("five rclpy peers join one after another, hear the node and leave",
          all(h > 0 for h in heard), "states heard by each: %r" % heard)


def rclpy_shutdown(proc, peer):
    since = peer.count(peer.commands)
    r = change_state(peer, Transition.TRANSITION_ACTIVE_SHUTDOWN, "shutdown")
    check("rclpy change_state shutdown", r is not None and r.success, repr(r))
    none = peer.wait(peer.commands, lambda c: c.action == ActionCommand.ACTION_NONE, since=since)
    check("shutdown publishes ACTION_NONE", none is not None)
    try:
        code = proc.wait(10)
    except subprocess.TimeoutExpired:
        code = stop(proc)
    check("shutdown ends the process, status 0", code == 0, "status %s" % code)


def first_requests():
    """How long each fresh client's first request waited. Not a check yet:
    on Fast DDS some wait one writer heartbeat period, 3 s (DEVELOPERS.md),
    which a peer sees as a stalled node; the figures say how often."""
    slow = [(n, round(t, 2)) for n, t in first_calls if t > 0.5]
    worst = max((t for _, t in first_calls), default=0)
    print("  %d first requests, the slowest %.3f s; over 0.5 s: %r"
          % (len(first_calls), worst, slow), flush=True)


def graph_and_topics(peer):
    ok, out = eventually(["node", "list"], lambda o: NODE in o.split())
    check("ros2 node list shows %s" % NODE, ok, out)
    rc, out = ros2("node", "info", NODE)
    want = ["/mini/faces: vision_msgs/msg/Detection2DArray",
            "/mini/touch: mini_decision_msgs/msg/Touch",
            "/mini/decision/action: mini_decision_msgs/msg/ActionCommand",
            "/diagnostics: diagnostic_msgs/msg/DiagnosticArray",
            "/mini_decision/set_parameters: rcl_interfaces/srv/SetParameters",
            "/mini_decision/change_state: lifecycle_msgs/srv/ChangeState"]
    check("ros2 node info lists its topics and services", rc == 0 and all(w in out for w in want),
          out)
    ok, out = eventually(["topic", "list", "-t"], lambda o: all(t in o for t in [
        "/mini/decision/state [mini_decision_msgs/msg/DecisionState]",
        "/mini/light [sensor_msgs/msg/Illuminance]", "/rosout", "/parameter_events"]))
    check("ros2 topic list -t", ok, out)
    rc, out = ros2("topic", "info", "-v", "/mini/decision/action")
    check("ros2 topic info -v: the command is latched, with a liveliness lease",
          rc == 0 and "Publisher count: 1" in out and "TRANSIENT_LOCAL" in out
          and "AUTOMATIC" in out, out)

    rc, out = ros2("topic", "echo", "--once", "/mini/decision/state")
    check("ros2 topic echo --once decodes the state", rc == 0 and "policy_id:" in out, out)
    try:
        p = subprocess.run(["timeout", "-s", "INT", "8", "ros2", "topic", "hz",
                            "/mini/decision/state"], capture_output=True, text=True)
        rates = [float(line.split()[-1]) for line in p.stdout.splitlines()
                 if line.strip().startswith("average rate:")]
    except ValueError:
        rates = []
    check("ros2 topic hz: the state at 2 Hz", rates and 1.6 <= rates[-1] <= 2.4,
          "rates %r" % rates)


def parameters(args, peer):
    ok, out = eventually(["param", "list", NODE], lambda o: "policy_path" in o)
    check("ros2 param list", ok and "topics.faces" in out and "use_sim_time" in out, out)
    rc, out = ros2("param", "get", NODE, "tick_period_s")
    check("ros2 param get", rc == 0 and "Double value is: 0.5" in out, out)
    rc, out = ros2("param", "describe", NODE, "models_dir")
    check("ros2 param describe: models_dir is read-only",
          rc == 0 and "read only: true" in out.lower(), out)
    rc, out = ros2("param", "set", NODE, "policy_path", "missing.onnx")
    check("ros2 param set refuses a missing policy with its reason",
          "failed" in out.lower() and "missing.onnx" in out, out)
    ddqn = policy_id(os.path.join(args.models_copy, "ddqn.onnx"))
    since = peer.count(peer.logs)
    rc, out = ros2("param", "set", NODE, "policy_path", "ddqn.onnx")
    check("ros2 param set swaps a valid policy in", rc == 0 and "successful" in out, out)
    s = peer.wait(peer.states, lambda s: s.policy_id == ddqn, seconds=10)
    check("the next ticks run the new policy", s is not None)
    log = peer.wait(peer.logs, lambda m: "policy swapped" in m.msg, since=since, seconds=10)
    check("rclpy reads the swap on /rosout", log is not None and log.name == "mini_decision",
          repr(log))
    # One client per parameter: on Fast DDS a request can wait for the
    # client's next heartbeat, 3 s (decision 0024).
    t0 = time.time()
    rc, out = ros2("param", "dump", NODE, timeout=150)
    print("  ros2 param dump took %.1f s" % (time.time() - t0), flush=True)
    try:
        dumped = yaml.safe_load(out)[NODE]["ros__parameters"]
    except Exception as e:  # noqa: BLE001 - any parse failure is the finding
        dumped = {"error": repr(e)}
    check("ros2 param dump", rc == 0 and dumped.get("policy_path") == "ddqn.onnx", out[:400])
    params = os.path.join(args.work, "load-%s.yaml" % RMW)
    with open(params, "w") as f:
        yaml.safe_dump({NODE: {"ros__parameters": {"tick_period_s": 0.25}}}, f)
    rc, out = ros2("param", "load", NODE, params)
    rc2, got = ros2("param", "get", NODE, "tick_period_s")
    check("ros2 param load", rc == 0 and "Double value is: 0.25" in got, out + got)
    ros2("param", "set", NODE, "tick_period_s", "0.5")


def lifecycle(peer):
    ok, out = eventually(["lifecycle", "nodes"], lambda o: NODE in o.split())
    check("ros2 lifecycle nodes", ok, out)
    rc, out = ros2("lifecycle", "get", NODE)
    check("ros2 lifecycle get: active", rc == 0 and "active [3]" in out, out)
    rc, out = ros2("lifecycle", "list", NODE)
    check("ros2 lifecycle list", rc == 0 and "deactivate" in out, out)
    since = peer.count(peer.commands)
    rc, out = ros2("lifecycle", "set", NODE, "deactivate")
    check("ros2 lifecycle set deactivate", rc == 0 and "successful" in out.lower(), out)
    none = peer.wait(peer.commands, lambda c: c.action == ActionCommand.ACTION_NONE, since=since)
    check("deactivate publishes ACTION_NONE", none is not None)
    rc, out = ros2("lifecycle", "get", NODE)
    check("ros2 lifecycle get: inactive", "inactive [2]" in out, out)
    since = peer.count(peer.commands)
    rc, out = ros2("lifecycle", "set", NODE, "activate")
    cmd = peer.wait(peer.commands, lambda c: c.action != ActionCommand.ACTION_NONE, since=since)
    check("activate commands again", rc == 0 and cmd is not None, out)
    rc, out = ros2("service", "call", "%s/get_state" % NODE, "lifecycle_msgs/srv/GetState")
    check("ros2 service call get_state", rc == 0 and "label='active'" in out, out)


def remote_closed(args, peer, log):
    """A node started with remote_control:=false: rclpy can read it, but
    its change_state and set_parameters are refused, the latter with the
    reason, and it stays active."""
    proc = start(args, log, ["-p", "remote_control:=false", "-r", "__node:=mini_closed"])
    node = "/mini_closed"
    node_seen(peer, node)
    req = ChangeState.Request(transition=Transition(id=Transition.TRANSITION_DEACTIVATE,
                                                    label="deactivate"))
    r = call(peer, ChangeState, node + "/change_state", req)
    state = call(peer, GetState, node + "/get_state", GetState.Request())
    check("remote_control false: change_state is refused and the node stays active",
          r is not None and not r.success and state is not None
          and state.current_state.label == "active", "%r, %r" % (r, state))
    p = Parameter(name="face_timeout_s",
                  value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=2.0))
    r = call(peer, SetParameters, node + "/set_parameters", SetParameters.Request(parameters=[p]))
    check("remote_control false: set_parameters is refused with the reason",
          r is not None and not r.results[0].successful
          and "remote control is closed" in r.results[0].reason, repr(r))
    stop(proc)


def simulated_time(args, peer, log):
    proc = start(args, log, ["-p", "use_sim_time:=true", "-r", "__node:=mini_sim"])
    node_seen(peer, "/mini_sim")
    since = peer.count(peer.states)
    t0 = 1000 * 10**9  # simulated: far from the wall clock
    for k in range(200):  # 10 s of ROS time, 0.05 s a step, at 5x
        peer.clock.publish(Clock(clock=rclpy.time.Time(nanoseconds=t0 + k * 50_000_000).to_msg()))
        time.sleep(0.01)
    with peer.lock:
        stamps = [s.header.stamp.sec + s.header.stamp.nanosec * 1e-9 for s in peer.states[since:]]
    sim = [t for t in stamps if 1000 <= t <= 1010]
    gaps = {round(b - a, 3) for a, b in zip(sim, sim[1:])}
    check("use_sim_time: ticks every 0.5 s of /clock time", len(sim) >= 15 and gaps == {0.5},
          "stamps %r" % sim[:8])
    stop(proc)


def bag_play(args, peer, log):
    """`ros2 bag play --clock` of a session this repository recorded (MCAP
    in rosbag2's layout) drives a node on simulated time through the bag's
    hour: real rosbag2 reads our bags, and its clock is the node's."""
    if ros2("bag", "--help")[0] != 0:
        print("SKIP ros2 bag: rosbag2 is not installed", flush=True)
        return
    bag = os.path.join(args.repo, "tests", "data", "session-2min-seed3.mcap")
    rc, out = ros2("bag", "info", "-s", "mcap", bag)
    check("ros2 bag info reads a recorded session", rc == 0 and "Messages:          2562" in out
          and "vision_msgs/msg/Detection2DArray" in out, out)
    proc = start(args, log, ["-p", "use_sim_time:=true", "-r", "__node:=mini_bag"])
    node_seen(peer, "/mini_bag")
    since = peer.count(peer.states)
    # The fixture predates the reliable touch topic: its recorded QoS is
    # overridden, as for any bag recorded from a best-effort touch driver.
    overrides = os.path.join(args.work, "qos-overrides.yaml")
    with open(overrides, "w") as f:
        yaml.safe_dump({"/mini/touch": {"reliability": "reliable", "history": "keep_last",
                                        "depth": 32}}, f)
    rc, out = ros2("bag", "play", "-s", "mcap", "--clock", "50", "-r", "4",
                   "--qos-profile-overrides-path", overrides, bag, timeout=90)
    time.sleep(1)
    with peer.lock:
        states = peer.states[since:]
    stop(proc)
    start_s, end_s = 1767225600, 1767225720  # the session's first and last second
    inside = [s for s in states if start_s <= s.header.stamp.sec <= end_s]
    seen = any(s.user > 0 for s in inside)
    check("ros2 bag play --clock: the node ticks through the bag's time on its inputs",
          rc == 0 and len(inside) >= 150 and seen,
          "rc %d, %d states in the bag's time of %d, a face seen: %s; %s"
          % (rc, len(inside), len(states), seen, out[-300:]))


def launch(log):
    proc = subprocess.Popen(["ros2", "launch", "mini_decision", "mini_decision.launch.py",
                             "namespace:=/mini1", "faces_topic:=/camera/faces"],
                            stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    ok, out = eventually(["node", "list"], lambda o: "/mini1/mini_decision" in o.split())
    check("ros2 launch: the node in its namespace", ok, out)
    ok, out = eventually(["topic", "list"], lambda o: "/mini1/mini/decision/action" in o.split()
                         and "/camera/faces" in o.split())
    check("ros2 launch: the namespace moves the topics, the remap applies", ok, out)
    code = stop(proc)
    check("ros2 launch stops on SIGINT", code == 0, "status %s" % code)


def other_distribution(args):
    """The node built for another distribution than the peers': it says so
    in its log (ros2 node list cannot show it)."""
    if not args.other_bin:
        print("SKIP a build for another distribution: none given (--other-bin)", flush=True)
        return
    log_path = os.path.join(args.work, "other-%s.log" % RMW)
    with open(log_path, "w") as log:
        proc = subprocess.Popen([args.other_bin, "node", "--ros-args", "-r", "__node:=mini_other",
                                 "-p", "state_file:=%s" % os.path.join(args.work, "other.json")],
                                stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
        deadline, said = time.time() + 20, False
        while time.time() < deadline and not said:
            time.sleep(0.5)
            said = "speak ROS 2" in open(log_path).read()
        stop(proc)
    text = open(log_path).read()
    check("a build for another distribution names the peers it cannot reach", said,
          text[-600:])


def quiet_log(log_path):
    """No warning or error in the node's log of a healthy run beside real
    peers, up to its last tick ("stopped after"), but for what the suite
    provoked (the refused missing.onnx). (After it, RustDDS reports that it
    cannot leave the multicast group of a network namespace's only
    interface, lo, as the namespace's device list goes: not the node's.)"""
    lines = open(log_path).read().split("stopped after")[0].splitlines()
    noisy = [line for line in lines
             if (" WARN " in line or " ERROR " in line) and "missing.onnx" not in line]
    check("the node's log has no warnings while healthy peers join, talk and leave",
          lines and not noisy,
          "\n".join(noisy[:3]))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--models", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--other-bin", help="the node built for another ROS 2 distribution")
    ap.add_argument("--bin", help="the node's binary (default: ros2 run mini_decision)")
    args = ap.parse_args()
    args.repo = os.path.dirname(os.path.abspath(args.models))
    args.models_copy = os.path.join(args.work, "models-%s" % RMW)
    shutil.copytree(args.models, args.models_copy, dirs_exist_ok=True)
    rclpy.init()
    peer = Peer()
    log_path = os.path.join(args.work, "node-%s.log" % RMW)
    with open(log_path, "w") as log:
        proc = start(args, log, ["-p", "tick_period_s:=0.5"])
        try:
            rclpy_graph(peer)
            sensors_in_commands_out(peer)
            rclpy_parameters(args, peer)
            rclpy_lifecycle(peer)
            late_joiner(peer)
            peers_come_and_go()
            if CLI:
                graph_and_topics(peer)
                parameters(args, peer)
                lifecycle(peer)
            rclpy_shutdown(proc, peer)
            first_requests()
        finally:
            stop(proc)
    quiet_log(log_path)
    # The other runs log apart: the check above reads one healthy run.
    with open(os.path.join(args.work, "others-%s.log" % RMW), "w") as log:
        try:
            simulated_time(args, peer, log)
            remote_closed(args, peer, log)
            behaviour_layer(args, peer, log)
            broken_layer(args, peer, log)
            if CLI:
                bag_play(args, peer, log)
                launch(log)
            other_distribution(args)
        finally:
            if CLI:
                ros2("daemon", "stop")
    passed = all(results)
    if not passed:
        print("--- the node's log (last 40 lines)")
        print("".join(open(log_path).readlines()[-40:]))
    print("SUITE %s %s: %d of %d checks" % (RMW, "passed" if passed else "FAILED",
                                            sum(results), len(results)), flush=True)
    peer.executor.shutdown()
    peer.thread.join(5)
    peer.node.destroy_node()
    rclpy.shutdown()
    sys.exit(0 if passed else 1)


if __name__ == "__main__":
    main()
