"""test_visualise.py: pytest unit tests of visualise.py's decoding (PointCloud2 fields, markers, TF composition); no DDS needed.

Run: `source launch_scripts/env.sh && .venv/bin/python -m pytest tests/python -q`
"""

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from geometry_msgs.msg import Point
from sensor_msgs.msg import PointCloud2, PointField
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "launch_scripts"))
import visualise as v  # noqa: E402


def cloud(rec: np.ndarray, fields, *, big=False, height=1, row_pad=0) -> PointCloud2:
    m = PointCloud2()
    m.height = height
    m.width = len(rec) // height
    m.fields = [PointField(name=n, offset=o, datatype=t, count=1) for n, o, t in fields]
    m.is_bigendian = big
    m.point_step = rec.dtype.itemsize
    m.row_step = m.point_step * m.width + row_pad
    rows = [rec[r * m.width:(r + 1) * m.width].tobytes() + b"\xee" * row_pad for r in range(height)]
    m.data = b"".join(rows)
    return m


def test_cloud_with_extra_fields_and_padding_decodes_xyz():
    dt = np.dtype({"names": ["x", "y", "z", "speed"], "formats": ["<f4"] * 4, "offsets": [0, 4, 8, 16],
                   "itemsize": 24})
    rec = np.zeros(5, dtype=dt)
    rec["x"], rec["y"], rec["z"] = np.arange(5), np.arange(5) * 2, np.arange(5) * 3
    out = v.cloud_xyz(cloud(rec, [("x", 0, 7), ("y", 4, 7), ("z", 8, 7), ("speed", 16, 7)]))
    np.testing.assert_array_equal(out, np.column_stack([np.arange(5), np.arange(5) * 2, np.arange(5) * 3]))


def test_cloud_fields_in_any_order_big_endian_float64():
    rec = np.zeros(3, dtype=[("z", ">f8"), ("x", ">f8"), ("y", ">f8")])
    rec["x"], rec["y"], rec["z"] = [1, 2, 3], [4, 5, 6], [7, 8, 9]
    out = v.cloud_xyz(cloud(rec, [("z", 0, 8), ("x", 8, 8), ("y", 16, 8)], big=True))
    np.testing.assert_array_equal(out, [[1, 4, 7], [2, 5, 8], [3, 6, 9]])


