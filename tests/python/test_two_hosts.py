"""test_two_hosts.py: the node and a stock rclpy user on two "machines": two network namespaces joined by a 1500-MTU veth link.

The test makes everything itself and removes it at exit, on failure too: two namespaces named for
this run (`cs2h<pid><random>a` / `...b`), a veth pair between them (MTU 1500, the usual Ethernet),
192.0.2.1/24 and 192.0.2.2/24 (TEST-NET-1) and a multicast route on the link, nothing else: no
default route, no other interface, so nothing in them reaches any other network.
ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET is set only for the two processes inside the namespaces.
cloth_node runs in `a`; tests/python/stock_peer.py (real rclpy on Fast DDS, no profile) in `b`
checks every parameter service, ~/reset, ~/pause, a > 64 KB reply and the skirt's rates across the
link, where RustDDS sizes datagrams for the 1500-byte MTU and fragments every large sample.

Needs root and `ip netns` (iproute2; launch_scripts/run_tests.sh installs it when missing); skips
with a one-line reason where namespaces cannot be made. Environment: CLOTH_NODE. The
module leases its own domain (conftest.py), although its namespaces keep it apart anyway.
"""

from __future__ import annotations

import atexit
import json
import os
import secrets
import shutil
import signal
import subprocess
import sys
import threading
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
NODE = Path(os.environ.get("CLOTH_NODE", REPO / "target" / "release" / "cloth_node"))
PEER = REPO / "tests" / "python" / "stock_peer.py"
NS = "/twohosts"
ADDR_A, ADDR_B = "192.0.2.1/24", "192.0.2.2/24"
MTU = 1500
# Functional bounds, generous for a shared machine (rates are measured by measure_delivery.py).
# Every first call of a new client (target 1 s): one wait for Fast DDS's 3 s heartbeat fails.
FIRST_CALL_BOUND_S = 2.5
RATE_BOUND_HZ = 30.0

pytestmark = pytest.mark.usefixtures("ros_env")


def ip(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], capture_output=True, text=True, timeout=20, check=check)


def namespaces_unavailable() -> str | None:
    """Why network namespaces cannot be made here, or None."""
    if shutil.which("ip") is None:
        return "no `ip` command (iproute2)"
    if os.geteuid() != 0:
        return "network namespaces need root"
    probe = f"cs2hprobe{os.getpid()}"
    made = ip("netns", "add", probe, check=False)
    if made.returncode != 0:
        return f"`ip netns add` fails here: {made.stderr.strip().splitlines()[-1] if made.stderr.strip() else made.returncode}"
    ip("netns", "del", probe, check=False)
    return None


class TwoHosts:
    """Two namespaces joined by a veth pair; remove() undoes everything and may run twice."""

    def __init__(self):
        tag = f"cs2h{os.getpid()}{secrets.token_hex(2)}"
        self.a, self.b = f"{tag}a", f"{tag}b"
        self.procs: list[subprocess.Popen] = []
        self.made: list[str] = []

    def make(self):
        for ns in (self.a, self.b):
            ip("netns", "add", ns)
            self.made.append(ns)
        # Both ends are created inside the namespaces: the host's own interfaces are never touched.
        ip("link", "add", "veth0", "netns", self.a, "type", "veth", "peer", "name", "veth0", "netns", self.b)
        for ns, addr in ((self.a, ADDR_A), (self.b, ADDR_B)):
            ip("-n", ns, "link", "set", "lo", "up")
            ip("-n", ns, "link", "set", "veth0", "mtu", str(MTU), "up")
            ip("-n", ns, "addr", "add", addr, "dev", "veth0")
            # SPDP multicast (239.255.0.1) goes out of the link; there is no default route.
            ip("-n", ns, "route", "add", "224.0.0.0/4", "dev", "veth0")

    def run(self, ns: str, args: list[str], env: dict, **kw) -> subprocess.Popen:
        p = subprocess.Popen(["ip", "netns", "exec", ns, *args], env=env, **kw)
        self.procs.append(p)
        return p

    def remove(self):
        for p in self.procs:
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
                try:
                    p.wait(timeout=5)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait(timeout=5)
        self.procs.clear()
        for ns in self.made:
            ip("netns", "del", ns, check=False)  # takes the veth pair with it
        self.made.clear()


def namespace_env() -> dict:
    """A stock user's environment inside a namespace: no Fast DDS profile, SUBNET discovery."""
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(("FASTRTPS_", "FASTDDS_")) and k != "ROS_LOCALHOST_ONLY"}
    env.update(ROS_DOMAIN_ID=os.environ["ROS_DOMAIN_ID"], ROS_AUTOMATIC_DISCOVERY_RANGE="SUBNET")
    return env


@pytest.fixture(scope="module")
def across_the_link():
    reason = namespaces_unavailable()
    if reason:
        pytest.skip(f"two-hosts test skipped: {reason}")
    if not NODE.is_file():
        pytest.fail(f"{NODE} is not built: run `bash launch_scripts/build.sh`")
    hosts = TwoHosts()
    atexit.register(hosts.remove)
    previous = signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))  # finally blocks run on SIGTERM too
    try:
        hosts.make()
        node = hosts.run(hosts.a, [str(NODE), "--ros-args", "-r", f"__ns:={NS}"], namespace_env(),
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        ready = threading.Event()
        log: list[str] = []

        def read():
            for line in node.stderr:
                log.append(line.rstrip())
                if "cloth_node ready" in line:
                    ready.set()
        threading.Thread(target=read, daemon=True).start()
        if not ready.wait(30):
            pytest.fail("cloth_node not ready in its namespace after 30 s:\n" + "\n".join(log[-20:]))
        peer = hosts.run(hosts.b, [sys.executable, str(PEER), "--ns", NS, "--seconds", "5"], namespace_env(),
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            out, err = peer.communicate(timeout=240)
        except subprocess.TimeoutExpired:
            peer.kill()
            out, err = peer.communicate()
        lines = [ln for ln in out.splitlines() if ln.startswith("{")]
        if not lines:
            pytest.fail(f"stock_peer.py printed no result (exit {peer.returncode}):\n{err[-3000:]}")
        result = json.loads(lines[-1])
        print(f"two hosts ({MTU}-byte MTU): {json.dumps(result)}")
        yield result
    finally:
        hosts.remove()
        atexit.unregister(hosts.remove)
        signal.signal(signal.SIGTERM, previous)
        leftover = [ns for ns in ip("netns", "list", check=False).stdout.split() if ns in (hosts.a, hosts.b)]
        assert not leftover, f"namespaces left behind: {leftover}"


def test_parameter_and_control_services_answer_across_the_link(across_the_link):
    r = across_the_link
    assert r["errors"] == [], r
    assert r["parameters"] >= 60, r
    trials = r["first_call_trials_s"] + list(r["first_call_s"].values())
    assert len(trials) >= 10, r
    slow = [t for t in trials if t >= FIRST_CALL_BOUND_S]
    assert not slow, f"{len(slow)} of {len(trials)} first calls took >= {FIRST_CALL_BOUND_S} s: {sorted(trials)}"


def test_a_reply_over_64_kb_crosses_a_1500_byte_mtu(across_the_link):
    assert across_the_link.get("large_reply_bytes", 0) > 64 * 1024, across_the_link


def test_default_skirt_crosses_the_link_to_a_stock_subscriber(across_the_link):
    r = across_the_link
    assert r["points_bytes"] > 15_000 and r["markers_bytes"] > 100_000, r
    assert r["points_hz"] >= RATE_BOUND_HZ, r
    assert r["markers_hz"] >= RATE_BOUND_HZ, r
