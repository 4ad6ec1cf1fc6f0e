"""test_node_rclpy.py: the built cloth_node as a process, checked by a real rclpy (Fast DDS) peer.

Topics, types and field layouts; delivered rates; the rcl_interfaces parameter services (list,
get, set, describe, a rejected value, a live integrator switch); ~/reset and ~/pause; TF input
and the Skeleton topic published by rclpy, moving the cloth; bad inputs; two namespaces; SIGINT.

Run after `source launch_scripts/env.sh` (tests/python/run_python_tests.sh does it), with the node
built (`bash launch_scripts/build.sh`; launch_scripts/run_tests.sh builds it first):
    .venv/bin/python -m pytest tests/python/test_node_rclpy.py -q
Environment: CLOTH_NODE (default target/release/cloth_node). The module runs in its own leased
ROS domain (conftest.py), DDS on loopback; the process helpers and the peer are node_peer.py's.
Every wait has a timeout.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

CANONICAL = (
    "pelvis spine chest neck head left_hip left_knee left_ankle left_foot right_hip right_knee right_ankle "
    "right_foot left_shoulder left_elbow left_wrist right_shoulder right_elbow right_wrist"
).split()
# The parameters INTERFACE.md promises every test.
INTERFACE_PARAMETERS = [
    "integrator", "sim.rate_hz", "sim.dt", "cloth.stretch_stiffness", "cloth.shear_stiffness",
    "cloth.bend_stiffness", "cloth.mass", "cloth.damping", "collision.stiffness", "collision.damping",
    "collision.friction", "skeleton.source", "skeleton.fixed_frame", "skeleton.frame_prefix",
    "skeleton.frame_suffix", "skeleton.preset",
]

pytestmark = pytest.mark.usefixtures("ros_env")

from rclpy.parameter import Parameter, parameter_value_to_python  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from rclpy.serialization import deserialize_message  # noqa: E402

from node_peer import (  # noqa: E402
    NODE, REPO, NodeProc, Peer, Recorder, diag_since, diag_values, markers_recorder, points_recorder, wait_for, xyz)

sys.path.insert(0, str(REPO / "tests" / "data"))
import generate_fixtures as fixtures  # noqa: E402  (the fixture dancer: a second, independent body)


def declared_parameters() -> list[str]:
    """The node's declared parameter names, from `cloth_node --help` (no DDS involved)."""
    out = subprocess.run([str(NODE), "--help"], capture_output=True, text=True, timeout=10)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.split("Parameters (name, type, default: description):", 1)[1].splitlines()
    return [ln.split()[0] for ln in lines if ln.startswith("  ") and "(" in ln]


# ---------------------------------------------------------------- parameters
def list_parameters(peer, node: NodeProc) -> list[str]:
    from rcl_interfaces.srv import ListParameters
    return list(peer.call(ListParameters, node.fqn("list_parameters"), ListParameters.Request()).result.names)


def get_parameters(peer, node: NodeProc, names: list[str]) -> list:
    from rcl_interfaces.srv import GetParameters
    r = peer.call(GetParameters, node.fqn("get_parameters"), GetParameters.Request(names=names))
    return [parameter_value_to_python(v) for v in r.values]


def set_parameter(peer, node: NodeProc, name: str, value):
    from rcl_interfaces.srv import SetParameters
    req = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
    return peer.call(SetParameters, node.fqn("set_parameters"), req).results[0]


def describe(peer, node: NodeProc, names: list[str]) -> list:
    from rcl_interfaces.srv import DescribeParameters
    return list(peer.call(DescribeParameters, node.fqn("describe_parameters"),
                          DescribeParameters.Request(names=names)).descriptors)


# ---------------------------------------------------------------- skeleton publishers (rclpy)
def pose_at(t: float, offset_x: float) -> dict[str, np.ndarray]:
    """The fixture dancer's canonical joints at t, moved offset_x along x."""
    s = fixtures.dance(t)
    return {j: s.joints[j][1] + np.array([offset_x, 0.0, 0.0]) for j in CANONICAL}


