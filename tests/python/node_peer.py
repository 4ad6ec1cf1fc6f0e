"""node_peer.py: the rclpy side of the node tests, one copy: cloth_node as a process and a real
rclpy (Fast DDS) peer, both in the module's leased domain (conftest.py), every wait bounded.

NodeProc puts each node in a namespace unique to this run (`<ns>_p<pid>`), so even two runs that
shared a domain would not read each other's topics; `diag_values` reads only the named node's
status from /diagnostics (other nodes publish there too).
"""

from __future__ import annotations

import os
import signal
import struct
import subprocess
import threading
import time
from collections import deque
from pathlib import Path

import numpy as np
import pytest

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.serialization import deserialize_message

REPO = Path(__file__).resolve().parents[2]
NODE = Path(os.environ.get("CLOTH_NODE", REPO / "target" / "release" / "cloth_node"))
REPLAY = Path(os.environ.get("CLOTH_REPLAY", REPO / "target" / "release" / "cloth_replay"))
READY_TIMEOUT = 30.0
NODE_NAME = "cloth_sim"


def domain() -> int:
    """The module's domain (conftest.py exports it)."""
    return int(os.environ["ROS_DOMAIN_ID"])


def dds_env(**extra) -> dict:
    """The environment of a process in this module's domain, DDS on loopback."""
    return dict(os.environ, ROS_DOMAIN_ID=str(domain()), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
                ROS_LOCALHOST_ONLY="1", **extra)


def wait_for(pred, timeout: float, what: str, poll: float = 0.02):
    """pred()'s first truthy value within timeout seconds, else a failure naming what was awaited."""
    deadline = time.monotonic() + timeout
    while True:
        v = pred()
        if v:
            return v
        if time.monotonic() > deadline:
            pytest.fail(f"timed out after {timeout:.1f} s waiting for {what() if callable(what) else what}")
        time.sleep(poll)


