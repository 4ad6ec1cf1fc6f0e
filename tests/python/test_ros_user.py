"""test_ros_user.py: what a ROS user meets, seen by the real rclpy (Fast DDS) from the graph.

- service names follow `-r __ns:=`, `-r __node:=` and `-r ~/reset:=/x` remaps (parameter services too), and
  the remapped services answer;
- the node subscribes only what its configuration uses: no `/clock` without use_sim_time, no `skeleton` in
  demo mode, and with use_sim_time exactly one `/clock` reader, of type rosgraph_msgs/msg/Clock;
- use_sim_time:=true follows a /clock published by rclpy: cloud stamps come from it, never run ahead of it,
  and stop when it stops.

Run after `source launch_scripts/env.sh`, with the node built:
    .venv/bin/python -m pytest tests/python/test_ros_user.py -q
Domain: the module's leased one (conftest.py).
"""

from __future__ import annotations

import struct
import threading
import time

import pytest

from ros_peer import Counter, NodeProc, Peer, domain, wait_for

pytestmark = pytest.mark.usefixtures("ros_env")


def node_services(peer: Peer, name: str, ns: str) -> dict:
    """The node's services as rclpy's graph shows them ({} while the node is not discovered)."""
    try:
        return dict(peer.node.get_service_names_and_types_by_node(name, ns))
    except Exception as e:  # rclpy's NodeNameNonExistentError, raised before discovery
        if "nonexistent node" in str(e):
            return {}
        raise


def test_service_names_follow_remaps():
    from rcl_interfaces.srv import ListParameters
    from std_srvs.srv import SetBool, Trigger

    dom = domain(11)
    node = NodeProc(dom, ["-r", "__ns:=/remapped", "-r", "__node:=skirt", "-r", "~/reset:=/x/reset",
                          "-r", "rosservice://~/list_parameters:=/params/list"])
    peer = Peer(dom)
    try:
        want = {
            "/x/reset": "std_srvs/srv/Trigger",
            "/remapped/skirt/pause": "std_srvs/srv/SetBool",
            "/params/list": "rcl_interfaces/srv/ListParameters",
            "/remapped/skirt/get_parameters": "rcl_interfaces/srv/GetParameters",
            "/remapped/skirt/set_parameters": "rcl_interfaces/srv/SetParameters",
            "/remapped/skirt/describe_parameters": "rcl_interfaces/srv/DescribeParameters",
        }

        def seen():
            got = node_services(peer, "skirt", "/remapped")
            return all(t in got.get(n, []) for n, t in want.items()) and got
        got = wait_for(seen, 15, f"services {sorted(want)} of /remapped/skirt")
        # The names before remapping are gone, and nothing is left under the code's node name.
        assert "/remapped/skirt/reset" not in got and "/remapped/skirt/list_parameters" not in got, sorted(got)
        assert not any(n.startswith("/cloth_sim") or "/cloth_sim/" in n for n in got), sorted(got)
        # The remapped services answer.
        assert peer.call(Trigger, "/x/reset", Trigger.Request()).success in (True, False)
        assert peer.call(SetBool, "/remapped/skirt/pause", SetBool.Request(data=False)).success
        names = peer.call(ListParameters, "/params/list", ListParameters.Request()).result.names
        assert "integrator" in names and "use_sim_time" in names
    finally:
        peer.close()
        node.stop()


def endpoint_types(infos) -> set[str]:
    return {i.topic_type for i in infos}


def test_subscribes_only_what_the_configuration_uses():
    dom = domain(12)
    peer = Peer(dom)
    nodes = []
    try:
        demo = NodeProc(dom, ["-r", "__ns:=/g1"])
        nodes.append(demo)
        # The node's publishers are seen first: then its (absent) readers would be too.
        wait_for(lambda: peer.node.get_publishers_info_by_topic("/g1/cloth/points"), 15, "the node's cloud publisher")
        time.sleep(1.0)
        assert peer.node.get_subscriptions_info_by_topic("/clock") == []
        assert peer.node.get_subscriptions_info_by_topic("/g1/skeleton") == []
        demo.stop()

        sim = NodeProc(dom, ["-r", "__ns:=/g2", "-p", "use_sim_time:=true", "-p", "skeleton.source:=topic"])
        nodes.append(sim)
        subs = wait_for(lambda: peer.node.get_subscriptions_info_by_topic("/clock"), 15, "a /clock reader")
        skel = wait_for(lambda: peer.node.get_subscriptions_info_by_topic("/g2/skeleton"), 15, "a skeleton reader")
        time.sleep(1.0)
        subs = peer.node.get_subscriptions_info_by_topic("/clock")
        assert len(subs) == 1, [(s.node_name, s.topic_type) for s in subs]
        assert endpoint_types(subs) == {"rosgraph_msgs/msg/Clock"}
        assert endpoint_types(skel) == {"cloth_sim/msg/Skeleton"}
        types = dict(peer.node.get_topic_names_and_types())
        assert types["/clock"] == ["rosgraph_msgs/msg/Clock"], types["/clock"]
        sim.stop()
    finally:
        for n in nodes:
            n.kill()
        peer.close()


def test_use_sim_time_follows_clock_from_rclpy():
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import PointCloud2

    dom = domain(13)
    node = NodeProc(dom, ["-r", "__ns:=/sim", "-p", "use_sim_time:=true"])
    peer = Peer(dom)
    stamps: list[tuple[float, float]] = []  # (newest /clock sent when received, cloud stamp)
    sent = {"t": 0.0}
    lock = threading.Lock()

    def on_cloud(raw: bytes):
        sec, nsec = struct.unpack_from("<iI", raw, 4)
        with lock:
            stamps.append((sent["t"], sec + nsec * 1e-9))
    peer.node.create_subscription(PointCloud2, "/sim/cloth/points", on_cloud, 10, raw=True)
    pub = peer.node.create_publisher(Clock, "/clock", 10)
    try:
        wait_for(lambda: pub.get_subscription_count() > 0, 15, "the node's /clock reader")
        time.sleep(1.0)
        with lock:
            assert stamps == [], "no clouds before the first /clock (simulated time has not started)"
        # Simulated time from 1000 s at half the wall rate, published at 100 Hz for 3 s.
        t_start = 1000.0
        wall0 = time.monotonic()
        while time.monotonic() - wall0 < 3.0:
            t = t_start + 0.5 * (time.monotonic() - wall0)
            sec = int(t)
            msg = Clock()
            msg.clock.sec, msg.clock.nanosec = sec, int((t - sec) * 1e9)
            with lock:
                sent["t"] = t
            pub.publish(msg)
            time.sleep(0.01)
        t_stop = sent["t"]
        time.sleep(1.5)  # the clock stands still: so must the cloth
        with lock:
            got = list(stamps)
        assert len(got) > 20, f"only {len(got)} clouds while /clock ran; log:\n{node.log()}"
        cloud = [s for _, s in got]
        assert all(t_start - 1e-6 <= s <= t_stop + 1e-6 for s in cloud), (min(cloud), max(cloud), t_stop)
        # Never ahead of the clock that had been sent (one frame of slack for the receive order).
        assert all(s <= t + 1.0 / 60 + 1e-6 for t, s in got)
        assert all(b >= a for a, b in zip(cloud, cloud[1:])), "stamps go forward"
        # Half the wall rate: 3 s of wall time is ~1.5 s of simulated time.
        assert 1.2 < cloud[-1] - cloud[0] < 1.6, (cloud[0], cloud[-1])
        assert t_stop - cloud[-1] < 0.1, "the cloth keeps up with the clock"
    finally:
        peer.close()
        node.stop()
