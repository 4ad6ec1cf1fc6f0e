#!/usr/bin/env python3
"""visualise.py: rclpy viewer for cloth_sim: the shaded cloth mesh, body capsules and skeleton in 3D (matplotlib), with rate, particle count and latency.

Run with the venv after `source launch_scripts/env.sh` (which also loads the Fast DDS profile
that large clouds need):

    .venv/bin/python launch_scripts/visualise.py [--ns /NS]                  # live window
    .venv/bin/python launch_scripts/visualise.py --snapshot out.png --frames 5   # headless picture
    .venv/bin/python launch_scripts/visualise.py --gif out.gif --seconds 4       # headless animation

Subscribes `<ns>/cloth/points` (sensor_msgs/PointCloud2, decoded from its fields),
`<ns>/cloth/markers` (visualization_msgs/MarkerArray: namespace `cloth` mesh, `body` capsules; any
CYLINDER, SPHERE, SPHERE_LIST, CUBE, LINE_LIST, LINE_STRIP, TRIANGLE_LIST, POINTS marker), and
`/tf` + `/tf_static` for the skeleton (frames `<prefix><canonical joint><suffix>`). The subscriptions
are best effort, keep last, so both best-effort and reliable publishers match. ROS callbacks run
in an executor thread and only store the latest data; drawing never waits on DDS, so the viewer
keeps drawing (and says "no data") when the node stops, and picks it up again when it restarts.
Exit status: 0 on success, 1 when nothing arrived within --timeout (or another failure), 2 on bad
arguments.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

CANONICAL = (
    "pelvis spine chest neck head left_hip left_knee left_ankle left_foot right_hip right_knee right_ankle "
    "right_foot left_shoulder left_elbow left_wrist right_shoulder right_elbow right_wrist"
).split()
BONES = [
    ("pelvis", "spine"), ("spine", "chest"), ("chest", "neck"), ("neck", "head"),
    ("pelvis", "left_hip"), ("left_hip", "left_knee"), ("left_knee", "left_ankle"), ("left_ankle", "left_foot"),
    ("pelvis", "right_hip"), ("right_hip", "right_knee"), ("right_knee", "right_ankle"), ("right_ankle", "right_foot"),
    ("neck", "left_shoulder"), ("left_shoulder", "left_elbow"), ("left_elbow", "left_wrist"),
    ("neck", "right_shoulder"), ("right_shoulder", "right_elbow"), ("right_elbow", "right_wrist"),
]
CLOTH_DEFAULT_RGBA = (0.85, 0.15, 0.35, 1.0)  # when the mesh marker carries no usable colour
BODY_DEFAULT_RGBA = (0.93, 0.76, 0.62, 1.0)
BACKGROUND = "#f4f4f4"

# sensor_msgs/PointField datatypes -> numpy
_FIELD_TYPES = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 8: "f8"}
# visualization_msgs/Marker types and actions
ARROW, CUBE, SPHERE, CYLINDER, LINE_STRIP, LINE_LIST, CUBE_LIST, SPHERE_LIST, POINTS, TEXT, MESH, TRIANGLE_LIST = range(12)
ADD, DELETE, DELETEALL = 0, 2, 3


# ---------------------------------------------------------------- decoding (no ROS needed)
class DecodeError(ValueError):
    """A message that cannot be decoded; the text says which field is wrong."""


def cloud_xyz(msg) -> np.ndarray:
    """The finite (x, y, z) rows of a sensor_msgs/PointCloud2, as an (N, 3) float64 array.

    Works from the message's own field table (any order, types, padding, endianness), no per-point loop.
    """
    n = int(msg.width) * int(msg.height)
    if n == 0:
        return np.zeros((0, 3))
    fields = {f.name: f for f in msg.fields}
    missing = [k for k in "xyz" if k not in fields]
    if missing:
        raise DecodeError(f"PointCloud2 has no field {missing[0]!r} (fields: {sorted(fields)})")
    order = ">" if msg.is_bigendian else "<"
    names, formats, offsets = [], [], []
    for k in "xyz":
        f = fields[k]
        if f.datatype not in _FIELD_TYPES:
            raise DecodeError(f"PointCloud2 field {k!r} has unknown datatype {f.datatype}")
        names.append(k)
        formats.append(order + _FIELD_TYPES[f.datatype])
        offsets.append(int(f.offset))
    step = int(msg.point_step)
    row = int(msg.row_step) if msg.row_step else step * int(msg.width)
    data = memoryview(bytes(msg.data)) if not isinstance(msg.data, (bytes, bytearray, memoryview)) else msg.data
    if step <= 0 or row * int(msg.height) > len(data) or step * int(msg.width) > row:
        raise DecodeError(f"PointCloud2 sizes disagree: {int(msg.width)}x{int(msg.height)} points of "
                          f"{step} B, row_step {row}, {len(data)} B of data")
    dtype = np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": step})
    if row == step * int(msg.width):
        arr = np.frombuffer(data, dtype=dtype, count=n)
    else:  # padded rows: decode row by row (height is small)
        arr = np.concatenate([np.frombuffer(data, dtype=dtype, count=int(msg.width), offset=r * row)
                              for r in range(int(msg.height))])
    xyz = np.column_stack([arr["x"].astype(np.float64), arr["y"].astype(np.float64), arr["z"].astype(np.float64)])
    return xyz[np.isfinite(xyz).all(axis=1)]


def quat_matrix(x: float, y: float, z: float, w: float) -> np.ndarray:
    """Rotation matrix of a quaternion (normalised here; all zeros gives the identity)."""
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if n < 1e-12:
        return np.eye(3)
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def _points(pts) -> np.ndarray:
    if len(pts) == 0:
        return np.zeros((0, 3))
    return np.array([(p.x, p.y, p.z) for p in pts], dtype=np.float64)


def _sphere_tris(rings: int = 6, segs: int = 8) -> np.ndarray:
    """Unit-diameter sphere as triangles (T, 3, 3); an even ring count keeps the equator at full size."""
    th = np.linspace(0, math.pi, rings + 1)
    ph = np.linspace(0, 2 * math.pi, segs + 1)
    v = 0.5 * np.stack([np.sin(th)[:, None] * np.cos(ph)[None, :], np.sin(th)[:, None] * np.sin(ph)[None, :],
                        np.cos(th)[:, None] * np.ones_like(ph)[None, :]], axis=-1)
    a, b, c, d = v[:-1, :-1], v[1:, :-1], v[1:, 1:], v[:-1, 1:]
    return np.concatenate([np.stack([a, b, c], -2).reshape(-1, 3, 3), np.stack([a, c, d], -2).reshape(-1, 3, 3)])


def _cylinder_tris(segs: int = 12) -> np.ndarray:
    """Unit cylinder (diameter 1, height 1, centred, along z) with caps, as triangles."""
    ph = np.linspace(0, 2 * math.pi, segs + 1)
    ring = 0.5 * np.column_stack([np.cos(ph), np.sin(ph)])
    lo = np.column_stack([ring, np.full(len(ring), -0.5)])
    hi = np.column_stack([ring, np.full(len(ring), 0.5)])
    sides = np.concatenate([np.stack([lo[:-1], lo[1:], hi[1:]], 1), np.stack([lo[:-1], hi[1:], hi[:-1]], 1)])
    c_lo, c_hi = np.array([0, 0, -0.5]), np.array([0, 0, 0.5])
    caps = np.concatenate([np.stack([np.broadcast_to(c_lo, lo[:-1].shape), lo[1:], lo[:-1]], 1),
                           np.stack([np.broadcast_to(c_hi, hi[:-1].shape), hi[:-1], hi[1:]], 1)])
    return np.concatenate([sides, caps])


def _cube_tris() -> np.ndarray:
    c = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)])
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    return np.array([[c[q[0]], c[q[1]], c[q[2]]] for q in quads] + [[c[q[0]], c[q[2]], c[q[3]]] for q in quads])


SPHERE_TRIS, CYLINDER_TRIS, CUBE_TRIS = _sphere_tris(), _cylinder_tris(), _cube_tris()


@dataclass
class Shape:
    """Geometry of one marker in its frame: triangles, line segments or points, with colours."""

    frame: str
    tris: np.ndarray = field(default_factory=lambda: np.zeros((0, 3, 3)))  # (T, 3, 3)
    tri_rgba: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))  # (T, 4)
    segs: np.ndarray = field(default_factory=lambda: np.zeros((0, 2, 3)))  # (S, 2, 3)
    seg_width_m: float = 0.0
    points: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    rgba: tuple = (0.5, 0.5, 0.5, 1.0)
    is_cloth: bool = False
    expires: float = math.inf  # monotonic time after which the marker's lifetime is over


@dataclass
class MarkerView:
    """The fields of a visualization_msgs/Marker that are drawn, with points and colours as arrays."""

    ns: str
    id: int
    type: int
    action: int
    frame_id: str
    stamp: tuple[int, int]
    position: np.ndarray  # (3,)
    orientation: np.ndarray  # (4,) x y z w
    scale: np.ndarray  # (3,)
    color: np.ndarray  # (4,) r g b a
    lifetime_s: float
    points: np.ndarray  # (N, 3) float64
    colors: np.ndarray  # (M, 4) float32

    @staticmethod
    def from_msg(m) -> "MarkerView":
        """From an rclpy Marker (the slow path, and what the tests build)."""
        p, q = m.pose.position, m.pose.orientation
        return MarkerView(
            m.ns, int(m.id), int(m.type), int(m.action), m.header.frame_id,
            (int(m.header.stamp.sec), int(m.header.stamp.nanosec)),
            np.array([p.x, p.y, p.z]), np.array([q.x, q.y, q.z, q.w]), np.array([m.scale.x, m.scale.y, m.scale.z]),
            np.array([m.color.r, m.color.g, m.color.b, m.color.a]),
            m.lifetime.sec + m.lifetime.nanosec * 1e-9, _points(m.points),
            np.array([(c.r, c.g, c.b, c.a) for c in m.colors], dtype=np.float32).reshape(-1, 4))


class _Cdr:
    """Reads XCDR1 (ROS 2's CDR) from a serialized message, aligning each primitive to its size."""

    def __init__(self, raw: bytes) -> None:
        if len(raw) < 4 or raw[0] != 0 or raw[1] not in (0, 1):
            raise DecodeError("not a plain CDR payload")
        self.e = "<" if raw[1] == 1 else ">"
        self.b = memoryview(raw)[4:]  # alignment counts from after the encapsulation header
        self.o = 0

    def _take(self, size: int, align: int) -> int:
        self.o += (-self.o) % align
        start = self.o
        self.o += size
        if self.o > len(self.b):
            raise DecodeError("message ends early")
        return start

    def u32(self) -> int:
        return int(np.frombuffer(self.b, self.e + "u4", 1, self._take(4, 4))[0])

    def i32(self) -> int:
        return int(np.frombuffer(self.b, self.e + "i4", 1, self._take(4, 4))[0])

    def f64(self, n: int) -> np.ndarray:
        return np.frombuffer(self.b, self.e + "f8", n, self._take(8 * n, 8)) if n else np.zeros(0)

    def f32(self, n: int) -> np.ndarray:
        return np.frombuffer(self.b, self.e + "f4", n, self._take(4 * n, 4)) if n else np.zeros(0, np.float32)

    def skip(self, n: int) -> None:
        self._take(n, 1)

    def string(self) -> str:
        n = self.u32()
        if n > len(self.b):
            raise DecodeError("string longer than the message")
        start = self._take(n, 1)
        return bytes(self.b[start:start + max(n - 1, 0)]).decode("utf-8", "replace")  # n counts the NUL

    def header(self) -> tuple[tuple[int, int], str]:
        stamp = (self.i32(), self.u32())
        return stamp, self.string()

    def count(self, elem_size: int) -> int:
        n = self.u32()
        if n * elem_size > len(self.b) - self.o:
            raise DecodeError("sequence longer than the message")
        return n


def markers_from_cdr(raw: bytes) -> list[MarkerView]:
    """A serialized visualization_msgs/MarkerArray (Jazzy layout) decoded with numpy.

    rclpy's own deserialisation builds one Python object per point (about 40 ms for a 12k-vertex
    mesh); this reads the point and colour arrays in place. Raises DecodeError when the bytes do not
    fit the layout, and the caller then falls back to rclpy.
    """
    c = _Cdr(raw)
    out = []
    for _ in range(c.count(1)):
        stamp, frame = c.header()
        ns = c.string()
        mid, mtype, action = c.i32(), c.i32(), c.i32()
        pose = c.f64(7)
        scale = c.f64(3)
        color = c.f32(4)
        life = c.i32() + c.u32() * 1e-9
        c.skip(1)  # frame_locked
        points = c.f64(3 * c.count(24)).reshape(-1, 3)
        colors = c.f32(4 * c.count(16)).reshape(-1, 4)
        c.string()  # texture_resource
        c.header()  # texture (sensor_msgs/CompressedImage)
        c.string()
        c.skip(c.count(1))
        c.f32(2 * c.count(8))  # uv_coordinates
        c.string()  # text
        c.string()  # mesh_resource
        c.string()  # mesh_file.filename
        c.skip(c.count(1))
        c.skip(1)  # mesh_use_embedded_materials
        out.append(MarkerView(ns, mid, mtype, action, frame, stamp, pose[:3].copy(), pose[3:].copy(), scale.copy(),
                              color.astype(np.float64), life, points.astype(np.float64), colors.copy()))
    if len(c.b) - c.o > 3:
        raise DecodeError(f"{len(c.b) - c.o} bytes left after the last marker")
    return out


def marker_shape(m) -> Shape | None:
    """A Marker (MarkerView or rclpy message) as a Shape; None for types not drawn (arrows, text, mesh files)."""
    if not isinstance(m, MarkerView):
        m = MarkerView.from_msg(m)
    is_cloth = m.ns == "cloth"
    fallback = CLOTH_DEFAULT_RGBA if is_cloth else BODY_DEFAULT_RGBA
    rgba = tuple(float(v) for v in m.color) if m.color[3] > 0 else fallback  # alpha 0: "forgot to set it"
    rot = quat_matrix(*(float(v) for v in m.orientation))
    pos, scale = m.position, m.scale

    def place(local: np.ndarray) -> np.ndarray:  # local (..., 3) in the marker's pose
        return local @ rot.T + pos

    shape = Shape(frame=m.frame_id, rgba=rgba, is_cloth=is_cloth)
    if m.lifetime_s > 0:  # 0 is "forever", as in RViz
        shape.expires = time.monotonic() + m.lifetime_s
    t = m.type
    if t in (SPHERE, CYLINDER, CUBE):
        unit = {SPHERE: SPHERE_TRIS, CYLINDER: CYLINDER_TRIS, CUBE: CUBE_TRIS}[t]
        shape.tris = place(unit * scale)
        shape.tri_rgba = np.tile(rgba, (len(shape.tris), 1))
    elif t == TRIANGLE_LIST:
        pts = m.points
        k = len(pts) // 3
        if k == 0:
            return shape
        shape.tris = place((pts[: 3 * k] * scale).reshape(k, 3, 3))
        if len(m.colors) == len(pts):
            cols = m.colors[: 3 * k].astype(np.float64)
            cols = np.where(cols[:, 3:4] > 0, cols, np.asarray(rgba))  # invisible vertex colours: the marker's
            shape.tri_rgba = cols.reshape(k, 3, 4).mean(axis=1)
        else:
            shape.tri_rgba = np.tile(rgba, (k, 1))
    elif t in (SPHERE_LIST, CUBE_LIST):
        pts = place(m.points)
        unit = SPHERE_TRIS if t == SPHERE_LIST else CUBE_TRIS
        if 0 < len(pts) <= 400:
            shape.tris = ((unit * scale)[None] + pts[:, None, None, :]).reshape(-1, 3, 3)
            shape.tri_rgba = np.tile(rgba, (len(shape.tris), 1))
        else:
            shape.points = pts
    elif t in (LINE_LIST, LINE_STRIP):
        pts = place(m.points)
        if t == LINE_LIST:
            k = len(pts) // 2
            shape.segs = pts[: 2 * k].reshape(k, 2, 3)
        elif len(pts) >= 2:
            shape.segs = np.stack([pts[:-1], pts[1:]], axis=1)
        shape.seg_width_m = float(m.scale[0])
    elif t == POINTS:
        shape.points = place(m.points)
    else:
        return None
    return shape


# ---------------------------------------------------------------- TF
class TfBuffer:
    """Latest transform per child frame (static and dynamic), composed on demand to a fixed frame."""

    def __init__(self) -> None:
        self.edges: dict[str, tuple[str, np.ndarray, np.ndarray]] = {}
        self.static: dict[str, tuple[str, np.ndarray, np.ndarray]] = {}

    def add(self, msg, static: bool) -> None:
        target = self.static if static else self.edges
        for t in msg.transforms:
            r, q = t.transform.translation, t.transform.rotation
            target[t.child_frame_id] = (t.header.frame_id, quat_matrix(q.x, q.y, q.z, q.w),
                                        np.array([r.x, r.y, r.z]))

    def copy(self) -> "TfBuffer":
        b = TfBuffer()
        b.edges, b.static = dict(self.edges), dict(self.static)
        return b

    def lookup(self, frame: str, fixed: str) -> tuple[np.ndarray, np.ndarray] | None:
        """(rotation, translation) taking points in frame to fixed, or None when not connected."""
        rot, pos = np.eye(3), np.zeros(3)
        for _ in range(64):
            if frame == fixed:
                return rot, pos
            edge = self.edges.get(frame) or self.static.get(frame)
            if edge is None:
                return None
            parent, r, t = edge
            rot, pos = r @ rot, r @ pos + t
            frame = parent
        return None  # a loop


# ---------------------------------------------------------------- state shared with the ROS thread
@dataclass
class Snapshot:
    """What one drawn frame shows (copied under the lock, then drawn without it)."""

    cloud: np.ndarray | None
    shapes: list[Shape]
    tf: TfBuffer
    n_frames: int
    rate_hz: float
    latency_s: float | None
    age_s: float | None
    cloud_frame: str


class State:
    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.cloud: np.ndarray | None = None
        self.cloud_frame = ""
        self.cloud_count = 0
        self.marker_count = 0
        self.shapes: dict[tuple[str, int], Shape] = {}
        self.tf = TfBuffer()
        self.arrivals: list[float] = []  # header stamps (s) of recent frames, for the rate
        self.last_arrival: float | None = None
        self.latency_s: float | None = None
        self.errors: dict[str, str] = {}

    def _arrived(self, stamp) -> None:
        now = time.monotonic()
        self.last_arrival = now
        sec, nanosec = stamp if isinstance(stamp, tuple) else (stamp.sec, stamp.nanosec)
        stamp_s = sec + nanosec * 1e-9
        if stamp_s > 0:
            self.latency_s = time.time() - stamp_s
        # The frame rate from the stamps of the last 2 s: the publisher's rate, not DDS's bursts.
        if self.arrivals and stamp_s < self.arrivals[-1]:
            self.arrivals = []  # the node restarted or a bag looped
        self.arrivals = [t for t in self.arrivals if stamp_s - t < 2.0] + [stamp_s]

    def on_cloud(self, msg) -> None:
        try:
            xyz = cloud_xyz(msg)
        except DecodeError as e:
            with self.lock:
                self.errors["points"] = str(e)
            return
        with self.lock:
            self.cloud, self.cloud_frame = xyz, msg.header.frame_id
            self.cloud_count += 1
            self._arrived(msg.header.stamp)

    def on_markers_raw(self, raw: bytes) -> None:
        """Serialized MarkerArray: the numpy decoder, or rclpy's when the bytes do not fit it."""
        try:
            views = markers_from_cdr(raw)
        except DecodeError:
            from rclpy.serialization import deserialize_message
            from visualization_msgs.msg import MarkerArray

            try:
                views = [MarkerView.from_msg(m) for m in deserialize_message(raw, MarkerArray).markers]
            except Exception as e:  # noqa: BLE001 - report, never kill the spin thread
                with self.lock:
                    self.errors["markers"] = f"undecodable MarkerArray: {e}"
                return
        self.on_marker_views(views)

    def on_markers(self, msg) -> None:
        """An rclpy MarkerArray (or anything with .markers)."""
        self.on_marker_views([m if isinstance(m, MarkerView) else MarkerView.from_msg(m) for m in msg.markers])

    def on_marker_views(self, views: list[MarkerView]) -> None:
        updates = []
        for m in views:
            if m.action == DELETEALL:
                updates.append(("deleteall", m.ns, None))
            elif m.action == DELETE:
                updates.append(("delete", (m.ns, m.id), None))
            else:
                updates.append(("add", (m.ns, m.id), marker_shape(m)))
        with self.lock:
            for op, key, shape in updates:
                if op == "deleteall":
                    # An empty namespace clears everything (the RViz convention).
                    self.shapes = {k: v for k, v in self.shapes.items() if key and k[0] != key}
                elif op == "delete":
                    self.shapes.pop(key, None)
                elif shape is not None:
                    self.shapes[key] = shape
            self.marker_count += 1
            if self.cloud_count == 0 and views:
                self._arrived(views[0].stamp)

    def on_tf(self, msg, static: bool) -> None:
        with self.lock:
            self.tf.add(msg, static)

    def frames(self) -> int:
        with self.lock:
            return max(self.cloud_count, self.marker_count)

    def snapshot(self) -> Snapshot:
        with self.lock:
            now = time.monotonic()
            span = self.arrivals[-1] - self.arrivals[0] if len(self.arrivals) > 1 else 0.0
            rate = (len(self.arrivals) - 1) / span if span > 0 else 0.0
            age = None if self.last_arrival is None else now - self.last_arrival
            if age is not None and age > 2.0:
                rate = 0.0
            self.shapes = {k: v for k, v in self.shapes.items() if v.expires > now}
            return Snapshot(self.cloud, list(self.shapes.values()), self.tf.copy(),
                            max(self.cloud_count, self.marker_count), rate, self.latency_s, age, self.cloud_frame)


# ---------------------------------------------------------------- drawing
class Renderer:
    """Draws snapshots into one matplotlib 3D axes; the view (which the user may rotate) is kept."""

    def __init__(self, plt, args) -> None:
        from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

        self.plt, self.args = plt, args
        self.Poly3DCollection, self.Line3DCollection = Poly3DCollection, Line3DCollection
        self.fig = plt.figure(figsize=(args.width / 100, args.height / 100), dpi=100, facecolor=BACKGROUND)
        self.ax = self.fig.add_axes([0.0, 0.0, 1.0, 0.9], projection="3d", facecolor=BACKGROUND)
        self.ax.view_init(elev=args.elev, azim=args.azim)
        # All faces (cloth and body) are depth-sorted together in one collection; the skeleton is
        # drawn over them so it stays readable inside the body, as RViz users are used to.
        self.ax.computed_zorder = False
        font = max(6.0, min(11.0, 10.0 * args.width / 800))  # the two lines fit any picture width
        self.title = self.fig.text(0.02, 0.965, "", fontsize=font, family="monospace", va="center")
        self.status = self.fig.text(0.02, 0.925, "", fontsize=font * 0.9, family="monospace", va="center",
                                    color="#555555")
        self.artists: list = []
        self.center: np.ndarray | None = None
        self.half = 0.9
        self.light = self._light_dir()
        self.suffix = args.joint_suffix
        self.topic_text = args.ns or "/"
        self.draw_times: list[float] = []  # monotonic times of recent draws, for the live draw rate
        self.live = False

    def _light_dir(self) -> np.ndarray:
        # From the viewer's side and above, so the faces towards the camera are lit.
        az, el = math.radians(self.args.azim + 50), math.radians(self.args.elev + 40)
        return np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])

    def draw(self, snap: Snapshot) -> None:
        args = self.args
        now = time.monotonic()
        self.draw_times = [t for t in self.draw_times if now - t < 2.0] + [now]
        for a in self.artists:
            a.remove()
        self.artists = []
        fixed = args.fixed_frame

        def to_fixed(frame: str, pts: np.ndarray) -> np.ndarray | None:
            if not frame or frame == fixed:
                return pts
            tr = snap.tf.lookup(frame, fixed)
            if tr is None:
                return pts  # no TF for it: assume it is already in the fixed frame
            r, t = tr
            return pts @ r.T + t

        tris, cols, segs, seg_w, pts = [], [], [], [], []
        n_cloth_tris = n_body = 0
        for s in snap.shapes:
            if len(s.tris):
                tris.append(to_fixed(s.frame, s.tris.reshape(-1, 3)).reshape(-1, 3, 3))
                cols.append(s.tri_rgba)
                if s.is_cloth:
                    n_cloth_tris += len(s.tris)
            if len(s.segs):
                segs.append(to_fixed(s.frame, s.segs.reshape(-1, 3)).reshape(-1, 2, 3))
                seg_w.append((s.seg_width_m, s.rgba, len(s.segs)))
            if len(s.points):
                pts.append(to_fixed(s.frame, s.points))
            if not s.is_cloth:
                n_body += 1
        all_xyz = []
        if tris:
            tri_arr = np.concatenate(tris)
            col_arr = np.concatenate(cols)
            ok = np.isfinite(tri_arr).all(axis=(1, 2))
            tri_arr, col_arr = tri_arr[ok], col_arr[ok]
            normals = np.cross(tri_arr[:, 1] - tri_arr[:, 0], tri_arr[:, 2] - tri_arr[:, 0])
            norm = np.linalg.norm(normals, axis=1, keepdims=True)
            normals = normals / np.where(norm > 0, norm, 1.0)
            # Two-sided diffuse shading plus ambient: cloth has no inside or outside.
            shade = 0.22 + 0.78 * np.abs(normals @ self.light) ** 1.6
            face = col_arr.copy()
            face[:, :3] = np.clip(col_arr[:, :3] * shade[:, None], 0, 1)
            coll = self.Poly3DCollection(tri_arr, facecolors=face, edgecolors=face, linewidths=0.2, zorder=1)
            self.ax.add_collection3d(coll)
            self.artists.append(coll)
            all_xyz.append(tri_arr.reshape(-1, 3))
        px_per_m = args.height * 0.9 / (2 * self.half)
        for (width, rgba, n), s in zip(seg_w, segs):
            lw = max(1.0, width * px_per_m * 0.72)  # points are 1/72 in at 100 dpi
            coll = self.Line3DCollection(s, colors=[rgba], linewidths=lw, zorder=2)
            self.ax.add_collection3d(coll)
            self.artists.append(coll)
            all_xyz.append(s.reshape(-1, 3))
        cloud = None if snap.cloud is None else to_fixed(snap.cloud_frame, snap.cloud)
        if cloud is not None and len(cloud) and (n_cloth_tris == 0 or args.points):
            sc = self.ax.scatter(cloud[:, 0], cloud[:, 1], cloud[:, 2], s=4, c=cloud[:, 2], cmap="viridis",
                                 depthshade=False, zorder=3)
            self.artists.append(sc)
        if cloud is not None and len(cloud):
            all_xyz.append(cloud)
        for p in pts:
            sc = self.ax.scatter(p[:, 0], p[:, 1], p[:, 2], s=6, c="#444444", depthshade=False, zorder=3)
            self.artists.append(sc)
            all_xyz.append(p)
        joints = {}
        if not args.no_tf:
            for name in CANONICAL:
                tr = snap.tf.lookup(f"{args.joint_prefix}{name}{self.suffix}", fixed)
                if tr is not None:
                    joints[name] = tr[1]
        if joints:
            bones = [(joints[a], joints[b]) for a, b in BONES if a in joints and b in joints]
            if bones:
                coll = self.Line3DCollection(bones, colors="#1f3b73", linewidths=2.0, zorder=4)
                self.ax.add_collection3d(coll)
                self.artists.append(coll)
            jp = np.array(list(joints.values()))
            sc = self.ax.scatter(jp[:, 0], jp[:, 1], jp[:, 2], s=10, c="#1f3b73", depthshade=False, zorder=5)
            self.artists.append(sc)
            all_xyz.append(jp)
        self._frame_axes(np.concatenate(all_xyz) if all_xyz else None)

        n_particles = 0 if snap.cloud is None else len(snap.cloud)
        if snap.latency_s is None:
            lat = "--"
        elif abs(snap.latency_s) > 100:
            lat = "n/a (stamps are not wall-clock time)"  # a bag replay or sim time
        else:
            lat = f"{snap.latency_s * 1e3:.0f} ms"
        draw = ""
        if self.live and len(self.draw_times) > 1:
            draw = f"  draw {(len(self.draw_times) - 1) / (self.draw_times[-1] - self.draw_times[0]):.0f} fps"
        self.title.set_text(f"cloth_sim {self.topic_text}  {n_particles} particles  "
                            f"{snap.rate_hz:.1f} Hz  latency {lat}{draw}")
        if snap.age_s is None:
            self.status.set_text(f"waiting for {args.points_topic} / {args.markers_topic} ...")
            self.status.set_color("#aa5500")
        elif snap.age_s > 1.5:
            self.status.set_text(f"no data for {snap.age_s:4.1f} s (node stopped?)  last frame #{snap.n_frames}")
            self.status.set_color("#bb0000")
        else:
            self.status.set_text(f"mesh {n_cloth_tris} triangles  body {n_body} shapes  "
                                 f"skeleton {len(joints)} joints  frame #{snap.n_frames}")
            self.status.set_color("#555555")

    def _frame_axes(self, xyz: np.ndarray | None) -> None:
        """A steady cube around the scene: re-centred smoothly, so the view does not jitter."""
        if self.args.bounds:
            b = self.args.bounds
            self.ax.set_xlim(b[0], b[1])
            self.ax.set_ylim(b[2], b[3])
            self.ax.set_zlim(b[4], b[5])
            self.ax.set_box_aspect((b[1] - b[0], b[3] - b[2], b[5] - b[4]))
            return
        if xyz is not None:
            xyz = xyz[np.isfinite(xyz).all(axis=1)]
        if xyz is not None and len(xyz):
            lo, hi = np.percentile(xyz, 1, axis=0), np.percentile(xyz, 99, axis=0)
            c = (lo + hi) / 2
            half = max(0.5, 0.6 * float(np.max(hi - lo)))
            if self.center is None:
                self.center, self.half = c, half
            else:
                self.center = 0.8 * self.center + 0.2 * c
                self.half = max(0.8 * self.half + 0.2 * half, half * 0.9)
        c = self.center if self.center is not None else np.array([0.0, 0.0, 1.0])
        h = self.half
        self.ax.set_xlim(c[0] - h, c[0] + h)
        self.ax.set_ylim(c[1] - h, c[1] + h)
        self.ax.set_zlim(c[2] - h, c[2] + h)
        self.ax.set_box_aspect((1, 1, 1))
        self.ax.set_xlabel("x [m]")
        self.ax.set_ylabel("y [m]")
        self.ax.set_zlabel("z [m]")

    def rgb_image(self):
        from PIL import Image

        self.fig.canvas.draw()
        buf = np.asarray(self.fig.canvas.buffer_rgba())
        return Image.fromarray(buf[:, :, :3].copy())