class Mover:
    """Publishes a body at 60 Hz, stamped with the wall clock: still until `release()`, then moving +x at 0.2 m/s by 0.4 m.

    The move starts when a test says so (after the node has reported clouds of the still body), not at a
    guessed wall-clock time: a node slow to start on a loaded machine then still has a "before".
    """

    def __init__(self, send, shift: float = 0.4, speed: float = 0.2):
        self.send, self.shift, self.speed = send, shift, speed
        self.stop = threading.Event()
        self.t0 = time.time()
        self.t_move: float | None = None  # wall (= stamp) time the move started
        self.base = 0.0  # x offset before the move
        self.stamps: list[float] = []
        self.bad = None  # a callable (good_sample_args) -> list of extra bad sends, set by a test
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def offset(self, now: float) -> float:
        if self.t_move is None:
            return self.base
        return self.base + min(self.shift, max(0.0, (now - self.t_move) * self.speed))

    def release(self) -> float:
        """Starts the move now (from wherever the body is); returns its start time, a stamp of the samples."""
        now = time.time()
        self.base, self.t_move = self.offset(now), now
        return now

    def _run(self):
        k = 0
        while not self.stop.is_set() and k < 60 * 120:  # bounded: two minutes at most
            now = time.time()
            joints = pose_at(now - self.t0, self.offset(now))
            self.send(now, joints)
            self.stamps.append(now)
            bad = self.bad
            if bad is not None:
                bad(now, joints)
            k += 1
            time.sleep(max(0.0, self.t0 + k / 60.0 - time.time()))

    def close(self):
        self.stop.set()
        self.thread.join(timeout=2)


def stamped_after(rec: Recorder, t: float) -> list:
    """The clouds the node stamped after stamp `t` (its own report of which input it has followed)."""
    return [i for i in list(rec.items) if i[1] is not None and i[1] > t]


def wait_publishing(rec: Recorder, mover: Mover, what: str, n: int = 10) -> float:
    """Waits for `n` clouds stamped after the mover's latest sample; returns that sample's stamp."""
    t = mover.stamps[-1] if mover.stamps else mover.t0
    wait_for(lambda: len(stamped_after(rec, t)) >= n, 20, f"{what}: {n} clouds stamped after {t:.2f}")
    return t


def stamp_msg(t: float):
    from builtin_interfaces.msg import Time
    sec = int(math.floor(t))
    return Time(sec=sec, nanosec=min(999_999_999, int(round((t - sec) * 1e9))))


def centroid_between(rec: Recorder, t0: float, t1: float) -> np.ndarray:
    """Mean particle position of the last 5 clouds stamped in [t0, t1)."""
    items = [i for i in list(rec.items) if i[1] is not None and t0 <= i[1] < t1]
    assert items, f"no clouds stamped in [{t0:.2f}, {t1:.2f})"
    return np.mean([xyz(i[2]).mean(axis=0) for i in items[-5:]], axis=0)


def check_follows(rec: Recorder, mover: Mover, what: str):
    """The cloth's centroid moves with the body: ~0.4 m in x once the body has moved.

    Every window comes from the stamps the node put on its clouds (the input's stamps): "before" is the
    clouds of the still body it has published, "after" those stamped once the move is over and settled.
    """
    # The node follows the still body: clouds stamped from its samples, whenever the node got going.
    still_from = mover.stamps[-1] if mover.stamps else mover.t0
    wait_for(lambda: len(stamped_after(rec, still_from)) >= 5, 20, f"{what}: clouds of the still body")
    t_move = mover.release()
    t_end = t_move + mover.shift / mover.speed + 1.2  # moved, then 1.2 s to settle
    settled = (t_end - 0.3, t_end + 1.0)
    wait_for(lambda: len([i for i in list(rec.items) if i[1] is not None and settled[0] <= i[1] < settled[1]]) >= 3,
             t_end - time.time() + 20, f"{what}: clouds stamped after the move")
    before = centroid_between(rec, still_from, t_move)
    after = centroid_between(rec, *settled)
    dx = after[0] - before[0]
    assert 0.25 < dx < 0.55, f"{what}: the cloth moved {dx:.3f} m in x for a 0.4 m body move (before {before}, after {after})"
    assert abs(after[1] - before[1]) < 0.15, f"{what}: the cloth drifted in y: {before} -> {after}"
    # Stamps are the input's: inside the span of what was published (no wall-clock stamps of its own).
    stamps = [i[1] for i in list(rec.items) if i[1] is not None and i[1] >= mover.t0]
    assert stamps and min(stamps) >= mover.stamps[0] - 1e-6 and max(stamps) <= mover.stamps[-1] + 0.05


# ---------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def peer(ros_domain):
    from diagnostic_msgs.msg import DiagnosticArray
    p = Peer()
    p.diagnostics = Recorder(p, DiagnosticArray, "/diagnostics", stamp_offset=4, keep=50)
    yield p
    p.close()


@pytest.fixture(scope="module")
def demo(peer):
    n = NodeProc("/t_demo")
    n.points = points_recorder(peer, n.topic("cloth/points"))
    n.markers = markers_recorder(peer, n.topic("cloth/markers"))
    wait_for(lambda: n.points.count > 3 and n.markers.count > 3, 10, "the demo node's first clouds and markers")
    yield n
    n.kill()