def test_cloud_padded_rows_and_nan_points_are_dropped():
    rec = np.zeros(6, dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4")])
    rec["x"] = [0, 1, np.nan, 3, 4, 5]
    out = v.cloud_xyz(cloud(rec, [("x", 0, 7), ("y", 4, 7), ("z", 8, 7)], height=2, row_pad=4))
    np.testing.assert_array_equal(out[:, 0], [0, 1, 3, 4, 5])


def test_cloud_without_z_names_the_missing_field():
    rec = np.zeros(2, dtype=[("x", "<f4"), ("y", "<f4")])
    with pytest.raises(v.DecodeError, match="'z'"):
        v.cloud_xyz(cloud(rec, [("x", 0, 7), ("y", 4, 7)]))


def test_cloud_shorter_than_its_header_says_is_an_error():
    rec = np.zeros(4, dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4")])
    m = cloud(rec, [("x", 0, 7), ("y", 4, 7), ("z", 8, 7)])
    m.data = m.data[:-12]
    with pytest.raises(v.DecodeError, match="sizes disagree"):
        v.cloud_xyz(m)


def marker(mtype, ns="body", scale=(1.0, 1.0, 1.0), pos=(0.0, 0.0, 0.0), quat=(0.0, 0.0, 0.0, 1.0), alpha=1.0):
    m = Marker()
    m.ns, m.type, m.header.frame_id = ns, mtype, "world"
    m.scale.x, m.scale.y, m.scale.z = scale
    m.pose.position.x, m.pose.position.y, m.pose.position.z = pos
    (m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z, m.pose.orientation.w) = quat
    m.color = ColorRGBA(r=0.1, g=0.2, b=0.3, a=alpha)
    return m


def test_cylinder_marker_has_its_scale_and_pose():
    s2 = math.sqrt(0.5)
    # Rotated 90 degrees about x: the cylinder's axis (z) becomes -y.
    s = v.marker_shape(marker(Marker.CYLINDER, scale=(0.1, 0.1, 0.6), pos=(1.0, 2.0, 3.0), quat=(s2, 0.0, 0.0, s2)))
    pts = s.tris.reshape(-1, 3)
    np.testing.assert_allclose(pts.min(axis=0), [0.95, 1.7, 2.95], atol=1e-9)
    np.testing.assert_allclose(pts.max(axis=0), [1.05, 2.3, 3.05], atol=1e-9)
    assert s.rgba == pytest.approx((0.1, 0.2, 0.3, 1.0)) and not s.is_cloth


def test_triangle_list_uses_per_vertex_colours_and_flags_cloth():
    m = marker(Marker.TRIANGLE_LIST, ns="cloth")
    m.points = [Point(x=0.0, y=0.0, z=0.0), Point(x=1.0, y=0.0, z=0.0), Point(x=0.0, y=1.0, z=0.0),
                Point(x=5.0, y=5.0, z=5.0)]  # a stray fourth point is ignored
    m.colors = [ColorRGBA(r=1.0, a=1.0)] * 3 + [ColorRGBA(b=1.0, a=1.0)]
    s = v.marker_shape(m)
    assert s.is_cloth and s.tris.shape == (1, 3, 3)
    np.testing.assert_allclose(s.tri_rgba, [[1.0, 0.0, 0.0, 1.0]])


def test_invisible_colour_falls_back_to_a_visible_one():
    s = v.marker_shape(marker(Marker.SPHERE, alpha=0.0))
    assert s.rgba == v.BODY_DEFAULT_RGBA


def test_line_list_pairs_points_and_keeps_the_width():
    m = marker(Marker.LINE_LIST, scale=(0.08, 0.0, 0.0))
    m.points = [Point(x=float(i), y=0.0, z=0.0) for i in range(5)]
    s = v.marker_shape(m)
    assert s.segs.shape == (2, 2, 3) and s.seg_width_m == pytest.approx(0.08)


def test_sphere_list_becomes_one_sphere_per_point():
    m = marker(Marker.SPHERE_LIST, scale=(0.2, 0.2, 0.2))
    m.points = [Point(x=0.0, y=0.0, z=0.0), Point(x=3.0, y=0.0, z=0.0)]
    s = v.marker_shape(m)
    pts = s.tris.reshape(-1, 3)
    assert pts[:, 0].min() == pytest.approx(-0.1) and pts[:, 0].max() == pytest.approx(3.1)


def test_text_markers_are_skipped():
    assert v.marker_shape(marker(Marker.TEXT_VIEW_FACING)) is None


def test_deleteall_in_one_namespace_keeps_the_others():
    st = v.State()

    class Arr:
        def __init__(self, markers):
            self.markers = markers

    a, b = marker(Marker.SPHERE, ns="body"), marker(Marker.SPHERE, ns="cloth")
    st.on_markers(Arr([a, b]))
    clear = marker(Marker.SPHERE, ns="body")
    clear.action = Marker.DELETEALL
    st.on_markers(Arr([clear]))
    assert [s.is_cloth for s in st.snapshot().shapes] == [True]


def test_tf_chain_composes_rotation_then_translation():
    class T:
        def __init__(self, parent, child, trans, quat):
            self.header = type("H", (), {"frame_id": parent})()
            self.child_frame_id = child
            self.transform = type("X", (), {
                "translation": type("V", (), dict(zip("xyz", trans)))(),
                "rotation": type("Q", (), dict(zip("xyzw", quat)))()})()

    s2 = math.sqrt(0.5)
    buf = v.TfBuffer()
    # body 1 m up, turned 90 degrees about z; the knee 0.5 m along body's x, i.e. world +y.
    buf.add(type("M", (), {"transforms": [T("world", "body", (0, 0, 1), (0, 0, s2, s2))]})(), static=False)
    buf.add(type("M", (), {"transforms": [T("body", "knee", (0.5, 0, 0), (0, 0, 0, 1))]})(), static=True)
    _, p = buf.lookup("knee", "world")
    np.testing.assert_allclose(p, [0.0, 0.5, 1.0], atol=1e-12)
    assert buf.lookup("knee", "map") is None


def test_markers_past_their_lifetime_are_dropped():
    st = v.State()

    class Arr:
        def __init__(self, markers):
            self.markers = markers

    short, forever = marker(Marker.SPHERE, ns="body"), marker(Marker.SPHERE, ns="cloth")
    short.lifetime.nanosec = 1  # expires at once
    st.on_markers(Arr([short, forever]))
    assert [s.is_cloth for s in st.snapshot().shapes] == [True]


def _all_fields_marker(k: int) -> Marker:
    """A marker with every field set, strings of odd lengths, so any misalignment shows."""
    from visualization_msgs.msg import UVCoordinate

    m = marker(Marker.TRIANGLE_LIST if k % 2 else Marker.LINE_STRIP, ns="cloth"[: 1 + k % 5],
               scale=(1.0 + k, 2.0, 3.0), pos=(0.1 * k, -2.0, 3.5), quat=(0.1, 0.2, 0.3, 0.9))
    m.header.frame_id = "w" * (k % 7)
    m.header.stamp.sec, m.header.stamp.nanosec = 1_700_000_000 + k, 123 * k
    m.id, m.action = -k, Marker.ADD
    m.lifetime.sec, m.lifetime.nanosec = k, 5
    m.frame_locked = bool(k % 2)
    m.points = [Point(x=float(i), y=-float(i) / 3, z=float(k)) for i in range(3 * k)]
    m.colors = [ColorRGBA(r=0.5, g=float(i % 2), b=0.25, a=1.0) for i in range(3 * k if k % 3 else 0)]
    m.texture_resource = "t" * (k % 3)
    m.texture.header.frame_id = "cam" * (k % 2)
    m.texture.format = "png" if k % 2 else ""
    m.texture.data = bytes(range(k % 5))
    m.uv_coordinates = [UVCoordinate(u=0.5, v=float(i)) for i in range(k % 4)]
    m.text = "hello"[: k % 6]
    m.mesh_resource = "package://x" if k % 2 else ""
    m.mesh_file.filename = "f" * (k % 4)
    m.mesh_file.data = bytes(k % 3)
    m.mesh_use_embedded_materials = bool(k % 3)
    return m


def test_numpy_marker_decoder_matches_rclpy_field_for_field():
    from rclpy.serialization import serialize_message
    from visualization_msgs.msg import MarkerArray

    msgs = [_all_fields_marker(k) for k in range(7)]
    views = v.markers_from_cdr(serialize_message(MarkerArray(markers=msgs)))
    assert len(views) == len(msgs)
    for got, m in zip(views, msgs):
        want = v.MarkerView.from_msg(m)
        for name in ("ns", "id", "type", "action", "frame_id", "stamp"):
            assert getattr(got, name) == getattr(want, name), name
        for name in ("position", "orientation", "scale", "color", "points", "colors"):
            np.testing.assert_allclose(getattr(got, name), getattr(want, name), err_msg=name, rtol=0, atol=1e-7)
        assert got.lifetime_s == pytest.approx(want.lifetime_s)


def test_numpy_marker_decoder_rejects_truncated_bytes():
    from rclpy.serialization import serialize_message
    from visualization_msgs.msg import MarkerArray

    raw = serialize_message(MarkerArray(markers=[_all_fields_marker(3)]))
    with pytest.raises(v.DecodeError):
        v.markers_from_cdr(raw[: len(raw) // 2])
    with pytest.raises(v.DecodeError):
        v.markers_from_cdr(raw + bytes(16))


def test_raw_markers_fall_back_to_rclpy_and_report_garbage():
    st = v.State()
    st.on_markers_raw(b"\x00\x01\x00\x00" + bytes(3))
    assert "markers" in st.errors and st.snapshot().shapes == []


def test_a_namespace_gives_the_demo_frames_prefix_as_the_node_names_them():
    # cloth_node in /dancer (no frame prefix set) publishes dancer/pelvis: --ns alone must find it.
    assert v.parse_args(["--ns", "/dancer"]).joint_prefix == "dancer/"
    assert v.parse_args(["--ns", "dancer/"]).joint_prefix == "dancer/"
    assert v.parse_args([]).joint_prefix == ""
    assert v.parse_args(["--ns", "/dancer", "--joint-prefix", ""]).joint_prefix == ""
    assert v.parse_args(["--ns", "/d", "--joint-prefix", "h1_"]).joint_prefix == "h1_"
