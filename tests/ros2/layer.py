"""A behaviour layer that says no, for tests/ros2/suite.py: an rclpy
server of mini_decision_msgs/action/Behave that refuses some behaviours for
good, aborts others after a time, finishes some after a while and runs the
rest until a new goal preempts them. It prints a JSON line for each event
(ready, goal, end) with the wall time, so that the suite can check what the
node asked and when; it runs as a process of its own so that the suite can
kill it outright, as a crash would.

    python3 tests/ros2/layer.py --refuse play_alone --abort play_with_user=1.0 \
        --finish talk=0.8 --finish call_user=0.4
"""

import argparse
import json
import sys
import threading
import time

import rclpy
from mini_decision_msgs.action import Behave
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.executors import MultiThreadedExecutor

NAMES = ["sleep", "wait", "play_with_user", "play_alone", "talk", "meditate",
         "request_affect", "call_user", "planned_activity", "tell_reminder"]


SAY = threading.Lock()


def say(event, **fields):
    # One write per line, under a lock: the executor's threads say things
    # at once, and print() writes the text and the newline apart.
    line = json.dumps({"t": time.time(), "event": event, **fields}) + "\n"
    with SAY:
        sys.stdout.write(line)
        sys.stdout.flush()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--name", default="/mini/behaviour")
    ap.add_argument("--refuse", action="append", default=[], help="a behaviour refused for good")
    ap.add_argument("--abort", action="append", default=[], help="NAME=SECONDS")
    ap.add_argument("--finish", action="append", default=[],
                    help="NAME=SECONDS: succeeds after that long (the others run until replaced)")
    args = ap.parse_args()
    aborts = {n: float(s) for n, s in (a.split("=") for a in args.abort)}
    finishes = {n: float(s) for n, s in (a.split("=") for a in args.finish)}
    rclpy.init()
    node = rclpy.create_node("broken_behaviour_layer")
    lock = threading.Lock()
    current = {"goal": None}

    def name_of(goal):
        return goal.action_name or NAMES[goal.action - 1]

    def on_goal(goal):
        name = name_of(goal)
        accepted = name not in args.refuse
        say("goal", action=name, accepted=accepted, tick=goal.tick)
        return GoalResponse.ACCEPT if accepted else GoalResponse.REJECT

    def execute(handle):
        name = name_of(handle.request)
        with lock:
            current["goal"] = handle
        runs = aborts.get(name, finishes.get(name, float("inf")))
        t0 = time.time()
        while time.time() - t0 < runs:
            with lock:
                preempted = current["goal"] is not handle
            if handle.is_cancel_requested or preempted:
                if handle.is_cancel_requested:
                    handle.canceled()
                else:
                    handle.abort()
                say("end", action=name, how="canceled")
                return Behave.Result(message="canceled")
            time.sleep(0.02)
        if name in aborts:
            handle.abort()
            say("end", action=name, how="aborted")
            return Behave.Result(message="%s: motor stalled" % name)
        handle.succeed()
        say("end", action=name, how="succeeded")
        return Behave.Result(message="%s done" % name)

    ActionServer(node, Behave, args.name, execute, goal_callback=on_goal,
                 cancel_callback=lambda _: CancelResponse.ACCEPT,
                 callback_group=ReentrantCallbackGroup())
    executor = MultiThreadedExecutor(num_threads=4)
    executor.add_node(node)
    say("ready")
    try:
        executor.spin()
    except KeyboardInterrupt:
        pass
    return 0


if __name__ == "__main__":
    sys.exit(main())