@pytest.fixture(scope="module")
def topic_node(peer):
    from cloth_sim.msg import Skeleton
    from geometry_msgs.msg import Point
    n = NodeProc("/t_topic", "skeleton.source:=topic")
    n.points = points_recorder(peer, n.topic("cloth/points"))
    pub = peer.node.create_publisher(Skeleton, n.topic("skeleton"), 10)

    def send(t, joints, names=None, positions=None, confidences=None, stamp=None):
        m = Skeleton()
        m.header.stamp = stamp_msg(t if stamp is None else stamp)
        m.header.frame_id = "world"
        m.joint_names = list(joints) if names is None else names
        pts = [joints[j] for j in joints] if positions is None else positions
        m.positions = [Point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in pts]
        m.confidences = [1.0] * len(m.joint_names) if confidences is None else confidences
        pub.publish(m)

    n.send = send
    wait_for(lambda: pub.get_subscription_count() > 0, 10, "the node's skeleton subscription")
    n.mover = Mover(send)
    yield n
    n.mover.close()
    n.kill()


# ---------------------------------------------------------------- topics and types
def test_topics_services_and_types_are_the_interface(peer, demo):
    want = {
        demo.topic("cloth/points"): "sensor_msgs/msg/PointCloud2",
        demo.topic("cloth/markers"): "visualization_msgs/msg/MarkerArray",
        "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
        "/tf": "tf2_msgs/msg/TFMessage",
    }

    def topics_ok():
        got = dict(peer.node.get_topic_names_and_types())
        return all(t in got.get(name, []) for name, t in want.items()) and got
    got = wait_for(topics_ok, 10, f"topics {want}")
    assert got[demo.topic("cloth/points")] == ["sensor_msgs/msg/PointCloud2"]

    services = {
        "reset": "std_srvs/srv/Trigger", "pause": "std_srvs/srv/SetBool",
        "list_parameters": "rcl_interfaces/srv/ListParameters", "get_parameters": "rcl_interfaces/srv/GetParameters",
        "set_parameters": "rcl_interfaces/srv/SetParameters",
        "set_parameters_atomically": "rcl_interfaces/srv/SetParametersAtomically",
        "describe_parameters": "rcl_interfaces/srv/DescribeParameters",
        "get_parameter_types": "rcl_interfaces/srv/GetParameterTypes",
    }

    def services_ok():
        got = dict(peer.node.get_service_names_and_types())
        return all(t in got.get(demo.fqn(s), []) for s, t in services.items())
    wait_for(services_ok, 10, f"services of {demo.fqn()}: {services}")


def test_points_are_xyz_float32_first_in_world_with_advancing_stamps(peer, demo):
    from sensor_msgs.msg import PointField
    item = demo.points.latest()
    m = demo.points.decode(item)
    names = [f.name for f in m.fields]
    assert names[:3] == ["x", "y", "z"], names
    for f, off in zip(m.fields[:3], (0, 4, 8)):
        assert (f.offset, f.datatype, f.count) == (off, PointField.FLOAT32, 1), (f.name, f.offset, f.datatype, f.count)
    assert not m.is_bigendian and m.point_step >= 12
    assert m.row_step == m.point_step * m.width and len(m.data) == m.row_step * m.height
    assert m.header.frame_id == "world"
    pts = xyz(item[2])
    assert len(pts) > 100 and np.isfinite(pts).all()
    # A skirt on a standing adult: between the ankles and the chest, near the origin.
    assert 0.2 < pts[:, 2].min() and pts[:, 2].max() < 1.4 and np.abs(pts[:, :2]).max() < 1.0, pts.min(0)
    # Demo stamps follow the wall clock, frame after frame.
    t0 = time.time()
    stamps = [i[1] for i in wait_for(lambda: (lambda s: len(s) > 30 and s)(demo.points.since(t0)),
                                      20, "30 more clouds")]
    assert all(b > a for a, b in zip(stamps, stamps[1:])), stamps[:20]
    # The wall clock's time (not a latency bound: within seconds, not from another epoch).
    assert abs(stamps[-1] - time.time()) < 10.0, f"stamp {stamps[-1]} vs wall clock {time.time()}"
    assert diag_values(peer, demo)["particles"] == str(len(pts))


