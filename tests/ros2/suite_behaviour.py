"""The node as a client of a behaviour layer over real ROS 2: the scripted
layer of behaviour_layer, and an rclpy layer of its own process
(tests/ros2/layer.py) that refuses, aborts and dies."""

import json
import os
import subprocess
import sys
import threading
import time

import rclpy
from mini_decision_msgs.msg import ActionCommand, AgendaEvent, Touch

from suite_common import RMW, check, node_seen, start, stop

# The layer of broken_layer: the behaviour it refuses for good, the one it
# aborts after 1 s, and how long the calm is watched before it is killed.
BROKEN_REFUSED, BROKEN_ABORTED, BROKEN_CALM_S = "request_affect", "play_with_user", 45
# The short behaviours it finishes, and after how long (s): as a layer whose
# speech and gestures end by themselves; the others run until replaced.
BROKEN_FINISHES = {"talk": 0.8, "tell_reminder": 1.5, "meditate": 1.2, "call_user": 0.4}


def behaviour_layer(args, peer, log):
    """An rclpy behaviour layer serving mini_decision_msgs/action/Behave to a
    node started with behaviour_action: it refuses the first action it is
    asked for, runs each other one 0.6 s (ended early when the node cancels
    it) and succeeds it. The node reports each outcome on
    /mini/decision/behaviour and does not ask for the refused action again."""
    from mini_decision_msgs.action import Behave
    from mini_decision_msgs.msg import BehaviourReport
    from rclpy.action import ActionServer, CancelResponse, GoalResponse
    from rclpy.callback_groups import ReentrantCallbackGroup
    from rclpy.executors import MultiThreadedExecutor

    layer = rclpy.create_node("behaviour_layer")
    refused, reports = [], []

    def on_goal(goal):
        if not refused:
            refused.append(goal.action)
        return GoalResponse.REJECT if goal.action == refused[0] else GoalResponse.ACCEPT

    def execute(handle):
        t0 = time.time()
        while time.time() - t0 < 0.6:
            if handle.is_cancel_requested:
                handle.canceled()
                return Behave.Result(message="canceled")
            time.sleep(0.02)
        handle.succeed()
        return Behave.Result(message="done with %d" % handle.request.action)

    server = ActionServer(layer, Behave, "/mini/behaviour", execute, goal_callback=on_goal,
                          cancel_callback=lambda _: CancelResponse.ACCEPT,
                          callback_group=ReentrantCallbackGroup())
    layer.create_subscription(BehaviourReport, "/mini/decision/behaviour", reports.append, 100)
    executor = MultiThreadedExecutor(num_threads=4)
    executor.add_node(layer)
    spin = threading.Thread(target=executor.spin, daemon=True)
    spin.start()
    since = peer.count(peer.commands)
    proc = start(args, log, ["-r", "__node:=mini_behaved", "-p", "tick_period_s:=0.2",
                             "-p", "behaviour_action:=mini/behaviour"])
    node_seen(peer, "/mini_behaved")
    time.sleep(8)
    stop(proc)
    executor.shutdown()
    server.destroy()
    layer.destroy_node()
    with peer.lock:
        commands = list(peer.commands[since:])
    of = lambda status: [r for r in reports if r.status == status]
    refusals = of(BehaviourReport.STATUS_REFUSED)
    check("behaviour action: the refused goal is reported refused, once",
          refused and len(refusals) == 1 and refusals[0].action == refused[0],
          "refused %r, reports %r" % (refused, [(r.tick, r.action, r.status) for r in reports]))
    again = [c.tick for c in commands if refusals and c.tick > refusals[0].tick
             and c.action == refusals[0].action]
    check("behaviour action: the refused action is not commanded again", not again,
          "commanded again at ticks %r" % again)
    check("behaviour action: accepted goals are reported running",
          len(of(BehaviourReport.STATUS_RUNNING)) >= 2, repr(reports[:6]))
    done = of(BehaviourReport.STATUS_FINISHED)
    check("behaviour action: a goal the layer succeeded is reported finished, with its message",
          any(r.message.startswith("done with") for r in done),
          repr([(r.tick, r.status, r.message) for r in reports[:12]]))


def feed_sensors(peer, stop_event, period=0.2):
    """Faces and light every `period`, a belly press every 7 s and an agenda
    event every 20 s, until `stop_event` is set: a home going on."""
    k = 0
    while not stop_event.is_set():
        peer.publish_sensors()
        if k % 35 == 0:
            touch = Touch(sensor=Touch.SENSOR_BELLY, pressed=True)
            touch.header.stamp = peer.node.get_clock().now().to_msg()
            peer.touch.publish(touch)
        if k % 100 == 50:
            ev = AgendaEvent(kind=AgendaEvent.KIND_REMINDER, priority=AgendaEvent.PRIORITY_LOW,
                             id="r-%d" % k, text="drink water")
            ev.header.stamp = peer.node.get_clock().now().to_msg()
            peer.agenda.publish(ev)
        k += 1
        time.sleep(period)


def layer_events(path):
    out = []
    for line in open(path).read().splitlines():
        try:
            out.append(json.loads(line))
        except ValueError:
            pass
    return out


def goal_runs(events):
    """Whether some goal the layer accepted has not ended."""
    accepted = sum(1 for e in events if e["event"] == "goal" and e.get("accepted"))
    return accepted > sum(1 for e in events if e["event"] == "end")


def diag_values(array):
    for st in array.status:
        if "decision loop" in st.name:
            return {kv.key: kv.value for kv in st.values}, st
    return None, None