# ---------------------------------------------------------------- ROS
class RosSide:
    """The rclpy node and its executor thread; callbacks only fill State."""

    def __init__(self, state: State, args) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import PointCloud2
        from visualization_msgs.msg import MarkerArray

        self.rclpy = rclpy
        rclpy.init(args=None)
        self.node = rclpy.create_node("cloth_sim_visualiser")
        # Best effort + keep last matches best-effort and reliable publishers alike.
        latest = QoSProfile(depth=2, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.BEST_EFFORT,
                            durability=DurabilityPolicy.VOLATILE)
        self.node.create_subscription(PointCloud2, args.points_topic, state.on_cloud, latest)
        # Raw bytes: markers_from_cdr reads a big mesh far faster than rclpy's per-point objects.
        self.node.create_subscription(MarkerArray, args.markers_topic, state.on_markers_raw, latest, raw=True)
        if not args.no_tf:
            try:
                from tf2_msgs.msg import TFMessage
            except ImportError:
                print("visualise.py: tf2_msgs not built (run launch_scripts/setup_python.sh); no skeleton",
                      file=sys.stderr)
            else:
                tf_qos = QoSProfile(depth=100, history=HistoryPolicy.KEEP_LAST,
                                    reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE)
                # /tf_static publishers are transient local; asking for it gets the frames sent before we joined.
                static_qos = QoSProfile(depth=100, history=HistoryPolicy.KEEP_LAST,
                                        reliability=ReliabilityPolicy.RELIABLE,
                                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
                self.node.create_subscription(TFMessage, "/tf", lambda m: state.on_tf(m, False), tf_qos)
                self.node.create_subscription(TFMessage, "/tf_static", lambda m: state.on_tf(m, True), static_qos)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self._spin, name="ros-spin", daemon=True)
        self.thread.start()

    def _spin(self) -> None:
        try:
            self.executor.spin()
        except Exception:  # shutdown while spinning; nothing to report
            pass

    def close(self) -> None:
        # Stop the spin thread before tearing the node down: destroying it under a running wait aborts.
        self.executor.shutdown(timeout_sec=2.0)
        self.thread.join(timeout=2.0)
        self.node.destroy_node()
        self.rclpy.try_shutdown()