def test_markers_are_a_visible_cloth_mesh_and_body_capsules(demo):
    from visualization_msgs.msg import Marker
    item = demo.markers.latest()
    arr = demo.markers.decode(item)
    by_ns: dict[str, list] = {}
    for m in arr.markers:
        by_ns.setdefault(m.ns, []).append(m)
    assert "cloth" in by_ns and "body" in by_ns, sorted(by_ns)
    mesh = [m for m in by_ns["cloth"] if m.type == Marker.TRIANGLE_LIST and m.action == Marker.ADD]
    assert len(mesh) == 1, [(m.type, m.action) for m in by_ns["cloth"]]
    mesh = mesh[0]
    assert mesh.header.frame_id == "world" and mesh.header.stamp.sec > 0
    assert len(mesh.points) > 0 and len(mesh.points) % 3 == 0
    o = mesh.pose.orientation
    assert (o.x, o.y, o.z, o.w) == (0.0, 0.0, 0.0, 1.0)
    assert (mesh.scale.x, mesh.scale.y, mesh.scale.z) == (1.0, 1.0, 1.0)
    assert mesh.color.a > 0.1 or (len(mesh.colors) == len(mesh.points) and min(c.a for c in mesh.colors) > 0.1)
    assert len(mesh.colors) in (0, len(mesh.points))
    v = np.array([(p.x, p.y, p.z) for p in mesh.points])
    assert np.isfinite(v).all()
    # The mesh and the cloud of one frame carry the same stamp.
    stamp = mesh.header.stamp.sec + mesh.header.stamp.nanosec * 1e-9
    assert any(abs(i[1] - stamp) < 1e-6 for i in list(demo.points.items)), "no cloud with the markers' stamp"
    body = [m for m in by_ns["body"] if m.action == Marker.ADD]
    assert len(body) >= 5, len(body)
    for m in body:
        assert m.header.frame_id == "world" and m.color.a > 0.1
        q = m.pose.orientation
        assert abs(q.x**2 + q.y**2 + q.z**2 + q.w**2 - 1) < 1e-3, (m.id, q)
        assert min(m.scale.x, m.scale.y, m.scale.z) > 0, (m.id, m.scale)


def test_diagnostics_about_once_a_second_with_the_documented_values(peer, demo):
    t0 = time.time()
    wait_for(lambda: len(peer.diagnostics.since(t0)) >= 2, 4, "two /diagnostics messages")
    items = peer.diagnostics.since(t0)
    assert items[-1][0] - items[0][0] > 0.5
    msg = peer.diagnostics.decode(items[-1])
    ours = [s for s in msg.status if s.hardware_id == "cloth_sim" or "cloth_sim" in s.name]
    assert ours, [s.name for s in msg.status]
    keys = {kv.key for kv in ours[0].values}
    for k in ("step_time_ms", "substeps", "particles", "capsules", "max_penetration_m", "energy_j",
              "samples_rejected"):
        assert k in keys, (k, sorted(keys))


def test_points_and_markers_keep_coming_with_increasing_stamps(peer, demo):
    # Functional, not a speed test (rates and latency: tests/python/measure_delivery.py): 60 new
    # frames of each kind arrive (generous bound), stamps increasing. (The demo ticks on the wall
    # clock and skips ticks when behind, so stamp gaps are not whole periods on a loaded machine.)
    assert get_parameters(peer, demo, ["sim.rate_hz"]) == [60.0]
    t0 = time.time()
    for rec in (demo.points, demo.markers):
        items = wait_for(lambda: (lambda s: len({i[1] for i in s}) >= 60 and s)(rec.since(t0)), 30,
                         f"60 new {rec.msg_type.__name__} frames")
        stamps = [i[1] for i in items]
        assert all(b >= a for a, b in zip(stamps, stamps[1:])), stamps[:20]


# ---------------------------------------------------------------- parameters
def test_list_parameters_names_every_interface_parameter(peer, demo):
    # What `ros2 param list` asks: no prefixes, any depth. The reply is over 1.4 KB.
    names = list_parameters(peer, demo)
    missing = [n for n in INTERFACE_PARAMETERS if n not in names]
    assert not missing, f"not listed: {missing}"
    assert len(names) == len(set(names)) and len(names) > len(INTERFACE_PARAMETERS)


def test_get_parameters_answers_typed_values(peer, demo):
    names = ["integrator", "skeleton.source", "skeleton.fixed_frame", "collision.friction", "garment.columns",
             "no.such.parameter"]
    got = dict(zip(names, get_parameters(peer, demo, names)))
    assert got["integrator"] == "fb_euler" and got["skeleton.source"] == "demo"
    assert got["skeleton.fixed_frame"] == "world" and isinstance(got["collision.friction"], float)
    assert isinstance(got["garment.columns"], int) and got["garment.columns"] >= 3
    assert got["no.such.parameter"] is None  # PARAMETER_NOT_SET, as rclcpp answers