def broken_layer(args, peer, log):
    """A behaviour layer that says no, written apart from the node
    (tests/ros2/layer.py, an rclpy process of its own): it refuses one
    behaviour for good, aborts another after 1 s, finishes the short ones
    (talk, tell_reminder, meditate, call_user) after 0.4-1.5 s and runs the
    rest until replaced. How calm the node stays is printed (the aim: at
    most 20 changes a minute, mean behaviour at least 3 s); it never asks
    for the refused behaviour again before its time is out (10 s, then
    20 s, 40 s), and names it unavailable on /diagnostics. Then the layer is killed (SIGKILL) while a
    behaviour runs and a fresh one starts 5 s later: it must get the current
    decision within 2 s of being ready, and /diagnostics must not say a
    behaviour runs while no layer is there."""
    refused, aborted = BROKEN_REFUSED, BROKEN_ABORTED
    layer_cmd = [sys.executable, os.path.join(args.repo, "tests", "ros2", "layer.py"),
                 "--refuse", refused, "--abort", "%s=1.0" % aborted]
    for name, secs in BROKEN_FINISHES.items():
        layer_cmd += ["--finish", "%s=%s" % (name, secs)]
    paths = [os.path.join(args.work, "layer-%s-%d.jsonl" % (RMW, k)) for k in (1, 2)]
    first = subprocess.Popen(layer_cmd, stdout=open(paths[0], "w"), stderr=log)
    stop_feed = threading.Event()
    feeder = threading.Thread(target=feed_sensors, args=(peer, stop_feed), daemon=True)
    feeder.start()
    since_cmd, since_diag = peer.count(peer.commands), peer.count(peer.diagnostics)
    proc = start(args, log, ["-r", "__node:=mini_broken", "-p", "behaviour_action:=mini/behaviour"])
    node_seen(peer, "/mini_broken")
    t_start = time.time()
    time.sleep(BROKEN_CALM_S)
    with peer.lock:
        calm_cmds = [c for c in peer.commands[since_cmd:] if c.action != ActionCommand.ACTION_NONE]
        calm_diag = list(peer.diagnostics[since_diag:])
    # Killed while a behaviour runs: a goal it accepted has not ended.
    deadline = time.time() + 10
    while not goal_runs(layer_events(paths[0])) and time.time() < deadline:
        time.sleep(0.05)
    events = layer_events(paths[0])
    killed_running = goal_runs(events)
    first.kill()
    first.wait()
    t_kill = time.time()
    time.sleep(5)
    second = subprocess.Popen(layer_cmd, stdout=open(paths[1], "w"), stderr=log)
    time.sleep(8)
    with peer.lock:
        all_diag = list(peer.diagnostics[since_diag:])
    stop(proc)
    second.kill()
    second.wait()
    stop_feed.set()
    feeder.join(2)

    per_minute = len(calm_cmds) / (BROKEN_CALM_S / 60.0)
    values = [diag_values(a)[0] for a in calm_diag]
    values = [v for v in values if v]
    last = values[-1] if values else {}
    mean_s = float(last.get("behaviour_mean_s", "0"))
    # Not a check yet (issue 38 is open): against this layer the default
    # commands about 33 times a minute, behaviours 1.9 s; the figures say
    # how far from 20 and 3 s.
    print("  broken layer: %.1f commands a minute, /diagnostics changes_per_minute %s,"
          " mean behaviour %.1f s (aim: at most 20, at least 3 s): %s"
          % (per_minute, last.get("changes_per_minute"), mean_s,
             [c.action_name for c in calm_cmds][:30]), flush=True)
    asks = [e for e in events if e["event"] == "goal" and e["action"] == refused]
    early = []
    for k in range(1, len(asks)):
        due = min(10.0 * 2 ** (k - 1), 320.0)
        waited = asks[k]["t"] - asks[k - 1]["t"]
        if waited < due - 0.5:
            early.append((k, round(waited, 2), due))
    check("broken layer: the refused behaviour is never asked for before its time",
          not early, "asked %d times, early: %r" % (len(asks), early))
    named = [v for v in values if refused in v.get("behaviours_unavailable", "")]
    check("broken layer: /diagnostics names the unavailable behaviour and the reason",
          len(asks) < 3 or (named and "refused" in named[-1]["behaviours_unavailable"]),
          "asked %d times; last behaviours_unavailable %r"
          % (len(asks), last.get("behaviours_unavailable")))
    check("broken layer: the layer is killed while a behaviour runs", killed_running,
          "last events %r" % events[-4:])
    second_events = layer_events(paths[1])
    ready = next((e["t"] for e in second_events if e["event"] == "ready"), None)
    goal = next((e["t"] for e in second_events if e["event"] == "goal"), None)
    check("broken layer: a restarted layer gets the current decision within 2 s of being ready",
          ready is not None and goal is not None and goal - ready <= 2.0,
          "ready %s, first goal %s" % (ready, goal))
    gap = []
    for a in all_diag:
        v, st = diag_values(a)
        t = a.header.stamp.sec + a.header.stamp.nanosec / 1e9
        if v and t_kill + 2.0 <= t and (ready is None or t < ready):
            gap.append(v)
    running = [v.get("behaviour_reported_running") for v in gap
               if v.get("behaviour_reported_running")]
    check("broken layer: while no layer is there, /diagnostics says so and that nothing runs",
          gap and not running and all(v.get("behaviour_feedback") == "no server" for v in gap),
          "%d diagnostics in the gap, running %r, feedback %r"
          % (len(gap), running[:3], [v.get("behaviour_feedback") for v in gap][:3]))
