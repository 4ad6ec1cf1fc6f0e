"""ros_peer.py: the built cloth_node as a process and a real rclpy peer, for the pytest files that need
their own command lines (remaps, use_sim_time, parameter files, fuzzing).

Every wait is bounded; DDS stays on loopback (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, ROS_LOCALHOST_ONLY=1)
in the domain the caller gives (see `domain()`).
"""

from __future__ import annotations

import os
import signal
import subprocess
import threading
import time
from pathlib import Path

import pytest

import node_peer
from node_peer import wait_for  # noqa: F401 (re-exported for the test modules)

REPO = Path(__file__).resolve().parents[2]
NODE = Path(os.environ.get("CLOTH_NODE", REPO / "target" / "release" / "cloth_node"))
READY_TIMEOUT = 20.0


def domain(_test: int = 0) -> int:
    """The module's private ROS_DOMAIN_ID: conftest.py's `ros_domain` fixture leases it for the
    module (tests/python/domains.py) and sets ROS_DOMAIN_ID meanwhile; tests of one module run
    one after another, each with its own node and peer."""
    return int(os.environ["ROS_DOMAIN_ID"])


def loopback_env(dom: int) -> dict[str, str]:
    return dict(os.environ, ROS_DOMAIN_ID=str(dom), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
                ROS_LOCALHOST_ONLY="1")


class NodeProc:
    """cloth_node with `ros_args` after --ros-args, in domain `dom` on loopback; stderr kept."""

    def __init__(self, dom: int, ros_args: list[str], preexec_fn=None):
        if not NODE.is_file():
            pytest.fail(f"{NODE} is not built: run `cargo build --release --bin cloth_node` (or set CLOTH_NODE)")
        args = [str(NODE)] + (["--ros-args", *ros_args] if ros_args else [])
        self.proc = subprocess.Popen(args, env=loopback_env(dom), stdout=subprocess.DEVNULL,
                                     stderr=subprocess.PIPE, text=True, preexec_fn=preexec_fn)
        self.lines: list[str] = []
        self.ready = threading.Event()
        threading.Thread(target=self._read, daemon=True).start()
        if not self.ready.wait(READY_TIMEOUT):
            self.kill()
            pytest.fail(f"cloth_node {ros_args} not ready after {READY_TIMEOUT} s; log:\n{self.log()}")

    def _read(self):
        for line in self.proc.stderr:
            self.lines.append(line.rstrip())
            if "cloth_node ready" in line:
                self.ready.set()

    @property
    def pid(self) -> int:
        return self.proc.pid

    def alive(self) -> bool:
        return self.proc.poll() is None

    def log(self, lines: int = 40) -> str:
        return "\n".join(self.lines[-lines:])

    def stop(self, timeout: float = 5.0) -> int | None:
        """SIGINT, then the exit status (killed if it does not exit within timeout)."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                return self.proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.kill()
                return None
        return self.proc.returncode

    def kill(self):
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(timeout=5)


class Peer(node_peer.Peer):
    """node_peer's rclpy peer (one context, its executor in a thread, retried service calls), in
    domain `dom`, with the parameter helper these tests share."""

    def __init__(self, dom: int, name: str = "pytest_peer"):
        super().__init__(dom, name)

    def all_parameters(self, node_fqn: str) -> dict:
        """Every parameter of node_fqn as name -> Python value (list_parameters, then get_parameters)."""
        from rcl_interfaces.srv import GetParameters, ListParameters
        from rclpy.parameter import parameter_value_to_python

        names = list(self.call(ListParameters, f"{node_fqn}/list_parameters", ListParameters.Request()).result.names)
        req = GetParameters.Request()
        req.names = names
        values = self.call(GetParameters, f"{node_fqn}/get_parameters", req).values
        assert len(values) == len(names)
        out = {}
        for n, v in zip(names, values):
            py = parameter_value_to_python(v)
            out[n] = (v.type, list(py) if not isinstance(py, (str, bool, int, float)) else py)
        return out


class Counter:
    """Counts the samples of one topic (raw), with the receive time of the latest."""

    def __init__(self, peer: Peer, msg_type, topic: str, qos=10):
        self.count = 0
        self.last = 0.0
        self.sub = peer.node.create_subscription(msg_type, topic, self._cb, qos, raw=True)

    def _cb(self, _raw: bytes):
        self.count += 1
        self.last = time.time()