def test_describe_gives_descriptions_types_and_ranges(peer, demo):
    from rcl_interfaces.msg import ParameterType
    d = {}
    for k in range(0, len(INTERFACE_PARAMETERS), 3):  # small requests, as `ros2 param describe a b c` sends
        batch = INTERFACE_PARAMETERS[k:k + 3]
        descs = describe(peer, demo, batch)
        assert [x.name for x in descs] == batch
        d.update({x.name: x for x in descs})
    no_text = [n for n, x in d.items() if not x.description.strip()]
    assert not no_text, f"no description: {no_text}"
    fr = d["collision.friction"]
    assert fr.type == ParameterType.PARAMETER_DOUBLE and len(fr.floating_point_range) == 1
    assert fr.floating_point_range[0].from_value == 0.0 and fr.floating_point_range[0].to_value > 0.0
    ranged = [n for n, x in d.items() if x.type == ParameterType.PARAMETER_DOUBLE and x.floating_point_range]
    doubles = [n for n, x in d.items() if x.type == ParameterType.PARAMETER_DOUBLE]
    assert ranged == doubles, f"doubles without a range: {sorted(set(doubles) - set(ranged))}"
    assert d["integrator"].type == ParameterType.PARAMETER_STRING
    assert "rk4" in d["integrator"].additional_constraints or "rk4" in d["integrator"].description
    assert len(describe(peer, demo, ["garment.columns"])[0].integer_range) == 1


def test_describe_every_declared_parameter_in_one_request(peer, demo):
    # What rqt_reconfigure asks: every name at once (a reply of several KB).
    names = declared_parameters()
    assert set(INTERFACE_PARAMETERS) <= set(names)
    descs = describe(peer, demo, names)
    assert [x.name for x in descs] == names
    assert all(x.description.strip() for x in descs)


def test_a_large_reply_leaves_the_service_answering(peer, demo):
    # A reply far above one Ethernet datagram (several KB), then small ones on the same client: a lost
    # fragmented reply would stall the reliable reply stream and silence the service for this client.
    names = declared_parameters() * 4
    values = get_parameters(peer, demo, names)
    assert len(values) == len(names) and values[names.index("integrator")] == "fb_euler"
    for _ in range(3):
        assert get_parameters(peer, demo, ["skeleton.source"]) == ["demo"]


def test_a_rejected_value_names_the_parameter_and_range_and_changes_nothing(peer, demo):
    before = get_parameters(peer, demo, ["collision.friction"])[0]
    r = set_parameter(peer, demo, "collision.friction", -1.0)
    assert not r.successful
    assert "collision.friction" in r.reason and "0" in r.reason and "2" in r.reason, r.reason
    assert get_parameters(peer, demo, ["collision.friction"])[0] == before
    r = set_parameter(peer, demo, "integrator", "verlet")
    assert not r.successful and "integrator" in r.reason and "rk4" in r.reason, r.reason
    r = set_parameter(peer, demo, "collision.friction", "slippery")  # wrong type
    assert not r.successful and "collision.friction" in r.reason, r.reason
    assert get_parameters(peer, demo, ["collision.friction", "integrator"]) == [before, "fb_euler"]


def test_live_integrator_switch(peer, demo):
    from rcl_interfaces.msg import ParameterEvent
    events = []
    sub = peer.node.create_subscription(ParameterEvent, "/parameter_events", events.append, 10)
    try:
        wait_for(lambda: sub.get_publisher_count() > 0, 5, "a /parameter_events publisher")
        for name in ("rk4", "fb_euler"):
            r = set_parameter(peer, demo, "integrator", name)
            assert r.successful, r.reason
            assert get_parameters(peer, demo, ["integrator"]) == [name]
            t0 = time.time()
            wait_for(lambda: any(d.get("integrator") == name for d in diag_since(peer, demo, t0)), 10,
                     f"diagnostics reporting integrator {name}")
            fresh = wait_for(lambda: (lambda f: len(f) > 30 and f)(demo.points.since(t0)), 20,
                             f"30 clouds after the switch to {name}")
            assert all(np.isfinite(xyz(i[2])).all() for i in fresh[-10:])
        wait_for(lambda: any(p.name == "integrator" for e in events for p in e.changed_parameters
                             if e.node == demo.fqn()), 5, "a ParameterEvent for integrator")
    finally:
        peer.node.destroy_subscription(sub)


def speeds(raw: bytes) -> np.ndarray:
    """The cloud's `speed` field (float32 at offset 16, after x y z penetration)."""
    from sensor_msgs.msg import PointCloud2
    m = deserialize_message(raw, PointCloud2)
    f = {fld.name: fld.offset for fld in m.fields}
    dt = np.dtype({"names": ["s"], "formats": ["<f4"], "offsets": [f["speed"]], "itemsize": m.point_step})
    return np.frombuffer(bytes(m.data), dtype=dt, count=m.width * m.height)["s"]