# ---------------------------------------------------------------- main
def parse_args(argv=None):
    ap = argparse.ArgumentParser(
        prog="visualise.py",
        description="3D viewer for cloth_sim: shaded cloth mesh, body capsules and skeleton, live or headless.")
    ap.add_argument("--ns", default="", help="the node's namespace, e.g. /robot1 (default: none)")
    ap.add_argument("--snapshot", type=Path, metavar="FILE.png", help="render headless to FILE.png after --frames frames, then exit")
    ap.add_argument("--frames", type=int, default=5, help="frames to receive before the snapshot (default 5)")
    ap.add_argument("--gif", type=Path, metavar="FILE.gif", help="record an animation headless for --seconds, then exit")
    ap.add_argument("--seconds", type=float, default=4.0, help="length of the --gif recording (default 4)")
    ap.add_argument("--fps", type=float, default=10.0, help="frames per second drawn live and in the GIF (default 10)")
    ap.add_argument("--timeout", type=float, default=30.0, help="seconds to wait for data before failing (default 30)")
    ap.add_argument("--fixed-frame", default="world", help="frame everything is drawn in (default world)")
    ap.add_argument("--joint-prefix", default=None,
                    help="skeleton TF frames are <prefix><joint><suffix> (default: as the node names its demo "
                         "frames: '<ns>/' under --ns without --joint-suffix, else none)")
    ap.add_argument("--joint-suffix", default="")
    ap.add_argument("--no-tf", action="store_true", help="do not subscribe /tf (no skeleton)")
    ap.add_argument("--points", action="store_true", help="also draw the particles when a mesh is shown")
    ap.add_argument("--width", type=int, default=800, help="picture width in pixels (default 800)")
    ap.add_argument("--height", type=int, default=700, help="picture height in pixels (default 700)")
    ap.add_argument("--elev", type=float, default=12.0, help="view elevation in degrees (default 12)")
    ap.add_argument("--azim", type=float, default=-60.0, help="view azimuth in degrees (default -60)")
    ap.add_argument("--bounds", type=lambda s: [float(v) for v in s.split(",")],
                    help="fixed axes xmin,xmax,ymin,ymax,zmin,zmax in metres (default: follow the scene)")
    args = ap.parse_args(argv)
    if args.snapshot and args.gif:
        ap.error("choose one of --snapshot and --gif")
    if args.frames < 1 or args.timeout <= 0 or args.seconds <= 0 or args.fps <= 0:
        ap.error("--frames, --timeout, --seconds and --fps must be positive")
    if args.bounds is not None and len(args.bounds) != 6:
        ap.error("--bounds takes six numbers: xmin,xmax,ymin,ymax,zmin,zmax")
    ns = args.ns.strip()
    if ns and not ns.startswith("/"):
        ns = "/" + ns
    args.ns = ns.rstrip("/")
    if args.joint_prefix is None:
        # The node's rule (cloth_node demo_frames): a namespace with no prefix or suffix set
        # becomes the prefix, so `--ns /dancer` finds `dancer/pelvis`.
        args.joint_prefix = f"{args.ns.strip('/')}/" if args.ns and not args.joint_suffix else ""
    args.points_topic = f"{args.ns}/cloth/points"
    args.markers_topic = f"{args.ns}/cloth/markers"
    for out in (args.snapshot, args.gif):
        if out is not None and not out.parent.resolve().is_dir():
            ap.error(f"cannot write {out}: folder {out.parent} does not exist")
    return args


