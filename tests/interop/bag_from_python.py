"""Bags written by Python tools, replayed by mini-decision: one by
`mcap-ros2-support` (faces and light, with the schema texts our own bags
carry) and a rosbag2 directory by `rosbags` (light). mini-decision must
decode every message and see what was written (light 300 lux of a 500 lux
full scale is intensity 60; faces make the user present).

    python bag_from_python.py BIN SESSION.mcap WORKDIR
"""

import json
import subprocess
import sys
from pathlib import Path

from mcap.reader import make_reader
from mcap_ros2.reader import read_ros2_messages
from mcap_ros2.writer import Writer as McapRos2Writer
from rosbags.rosbag2 import StoragePlugin, Writer as RosbagsWriter
from rosbags.typesys import Stores, get_typestore

T0 = 1_767_225_600 * 10**9


def fail(msg):
    sys.exit("bag from python: " + msg)


def stamp(ns):
    return {"sec": ns // 10**9, "nanosec": ns % 10**9}


def replay(binary, bag, out):
    r = subprocess.run([binary, "replay", str(bag), "--out", str(out), "--json"],
                       capture_output=True, text=True)
    if r.returncode != 0:
        fail("replay of %s failed: %s" % (bag, r.stderr))
    return json.loads(r.stdout)


def last_state(path):
    last = None
    for m in read_ros2_messages(str(path)):
        if m.channel.topic == "/mini/decision/state":
            last = m.ros_msg
    return last


def main(binary, session, work):
    work = Path(work)
    # The schema texts of our own session (what rosbag2 would store).
    with open(session, "rb") as f:
        schemas = {s.name: s.data.decode() for s in make_reader(f).get_summary().schemas.values()}

    # 1. mcap-ros2-support writes faces (10 Hz) and light (5 Hz) for 20 s.
    bag = work / "from_mcap_ros2.mcap"
    with open(bag, "wb") as f:
        w = McapRos2Writer(f)
        faces = w.register_msgdef("vision_msgs/msg/Detection2DArray", schemas["vision_msgs/msg/Detection2DArray"])
        light = w.register_msgdef("sensor_msgs/msg/Illuminance", schemas["sensor_msgs/msg/Illuminance"])
        n = 0
        for k in range(200):
            t = T0 + k * 100_000_000
            det = {
                "header": {"stamp": stamp(t), "frame_id": "camera"},
                "results": [{
                    "hypothesis": {"class_id": "face", "score": 0.9},
                    "pose": {"pose": {"position": {"x": 0.0, "y": 0.0, "z": 0.0},
                                      "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}},
                             "covariance": [0.0] * 36},
                }],
                "bbox": {"center": {"position": {"x": 320.0, "y": 240.0}, "theta": 0.0},
                         "size_x": 100.0, "size_y": 120.0},
                "id": "user",
            }
            w.write_message("/mini/faces", faces,
                            {"header": {"stamp": stamp(t), "frame_id": "camera"}, "detections": [det]},
                            log_time=t, publish_time=t)
            n += 1
            if k % 2 == 0:
                w.write_message("/mini/light", light,
                                {"header": {"stamp": stamp(t), "frame_id": "lux"},
                                 "illuminance": 300.0, "variance": 0.0},
                                log_time=t, publish_time=t)
                n += 1
        w.finish()
    s = replay(binary, bag, work / "out1.mcap")
    if s["undecodable"] != 0 or s["messages"] < n - 8:
        fail("mcap-ros2-support bag: %r (wrote %d)" % (s, n))
    st = last_state(work / "out1.mcap")
    if st.light != 60.0 or st.user <= 0.0:
        fail("mcap-ros2-support bag: light %.1f user %.1f" % (st.light, st.user))
    print("mcap-ros2-support bag: %d messages replayed, light %.0f, user %.1f" % (s["messages"], st.light, st.user))

    # 2. rosbags writes a rosbag2 directory with light only.
    ts = get_typestore(Stores.ROS2_HUMBLE)
    Illuminance = ts.types["sensor_msgs/msg/Illuminance"]
    Header = ts.types["std_msgs/msg/Header"]
    Time = ts.types["builtin_interfaces/msg/Time"]
    rb = work / "from_rosbags"
    with RosbagsWriter(rb, version=8, storage_plugin=StoragePlugin.MCAP) as w:
        conn = w.add_connection("/mini/light", "sensor_msgs/msg/Illuminance", typestore=ts)
        for k in range(50):
            t = T0 + k * 200_000_000
            msg = Illuminance(header=Header(stamp=Time(sec=t // 10**9, nanosec=t % 10**9), frame_id="lux"),
                              illuminance=300.0, variance=0.0)
            w.write(conn, t, ts.serialize_cdr(msg, "sensor_msgs/msg/Illuminance"))
    s = replay(binary, rb, work / "out2.mcap")
    if s["undecodable"] != 0 or s["messages"] < 46:
        fail("rosbags bag: %r" % (s,))
    st = last_state(work / "out2.mcap")
    if st.light != 60.0:
        fail("rosbags bag: light %.1f" % st.light)
    print("rosbags bag (rosbag2 directory): %d messages replayed, light %.0f" % (s["messages"], st.light))


if __name__ == "__main__":
    main(*sys.argv[1:4])
