#!/usr/bin/env python3
"""fake_cloth_publisher.py: stands in for cloth_node in visualiser tests: a waving sheet (or a kinematic skirt) as PointCloud2 + TRIANGLE_LIST, body shapes, the dancer on /tf.

Run after `source launch_scripts/env.sh`:
    .venv/bin/python tests/python/fake_cloth_publisher.py [--ns /NS] [--rate 30] [--seconds 60] [--reliable] [--scene sheet|skirt]
Publishes `<ns>/cloth/points` (x, y, z float32 then an extra `speed` field, so readers must use the
field table), `<ns>/cloth/markers` (namespace `cloth`: the cloth as TRIANGLE_LIST; namespace `body`:
`sheet` gives a CYLINDER, a SPHERE, a SPHERE_LIST and a LINE_LIST capsule beside the sheet, `skirt`
a CYLINDER per bone of the dancer and a SPHERE_LIST of joints, with a skirt that follows the hips
(no physics)) and, unless --no-tf, the fixture dancer's canonical joints on /tf (`world` ->
`<joint>`). Stops by itself after --seconds.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, TransformStamped
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import PointCloud2, PointField
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "data"))
import generate_fixtures as fixtures  # noqa: E402  (the same dancer as the test bags)


def sheet(t: float, nx: int, nz: int) -> np.ndarray:
    """(nz, nx, 3) vertices of a 1 m x 0.8 m sheet hanging from z 1.6 m at x 0.7 m, waving in x."""
    u = np.linspace(-0.5, 0.5, nx)[None, :]
    v = np.linspace(0.0, 1.0, nz)[:, None]  # 0 at the top edge
    y = u + 0.0 * v
    z = 1.6 - 0.8 * v + 0.0 * u
    x = 0.7 + 0.12 * v * np.sin(2 * math.pi * (1.2 * u - 0.8 * t)) + 0.04 * v * v * math.sin(3 * t)
    return np.stack([x, y, z], axis=-1)


def skirt(t: float, sample, n_around: int, n_down: int) -> np.ndarray:
    """(n_down, n_around + 1, 3) vertices of a flared skirt hanging from the hips, its hem lagging the sway."""
    joints = sample.joints
    waist = (joints["pelvis"][1] + joints["spine"][1]) / 2
    lag = fixtures.dance(t - 0.25).joints["pelvis"][1]
    th = np.linspace(0, 2 * math.pi, n_around + 1)[None, :]
    v = np.linspace(0.0, 1.0, n_down)[:, None]
    radius = 0.17 + 0.20 * v + 0.015 * np.sin(6 * th + 4 * t) * v
    centre = waist[None, None, :] * (1 - v[..., None]) + (lag + np.array([0, 0, waist[2] - lag[2]]))[None, None, :] * v[..., None]
    x = centre[..., 0] + radius * np.cos(th)
    y = centre[..., 1] + radius * np.sin(th)
    z = waist[2] - 0.42 * v + 0.0 * th
    return np.stack([x, y, z], axis=-1)


BODY_RADII = {"pelvis": 0.13, "spine": 0.12, "chest": 0.13, "neck": 0.05, "left_hip": 0.08, "right_hip": 0.08,
              "left_knee": 0.055, "right_knee": 0.055, "left_ankle": 0.045, "right_ankle": 0.045,
              "left_shoulder": 0.045, "right_shoulder": 0.045, "left_elbow": 0.04, "right_elbow": 0.04}


def capsules(sample, stamp: Time) -> list[Marker]:
    """One CYLINDER per bone (radius of its upper joint) plus the joints as a SPHERE_LIST."""
    out = []
    bones = [("pelvis", "spine"), ("spine", "chest"), ("chest", "neck"), ("left_hip", "left_knee"),
             ("left_knee", "left_ankle"), ("right_hip", "right_knee"), ("right_knee", "right_ankle"),
             ("left_shoulder", "left_elbow"), ("left_elbow", "left_wrist"), ("right_shoulder", "right_elbow"),
             ("right_elbow", "right_wrist"), ("left_hip", "right_hip")]
    skin = (0.93, 0.76, 0.62, 1.0)
    for i, (a, b) in enumerate(bones):
        pa, pb = sample.joints[a][1], sample.joints[b][1]
        d = pb - pa
        length = float(np.linalg.norm(d))
        r = BODY_RADII.get(a, 0.05)
        m = marker("body", i, Marker.CYLINDER, stamp, skin, (2 * r, 2 * r, length), tuple((pa + pb) / 2))
        axis = np.cross([0.0, 0.0, 1.0], d / length)
        s = float(np.linalg.norm(axis))
        ang = math.atan2(s, float(d[2] / length))
        if s > 1e-9:
            axis = axis / s * math.sin(ang / 2)
            m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z = (float(a_) for a_ in axis)
            m.pose.orientation.w = math.cos(ang / 2)
        out.append(m)
    head = marker("body", len(bones), Marker.SPHERE, stamp, skin, (0.2, 0.2, 0.22), tuple(sample.joints["head"][1]))
    joints = marker("body", len(bones) + 1, Marker.SPHERE_LIST, stamp, skin, (0.09, 0.09, 0.09))
    joints.points = [Point(x=float(p[0]), y=float(p[1]), z=float(p[2]))
                     for n, (_, p) in sample.joints.items() if n in ("left_knee", "right_knee", "left_elbow", "right_elbow")]
    return out + [head, joints]


def triangles(grid: np.ndarray) -> np.ndarray:
    """Two triangles per grid cell, (T, 3, 3)."""
    a, b, c, d = grid[:-1, :-1], grid[1:, :-1], grid[1:, 1:], grid[:-1, 1:]
    return np.concatenate([np.stack([a, b, c], -2).reshape(-1, 3, 3), np.stack([a, c, d], -2).reshape(-1, 3, 3)])


def stamp_of(ns: int) -> Time:
    return Time(sec=ns // 10**9, nanosec=ns % 10**9)


def make_cloud(xyz: np.ndarray, speed: np.ndarray, stamp: Time) -> PointCloud2:
    n = len(xyz)
    rec = np.zeros(n, dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("speed", "<f4")])
    rec["x"], rec["y"], rec["z"], rec["speed"] = xyz[:, 0], xyz[:, 1], xyz[:, 2], speed
    msg = PointCloud2()
    msg.header.stamp, msg.header.frame_id = stamp, "world"
    msg.height, msg.width = 1, n
    msg.fields = [PointField(name=k, offset=4 * i, datatype=PointField.FLOAT32, count=1)
                  for i, k in enumerate(("x", "y", "z", "speed"))]
    msg.is_bigendian, msg.point_step, msg.row_step, msg.is_dense = False, 16, 16 * n, True
    msg.data = rec.tobytes()
    return msg


def marker(ns: str, mid: int, mtype: int, stamp: Time, rgba, scale=(1.0, 1.0, 1.0), pos=(0.0, 0.0, 0.0)) -> Marker:
    m = Marker()
    m.header.stamp, m.header.frame_id = stamp, "world"
    m.ns, m.id, m.type, m.action = ns, mid, mtype, Marker.ADD
    m.pose.position.x, m.pose.position.y, m.pose.position.z = pos
    m.pose.orientation.w = 1.0
    m.scale.x, m.scale.y, m.scale.z = scale
    m.color = ColorRGBA(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])
    return m


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ns", default="", help="namespace of the topics, e.g. /robot1")
    ap.add_argument("--rate", type=float, default=30.0, help="frames per second (default 30)")
    ap.add_argument("--seconds", type=float, default=60.0, help="stop after this long (default 60)")
    ap.add_argument("--grid", default="32x24", help="sheet particles WxH (default 32x24)")
    ap.add_argument("--reliable", action="store_true", help="reliable publishers (default best effort)")
    ap.add_argument("--no-tf", action="store_true", help="do not publish the dancer on /tf")
    ap.add_argument("--scene", choices=("sheet", "skirt"), default="sheet",
                    help="a sheet beside the dancer (default) or a skirt on her with body capsules")
    args = ap.parse_args()
    try:
        nx, nz = (int(v) for v in args.grid.lower().split("x"))
        assert nx >= 2 and nz >= 2
    except (ValueError, AssertionError):
        ap.error(f"--grid must be WxH with W, H >= 2 (got {args.grid!r})")
    ns = ("/" + args.ns.strip("/")) if args.ns.strip("/") else ""

    rclpy.init()
    node = rclpy.create_node("fake_cloth_publisher")
    rel = ReliabilityPolicy.RELIABLE if args.reliable else ReliabilityPolicy.BEST_EFFORT
    qos = QoSProfile(depth=5, history=HistoryPolicy.KEEP_LAST, reliability=rel)
    pub_points = node.create_publisher(PointCloud2, f"{ns}/cloth/points", qos)
    pub_markers = node.create_publisher(MarkerArray, f"{ns}/cloth/markers", qos)
    pub_tf = None
    if not args.no_tf:
        from tf2_msgs.msg import TFMessage

        pub_tf = node.create_publisher(TFMessage, "/tf", QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))

    t_start = time.monotonic()
    period = 1.0 / args.rate
    prev = None
    k = 0
    try:
        while time.monotonic() - t_start < args.seconds:
            t = k * period
            now = time.time_ns()
            stamp = stamp_of(now)
            sample = fixtures.dance(t)
            grid = sheet(t, nx, nz) if args.scene == "sheet" else skirt(t, sample, nx, nz)
            xyz = grid.reshape(-1, 3)
            speed = np.zeros(len(xyz)) if prev is None else np.linalg.norm(xyz - prev, axis=1) / period
            prev = xyz
            pub_points.publish(make_cloud(xyz, speed, stamp))

            cloth = marker("cloth", 0, Marker.TRIANGLE_LIST, stamp, (0.8, 0.15, 0.3, 1.0))
            cloth.points = [Point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in triangles(grid).reshape(-1, 3)]
            body = capsules(sample, stamp) if args.scene == "skirt" else [
                marker("body", 0, Marker.CYLINDER, stamp, (0.9, 0.75, 0.6, 1.0), (0.06, 0.06, 1.6), (0.7, -0.6, 0.8)),
                marker("body", 1, Marker.SPHERE, stamp, (0.9, 0.75, 0.6, 1.0), (0.12, 0.12, 0.12), (0.7, -0.6, 1.66)),
                marker("body", 2, Marker.SPHERE_LIST, stamp, (0.9, 0.75, 0.6, 1.0), (0.08, 0.08, 0.08)),
                marker("body", 3, Marker.LINE_LIST, stamp, (0.9, 0.75, 0.6, 1.0), (0.08, 0.0, 0.0)),
            ]
            if args.scene == "sheet":
                body[2].points = [Point(x=0.7, y=0.6, z=1.6), Point(x=0.7, y=0.6, z=0.8)]
                body[3].points = list(body[2].points)
            pub_markers.publish(MarkerArray(markers=[cloth] + body))

            if pub_tf is not None:
                from tf2_msgs.msg import TFMessage

                transforms = []
                # As the node's demo names them: the namespace is the frames' prefix.
                prefix = f"{ns.strip('/')}/" if ns else ""
                for name in fixtures.CANONICAL:
                    rot, pos = sample.joints[name]
                    tr = TransformStamped()
                    tr.header.stamp, tr.header.frame_id, tr.child_frame_id = stamp, "world", prefix + name
                    tr.transform.translation.x, tr.transform.translation.y, tr.transform.translation.z = (
                        float(pos[0]), float(pos[1]), float(pos[2]))
                    q = fixtures.quat_xyzw(rot)
                    (tr.transform.rotation.x, tr.transform.rotation.y, tr.transform.rotation.z,
                     tr.transform.rotation.w) = q
                    transforms.append(tr)
                pub_tf.publish(TFMessage(transforms=transforms))
            k += 1
            rclpy.spin_once(node, timeout_sec=0.0)
            time.sleep(max(0.0, t_start + k * period - time.monotonic()))
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