def test_reset_puts_the_cloth_back_on_the_body_and_counts(peer, demo):
    from std_srvs.srv import Trigger
    before = int(diag_values(peer, demo)["resets"])
    t0 = time.time()
    r = peer.call(Trigger, demo.fqn("reset"), Trigger.Request())
    assert r.success, r.message
    # The cloth placed on the body again: one cloud at rest (every speed exactly 0; a dancing
    # cloth is never all at rest), finite, then the cloth moves on from there.
    placed = wait_for(lambda: next((i for i in demo.points.since(t0) if not speeds(i[2]).any()), None), 10,
                      "a cloud of the cloth placed at rest after ~/reset")
    assert np.isfinite(xyz(placed[2])).all()
    wait_for(lambda: any(i[1] > placed[1] and speeds(i[2]).any() for i in demo.points.since(t0)), 10,
             "the cloth moving again after the reset")
    d = wait_for(lambda: next((d for d in diag_since(peer, demo, time.time() - 0.01)
                               if int(d["resets"]) > before), None), 10, "diagnostics counting the reset")
    # (At least one: on a loaded machine a rollback can add its own reset; the rest check above
    # is what tells this reset happened.)
    assert int(d["resets"]) >= before + 1, (before, d["resets"])


def test_pause_stops_new_stamps_and_resume_restarts_them(peer, demo):
    from std_srvs.srv import SetBool
    try:
        r = peer.call(SetBool, demo.fqn("pause"), SetBool.Request(data=True))
        assert r.success, r.message
        # The paused diagnostics carry the stamp of the node's last frame: nothing may come after it.
        t_ask = time.time()
        paused = wait_for(lambda: next((i for i in peer.diagnostics.since(t_ask) if any(
            s.name.startswith(f"{demo.fqn()}:") and any(kv.key == "paused" and kv.value == "true" for kv in s.values)
            for s in peer.diagnostics.decode(i).status)), None), 10, "diagnostics reporting the pause")
        last = paused[1]
        time.sleep(1.0)
        newer = [i[1] for i in stamped_after(demo.points, last + 1e-6)]
        assert not newer, f"{len(newer)} new stamps while paused (after the paused diagnostics' {last:.3f})"
    finally:
        r = peer.call(SetBool, demo.fqn("pause"), SetBool.Request(data=False))
    assert r.success, r.message
    wait_for(lambda: len(stamped_after(demo.points, last)) > 10, 10, "new stamps after resuming")


# ---------------------------------------------------------------- inputs from rclpy
@pytest.fixture(scope="module")
def tf_node(peer):
    from geometry_msgs.msg import TransformStamped
    from tf2_msgs.msg import TFMessage
    n = NodeProc("/t_tf", "skeleton.source:=tf", "skeleton.frame_prefix:=tft/")
    n.points = points_recorder(peer, n.topic("cloth/points"))
    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
    pub = peer.node.create_publisher(TFMessage, "/tf", qos)

    def send(t, joints, stamp=None, nan_joint=None):
        msg = TFMessage()
        for j, p in joints.items():
            ts = TransformStamped()
            ts.header.stamp = stamp_msg(t if stamp is None else stamp)
            ts.header.frame_id = "world"
            ts.child_frame_id = f"tft/{j}"
            x, y, z = (float("nan"),) * 3 if j == nan_joint else map(float, p)
            ts.transform.translation.x, ts.transform.translation.y, ts.transform.translation.z = x, y, z
            ts.transform.rotation.w = 1.0
            msg.transforms.append(ts)
        pub.publish(msg)

    n.send = send
    wait_for(lambda: pub.get_subscription_count() > 0, 10, "the node's /tf subscription")
    n.mover = Mover(send)
    yield n
    n.mover.close()
    n.kill()


def test_tf_input_moves_the_cloth_with_the_body(tf_node):
    check_follows(tf_node.points, tf_node.mover, "tf input")
    assert all(np.isfinite(xyz(i[2])).all() for i in list(tf_node.points.items)[-20:])


def test_a_tf_node_says_what_it_waits_for():
    n = NodeProc("/t_waits", "skeleton.source:=tf", "skeleton.frame_prefix:=nobody/")
    try:
        line = wait_for(lambda: next((ln for ln in n.lines if "waiting for /tf" in ln), None), 10,
                        "a log line naming what the node waits for")
        assert "nobody/pelvis" in line and "`world`" in line, line
    finally:
        n.kill()


