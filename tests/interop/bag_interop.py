"""Bags we write, read by outside tools: `mcap-ros2-support` and `rosbags`
decode a synthetic session and a replay output with the bags' own schemas,
and the decoded fields equal what mini-decision reports.

    python bag_interop.py SESSION.mcap REPLAY_OUT.mcap SUMMARY.json
"""

import json
import sys
from collections import Counter
from pathlib import Path

from mcap_ros2.reader import read_ros2_messages
from rosbags.highlevel import AnyReader


def fail(msg):
    sys.exit("bag interop: " + msg)


def main(session, replayed, summary_path):
    summary = json.loads(Path(summary_path).read_text())

    # mcap-ros2-support: every input message decodes with the bag's schema.
    counts = Counter()
    first_light = None
    scores = []
    for m in read_ros2_messages(session):
        counts[m.channel.topic] += 1
        if m.channel.topic == "/mini/light" and first_light is None:
            first_light = m.ros_msg.illuminance
        if m.channel.topic == "/mini/faces":
            for d in m.ros_msg.detections:
                scores += [r.hypothesis.score for r in d.results]
                if len(d.results[0].pose.covariance) != 36:
                    fail("covariance is not 36 floats")
    if counts["/mini/faces"] == 0 or counts["/mini/light"] == 0:
        fail("no faces or light in %s: %r" % (session, counts))
    # Replay feeds messages up to its last tick; those of the last half
    # second after it (at most 8 faces, 3 lights, 2 touches, 1 event) wait.
    extra = sum(counts.values()) - summary["messages"]
    if not 0 <= extra <= 14:
        fail("mcap-ros2-support read %d input messages, replay used %d"
             % (sum(counts.values()), summary["messages"]))
    if not scores or not all(0.8 <= s <= 1.0 for s in scores):
        fail("face scores decoded wrong")
    print("mcap-ros2-support: %s; first lux %.3f" % (dict(counts), first_light))

    # The replay output: one DecisionState per tick, the action histogram
    # equal to the summary's.
    actions = Counter()
    commands = 0
    for m in read_ros2_messages(replayed):
        if m.channel.topic == "/mini/decision/state":
            actions[m.ros_msg.action_name] += 1
        elif m.channel.topic == "/mini/decision/action":
            commands += 1
            if len(m.ros_msg.action_values) not in (0, 10):
                fail("action_values of length %d" % len(m.ros_msg.action_values))
    if dict(actions) != summary["actions"]:
        fail("histogram %r != replay's %r" % (dict(actions), summary["actions"]))
    if sum(actions.values()) != summary["ticks"] or commands == 0:
        fail("%d states for %d ticks, %d commands" % (sum(actions.values()), summary["ticks"], commands))
    print("mcap-ros2-support: replay output %d states, %d commands" % (summary["ticks"], commands))

    # rosbags builds its types from the bags' own ros2msg schemas.
    for path in (session, replayed):
        n = 0
        with AnyReader([Path(path)]) as reader:
            for conn, _, raw in reader.messages(connections=reader.connections):
                msg = reader.deserialize(raw, conn.msgtype)
                n += 1
                if conn.topic == "/mini/light" and msg.illuminance < 0:
                    fail("negative lux")
        print("rosbags: %s: %d messages" % (path, n))


if __name__ == "__main__":
    main(*sys.argv[1:4])