def _fail(msg: str) -> int:
    print(f"visualise.py: {msg}", file=sys.stderr)
    return 1


def _wait_frames(state: State, n: int, timeout: float, args) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if state.frames() >= n:
            return True
        time.sleep(0.02)
    return False


def _timeout_message(state: State, n: int, args) -> str:
    with state.lock:
        errs = "; ".join(state.errors.values())
    domain = os.environ.get("ROS_DOMAIN_ID", "0")
    msg = (f"timed out after {args.timeout:g} s: {state.frames()} of {n} frames received on "
           f"{args.points_topic} / {args.markers_topic} (ROS_DOMAIN_ID={domain}); is the node running?")
    return msg + (f" Decode errors: {errs}" if errs else "")


def main(argv=None) -> int:
    args = parse_args(argv)
    headless = bool(args.snapshot or args.gif)
    import matplotlib

    if headless or not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        if not headless:
            return _fail("no display (DISPLAY is not set): use --snapshot FILE.png or --gif FILE.gif")
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not headless and matplotlib.get_backend().lower() == "agg":
        return _fail("matplotlib has no interactive backend here: use --snapshot or --gif")

    state = State()
    try:
        ros = RosSide(state, args)
    except Exception as e:  # noqa: BLE001 - a failed rclpy start has many causes; say which
        return _fail(f"cannot start rclpy ({e}); did you source launch_scripts/env.sh?")
    try:
        renderer = Renderer(plt, args)
        if args.snapshot:
            if not _wait_frames(state, args.frames, args.timeout, args):
                return _fail(_timeout_message(state, args.frames, args))
            time.sleep(0.1)  # let the other topic of the same frame arrive too
            snap = state.snapshot()
            renderer.draw(snap)
            renderer.fig.savefig(args.snapshot, dpi=100, facecolor=BACKGROUND)
            print(f"visualise.py: wrote {args.snapshot} (frame #{snap.n_frames})")
            return 0
        if args.gif:
            if not _wait_frames(state, 1, args.timeout, args):
                return _fail(_timeout_message(state, 1, args))
            # Sample the data in real time first, draw afterwards: the GIF keeps the real timing
            # even when drawing is slower than --fps.
            snaps, period = [], 1.0 / args.fps
            t_next = time.monotonic()
            for _ in range(max(1, int(round(args.seconds * args.fps)))):
                snaps.append(state.snapshot())
                t_next += period
                time.sleep(max(0.0, t_next - time.monotonic()))
            images = []
            for s in snaps:
                renderer.draw(s)
                images.append(renderer.rgb_image().quantize(colors=128, dither=0))
            images[0].save(args.gif, save_all=True, append_images=images[1:], duration=int(round(1000 * period)),
                           loop=0, optimize=True)
            print(f"visualise.py: wrote {args.gif} ({len(images)} frames, {args.seconds:g} s)")
            return 0
        # Live window: draw at --fps until the window is closed; ROS keeps spinning in its thread.
        renderer.live = True
        plt.ion()
        plt.show(block=False)
        period = 1.0 / args.fps
        while plt.fignum_exists(renderer.fig.number):
            t0 = time.monotonic()
            renderer.draw(state.snapshot())
            renderer.fig.canvas.draw_idle()
            plt.pause(max(0.001, period - (time.monotonic() - t0)))
        return 0
    except KeyboardInterrupt:
        return 0
    finally:
        ros.close()


if __name__ == "__main__":
    sys.exit(main())