@pytest.mark.parametrize("kind", ["nan_pelvis", "backward_stamp"])
def test_bad_tf_input_leaves_the_node_publishing_finite_points(peer, tf_node, kind):
    def bad(t, joints):
        if kind == "nan_pelvis":
            tf_node.send(t + 0.008, joints, nan_joint="pelvis")
        else:
            tf_node.send(t, {j: p + np.array([0.0, 0.3, 0.0]) for j, p in joints.items()},
                         stamp=backward_of(tf_node.mover))

    wait_publishing(tf_node.points, tf_node.mover, "the tf node publishing")
    before = int(diag_values(peer, tf_node, timeout=5)["tf_errors"])
    t0 = time.time()
    s0 = tf_node.mover.stamps[-1]  # the last good sample before the bad ones
    tf_node.mover.bad = bad
    try:
        time.sleep(0.6)
    finally:
        tf_node.mover.bad = None
    s1 = tf_node.mover.stamps[-1]
    wait_for(lambda: stamped_after(tf_node.points, s1), 10, f"{kind}: a cloud stamped after the bad input")
    during = stamped_after(tf_node.points, s0)
    if kind == "nan_pelvis":  # each NaN transform refused and counted by this node
        wait_for(lambda: any(int(d["tf_errors"]) - before >= 10 for d in diag_since(peer, tf_node, t0)), 15,
                 f"tf_errors of {tf_node.fqn()} rising by 10 from {before}")
    for i in during:
        p = xyz(i[2])
        assert np.isfinite(p).all(), f"{kind}: non-finite points"
        assert abs(p.mean(axis=0)[1]) < 0.2, f"{kind}: the cloth followed a bad sample to {p.mean(axis=0)}"


def test_skeleton_topic_moves_the_cloth_with_the_body(topic_node):
    check_follows(topic_node.points, topic_node.mover, "Skeleton topic")


def backward_of(mover: Mover) -> float:
    """A stamp behind what the node has taken: 1 ms before the good sample sent two before the
    current one.

    "t - 50 ms" after a good sample at t is behind only if that sample arrived; on a loaded machine
    a best-effort sample can be lost while the sender stalls for more than 50 ms, and the "bad" one
    is then newer than anything the node has. This one is behind unless three good samples in a row
    were lost. (The node's clouds are no reference: on a loaded machine they arrive a second late.)
    """
    return mover.stamps[-3] - 0.001


def _bad_sender(kind: str, node):
    """A function sending one bad Skeleton of `kind` to `node` after each good one (at the good sample's time t)."""
    send = node.send

    def bad(t, joints):
        names, pos = list(joints), [joints[j].copy() for j in joints]
        if kind == "nan_joint":
            pos[CANONICAL.index("left_knee")][0] = float("nan")
            send(t + 0.008, joints, positions=pos)
        elif kind == "infinite_joint":
            pos[CANONICAL.index("pelvis")][2] = float("inf")
            send(t + 0.008, joints, positions=pos)
        elif kind == "mismatched_lengths":
            send(t + 0.008, joints, positions=pos[:-3])
        elif kind == "mismatched_confidences":
            send(t + 0.008, joints, confidences=[1.0] * 4)
        elif kind == "repeated_stamp":
            send(t, joints, positions=[p + np.array([0.0, 0.3, 0.0]) for p in pos], stamp=t)
        elif kind == "backward_stamp":
            send(t, joints, positions=[p + np.array([0.0, 0.3, 0.0]) for p in pos], stamp=backward_of(node.mover))
        elif kind == "absurd_values":
            pos[CANONICAL.index("pelvis")] = np.array([1e9, -1e9, 1e30])
            send(t + 0.008, joints, positions=pos)
        elif kind == "low_confidence":
            send(t + 0.008, joints, positions=[p + np.array([0.0, 0.3, 0.0]) for p in pos],
                 confidences=[0.01] * len(names))
        elif kind == "unknown_joints":
            send(t + 0.008, joints, names=[f"bone{i}" for i in range(len(names))])
        elif kind == "empty":
            send(t + 0.008, joints, names=[], positions=[], confidences=[])
        else:
            raise ValueError(kind)
    return bad


# The counter of the node's diagnostics each bad kind must raise (and nothing else sent raises).
BAD_COUNTER = {
    "nan_joint": "input_joints_non_finite", "infinite_joint": "input_joints_non_finite",
    "mismatched_lengths": "input_decode_errors", "mismatched_confidences": "input_decode_errors",
    "repeated_stamp": "input_rejected_repeated_stamp", "backward_stamp": "input_rejected_backward_stamp",
    "absurd_values": "input_joints_absurd",
    "low_confidence": "input_rejected_unusable",  # every joint below min_confidence: nothing usable left
    "unknown_joints": "input_unknown_names", "empty": "input_rejected_unusable",
}
BAD_KINDS = list(BAD_COUNTER)