# ---------------------------------------------------------------- the node process
class NodeProc:
    """cloth_node in the module's domain on loopback, in a run-unique namespace; stderr kept."""

    def __init__(self, ns: str, *params: str, args: tuple[str, ...] = ()):
        if not NODE.is_file():
            pytest.fail(f"{NODE} is not built: run `bash launch_scripts/build.sh` (or set CLOTH_NODE)")
        self.ns = f"{ns.rstrip('/')}_p{os.getpid()}"
        argv = [str(NODE), "--ros-args", "-r", f"__ns:={self.ns}", *args]
        for p in params:
            argv += ["-p", p]
        self.proc = subprocess.Popen(argv, env=dds_env(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                     text=True)
        self.lines: list[str] = []
        self.ready = threading.Event()
        threading.Thread(target=self._read, daemon=True).start()
        if not self.ready.wait(READY_TIMEOUT):
            self.kill()
            pytest.fail(f"cloth_node {ns} not ready after {READY_TIMEOUT} s; log:\n{self.log()}")

    def _read(self):
        for line in self.proc.stderr:
            self.lines.append(line.rstrip())
            if "cloth_node ready" in line:
                self.ready.set()

    def log(self) -> str:
        return "\n".join(self.lines[-40:])

    def fqn(self, name: str = "") -> str:
        return f"{self.ns.rstrip('/')}/{NODE_NAME}" + (f"/{name}" if name else "")

    def topic(self, name: str) -> str:
        return f"{self.ns.rstrip('/')}/{name}"

    def interrupt(self, timeout: float = 2.0) -> tuple[int | None, float]:
        """SIGINT; the exit status (None if still running after timeout) and the seconds it took."""
        t0 = time.monotonic()
        self.proc.send_signal(signal.SIGINT)
        try:
            rc = self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            rc = None
        return rc, time.monotonic() - t0

    def kill(self):
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(timeout=5)


# ---------------------------------------------------------------- the rclpy peer
class Peer:
    """One rclpy context in the module's domain, its executor spinning in a thread."""

    def __init__(self, dom: int | None = None, name: str | None = None):
        self.ctx = Context()
        rclpy.init(context=self.ctx, domain_id=domain() if dom is None else dom)
        self.node = rclpy.create_node(name or f"pytest_peer_p{os.getpid()}", context=self.ctx)
        # One thread: every callback here only appends to a deque, and a Python thread pool costs
        # more per message than the callbacks themselves (it made 60 Hz arrive as 10-28 Hz).
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()
        self.clients = {}

    def close(self):
        self.executor.shutdown(timeout_sec=2)
        self.node.destroy_node()
        rclpy.shutdown(context=self.ctx)

    def call(self, srv_type, name: str, request, timeout: float = 10.0):
        """The response of one service call, retried until timeout (discovery can lose early requests)."""
        key = (srv_type, name)
        if key not in self.clients:
            self.clients[key] = self.node.create_client(srv_type, name)
        client = self.clients[key]
        deadline = time.monotonic() + timeout
        if not client.wait_for_service(timeout_sec=timeout):
            pytest.fail(f"service {name} ({srv_type.__name__}) not available after {timeout} s")
        while time.monotonic() < deadline:
            done = threading.Event()
            fut = client.call_async(request)
            fut.add_done_callback(lambda _f: done.set())
            if done.wait(min(2.0, max(0.1, deadline - time.monotonic()))) and fut.result() is not None:
                return fut.result()
            client.remove_pending_request(fut)
        pytest.fail(f"service {name} did not answer within {timeout} s")


class Recorder:
    """Raw samples of one topic: (receive wall time, header stamp in s, bytes), newest last."""

    def __init__(self, peer: Peer, msg_type, topic: str, stamp_offset: int, keep: int = 600, qos=None):
        self.msg_type, self.stamp_offset = msg_type, stamp_offset
        self.items: deque = deque(maxlen=keep)
        self.count = 0
        self.lock = threading.Lock()
        self.sub = peer.node.create_subscription(msg_type, topic, self._cb, qos or 10, raw=True)

    def _cb(self, raw: bytes):
        now = time.time()
        off = self.stamp_offset
        stamp = None
        if len(raw) >= off + 8:
            sec, nsec = struct.unpack_from("<iI", raw, off)
            stamp = sec + nsec * 1e-9
        with self.lock:
            self.items.append((now, stamp, raw))
            self.count += 1

    def since(self, t: float) -> list:
        with self.lock:
            return [i for i in self.items if i[0] >= t]

    def latest(self, timeout: float = 5.0, after: float | None = None):
        after = time.time() if after is None else after
        items = wait_for(lambda: self.since(after), timeout, f"a {self.msg_type.__name__} sample")
        return items[-1]

    def decode(self, item):
        return deserialize_message(item[2], self.msg_type)


def points_recorder(peer, topic):
    from sensor_msgs.msg import PointCloud2
    return Recorder(peer, PointCloud2, topic, stamp_offset=4)


def markers_recorder(peer, topic):
    from visualization_msgs.msg import MarkerArray
    return Recorder(peer, MarkerArray, topic, stamp_offset=8)  # the first marker's header


def xyz(raw: bytes) -> np.ndarray:
    """All (x, y, z) of a cloud from this node (x y z float32 at offsets 0 4 8, checked below), NaN kept."""
    from sensor_msgs.msg import PointCloud2
    m = deserialize_message(raw, PointCloud2)
    n = m.width * m.height
    data = bytes(m.data)
    dt = np.dtype({"names": ["x", "y", "z"], "formats": ["<f4"] * 3, "offsets": [0, 4, 8], "itemsize": m.point_step})
    a = np.frombuffer(data, dtype=dt, count=n)
    return np.column_stack([a["x"], a["y"], a["z"]]).astype(np.float64)


def diag_since(peer: Peer, node: NodeProc, after: float) -> list[dict]:
    """Key/values of every status of `node` on /diagnostics received after `after`, oldest first."""
    name = f"{node.fqn()}:"
    out = []
    for item in peer.diagnostics.since(after):
        msg = peer.diagnostics.decode(item)
        out += [{kv.key: kv.value for kv in s.values} for s in msg.status if s.name.startswith(name)]
    return out


def diag_values(peer: Peer, node: NodeProc, timeout: float = 5.0, after: float | None = None) -> dict:
    """Key/values of `node`'s next status on /diagnostics received after `after` (other nodes' are ignored)."""
    after = time.time() if after is None else after
    return wait_for(lambda: (diag_since(peer, node, after) or [None])[0], timeout,
                    f"/diagnostics from {node.fqn()}")
