"""What the checks of suite.py share: the rclpy peer, starting and stopping
the node, service calls, and the record of checks."""

import hashlib
import os
import shutil
import signal
import subprocess
import threading
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from mini_decision_msgs.msg import ActionCommand, AgendaEvent, DecisionState, Touch
from rcl_interfaces.msg import Log
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Illuminance
from vision_msgs.msg import Detection2D, Detection2DArray, ObjectHypothesisWithPose

RMW = os.environ.get("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
NODE = "/mini_decision"
CLI = shutil.which("ros2") is not None
results = []
# Each fresh service client's first call, (service, seconds): a peer that
# waits seconds for its first answer sees a stalled robot.
first_calls = []


def check(name, ok, detail=""):
    results.append(bool(ok))
    line = ("PASS " if ok else "FAIL ") + name
    if detail and not ok:
        line += ": " + detail.strip().replace("\n", " | ")[:600]
    print(line, flush=True)
    return ok


def ros2(*args, timeout=30):
    """A ros2 CLI command: (return code, stdout and stderr)."""
    try:
        p = subprocess.run(["ros2", *args], capture_output=True, text=True, timeout=timeout)
        return p.returncode, p.stdout + p.stderr
    except subprocess.TimeoutExpired as e:
        return 124, "timed out after %ss: %s" % (timeout, (e.stdout or b"")[-300:])


def eventually(args, want, seconds=30):
    """Runs a ros2 command until `want(output)` holds: (ok, last output)."""
    deadline = time.time() + seconds
    out = ""
    while time.time() < deadline:
        rc, out = ros2(*args)
        if rc == 0 and want(out):
            return True, out
        time.sleep(1)
    return False, out


def policy_id(path):
    return hashlib.sha256(open(path, "rb").read()).hexdigest()[:12]


class Peer:
    """The rclpy side: publishes Mini's sensors and agenda, records what the
    node publishes. Spun in a thread of its own."""

    def __init__(self):
        self.node = rclpy.create_node("suite_peer")
        n = self.node
        sensor = QoSProfile(depth=5, reliability=ReliabilityPolicy.BEST_EFFORT)
        events = QoSProfile(depth=32, reliability=ReliabilityPolicy.RELIABLE)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.faces = n.create_publisher(Detection2DArray, "/mini/faces", sensor)
        self.light = n.create_publisher(Illuminance, "/mini/light", sensor)
        self.touch = n.create_publisher(Touch, "/mini/touch", events)
        self.agenda = n.create_publisher(AgendaEvent, "/mini/agenda", events)
        self.clock = n.create_publisher(Clock, "/clock", sensor)
        self.lock = threading.Lock()
        self.states, self.commands, self.logs, self.diagnostics = [], [], [], []
        keep = lambda store: (lambda m: self._keep(store, m))
        n.create_subscription(DecisionState, "/mini/decision/state", keep(self.states), 50)
        n.create_subscription(ActionCommand, "/mini/decision/action", keep(self.commands), latched)
        n.create_subscription(Log, "/rosout", keep(self.logs), 1000)
        n.create_subscription(DiagnosticArray, "/diagnostics", keep(self.diagnostics), 10)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(n)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()

    def _keep(self, store, m):
        with self.lock:
            store.append(m)

    def wait(self, store, pred, seconds=20, since=0):
        """The first message of `store` (from index `since`) for which `pred`
        holds, or None."""
        deadline = time.time() + seconds
        while time.time() < deadline:
            with self.lock:
                hit = next((m for m in store[since:] if pred(m)), None)
            if hit is not None:
                return hit
            time.sleep(0.05)
        return None

    def count(self, store):
        with self.lock:
            return len(store)

    def publish_sensors(self, face_score=0.95, lux=400.0):
        now = self.node.get_clock().now().to_msg()
        faces = Detection2DArray()
        faces.header.stamp, faces.header.frame_id = now, "camera"
        if face_score is not None:
            d = Detection2D()
            d.header = faces.header
            h = ObjectHypothesisWithPose()
            h.hypothesis.class_id, h.hypothesis.score = "face", face_score
            d.results.append(h)
            faces.detections.append(d)
        self.faces.publish(faces)
        light = Illuminance()
        light.header.stamp, light.header.frame_id = now, "light"
        light.illuminance = lux
        self.light.publish(light)


def start(args, log, extra=()):
    """The node in a session of its own: `--bin` when given, else `ros2 run
    mini_decision mini_decision_node`."""
    node = [args.bin, "node"] if args.bin else ["ros2", "run", "mini_decision",
                                                "mini_decision_node"]
    cmd = [*node, "--ros-args",
           "-p", "models_dir:=%s" % args.models_copy,
           "-p", "state_file:=%s" % os.path.join(args.work, "state-%s.json" % RMW), *extra]
    return subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)


def call(peer, srv_type, name, request, seconds=10):
    """One request from a fresh client, as a new peer makes it: the response
    (None when none came) and how long it took after the service was seen."""
    client = peer.node.create_client(srv_type, name)
    try:
        if not client.wait_for_service(timeout_sec=seconds):
            return None
        t0 = time.time()
        future = client.call_async(request)
        while not future.done() and time.time() < t0 + seconds:
            time.sleep(0.005)
        first_calls.append((name, time.time() - t0))
        return future.result() if future.done() else None
    finally:
        peer.node.destroy_client(client)


def node_seen(peer, name, seconds=20):
    """Whether rclpy's graph shows the node `name` ("/ns/node")."""
    deadline = time.time() + seconds
    while time.time() < deadline:
        if name in ["%s/%s" % (ns.rstrip("/"), n)
                    for n, ns in peer.node.get_node_names_and_namespaces()]:
            return True
        time.sleep(0.2)
    return False


def string_param(name, value):
    return Parameter(name=name, value=ParameterValue(type=ParameterType.PARAMETER_STRING,
                                                     string_value=value))


def change_state(peer, transition_id, label):
    req = ChangeState.Request(transition=Transition(id=transition_id, label=label))
    return call(peer, ChangeState, NODE + "/change_state", req)


def current_state(peer):
    r = call(peer, GetState, NODE + "/get_state", GetState.Request())
    return r.current_state.label if r else None


def stop(proc, sig=signal.SIGINT, seconds=10):
    if proc.poll() is None:
        os.killpg(proc.pid, sig)
    try:
        return proc.wait(seconds)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        return proc.wait()