@pytest.mark.parametrize("kind", BAD_KINDS)
def test_bad_skeleton_input_leaves_the_node_publishing_finite_points(peer, topic_node, kind):
    mover = topic_node.mover
    counter = BAD_COUNTER[kind]
    wait_publishing(topic_node.points, mover, "the topic node publishing")
    before = int(diag_values(peer, topic_node, timeout=5)[counter])
    t0 = time.time()
    s0 = mover.stamps[-1]  # the last good sample before the bad ones
    mover.bad = _bad_sender(kind, topic_node)
    try:
        time.sleep(0.6)
    finally:
        mover.bad = None
    s1 = mover.stamps[-1]
    # The cloud stamped after the last bad sample: the good input goes on being followed.
    wait_for(lambda: stamped_after(topic_node.points, s1), 10, f"{kind}: a cloud stamped after the bad input")
    during = stamped_after(topic_node.points, s0)
    followed = []
    for i in during:
        p = xyz(i[2])
        assert np.isfinite(p).all(), f"{kind}: non-finite points"
        # The bad samples put the body 0.3 m aside or far away: the cloth must not follow them.
        c = p.mean(axis=0)
        if not (abs(c[1]) < 0.2 and abs(c[0]) < 0.3 + mover.shift):
            followed.append(c)
    # The Skeleton subscription is best effort: a good sample lost on a loaded machine makes
    # the repeat after it a new stamp, and that one bad sample is taken. Not more than a few.
    assert len(followed) <= max(2, len(during) // 10), f"{kind}: the cloth followed bad samples: {followed[:5]}"
    stamps = [i[1] for i in during]
    assert all(b >= a for a, b in zip(stamps, stamps[1:])), f"{kind}: stamps went backwards"
    # The bad samples counted, under their own reason, by this node (about 36 were sent; a loaded
    # machine drops some of a best-effort stream). Waited for: diagnostics can arrive late.
    def raised():
        return next((d for d in diag_since(peer, topic_node, t0) if int(d[counter]) - before >= 3), None)
    wait_for(raised, 20, f"{kind}: {counter} of {topic_node.fqn()} rising by 3 from {before}")


# ---------------------------------------------------------------- two nodes, SIGINT
@pytest.fixture(scope="module")
def two(peer):
    a = NodeProc("/ns_a")
    b = NodeProc("/ns_b", "demo.origin_x:=2.0", "garment.columns:=24")
    a.points, b.points = points_recorder(peer, a.topic("cloth/points")), points_recorder(peer, b.topic("cloth/points"))
    wait_for(lambda: a.points.count > 20 and b.points.count > 20, 10, "clouds from both namespaces")
    yield a, b
    a.kill()
    b.kill()


def test_two_nodes_in_two_namespaces_do_not_cross(peer, two):
    a, b = two
    ca = [xyz(i[2]) for i in list(a.points.items)[-20:]]
    cb = [xyz(i[2]) for i in list(b.points.items)[-20:]]
    assert all(c[:, 0].mean() < 1.0 for c in ca) and all(c[:, 0].mean() > 1.0 for c in cb)
    na, nb = {len(c) for c in ca}, {len(c) for c in cb}
    assert len(na) == 1 and len(nb) == 1 and na != nb, (na, nb)
    # A parameter set on one node leaves the other alone.
    fb = get_parameters(peer, b, ["collision.friction"])[0]
    assert set_parameter(peer, a, "collision.friction", 1.5).successful
    assert get_parameters(peer, a, ["collision.friction"]) == [1.5]
    assert get_parameters(peer, b, ["collision.friction"]) == [fb]
    assert get_parameters(peer, b, ["garment.columns"]) == [24]


def test_two_demo_dancers_on_tf_under_their_namespaces(peer, two):
    from tf2_msgs.msg import TFMessage
    frames = set()
    sub = peer.node.create_subscription(TFMessage, "/tf", lambda m: frames.update(
        t.child_frame_id for t in m.transforms), 100)
    try:
        want = {f"{n.ns.strip('/')}/pelvis" for n in two}
        wait_for(lambda: want <= frames, 10, f"both dancers on /tf as {want}")
    finally:
        peer.node.destroy_subscription(sub)


def test_sigint_exits_0(two):
    # The exit is the event (generous bound); how fast is printed, not asserted.
    for n in two:
        rc, took = n.interrupt(15.0)
        print(f"{n.ns}: exit {rc} {took:.2f} s after SIGINT")
        assert rc == 0, f"{n.ns}: exit status {rc} after SIGINT ({took:.2f} s); log:\n{n.log()}"
