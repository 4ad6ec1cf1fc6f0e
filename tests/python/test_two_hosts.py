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
import os
import secrets
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from stock_checks import check_first_calls, check_services, check_skirt_delivery, peer_result, wait_ready

REPO = Path(__file__).resolve().parents[2]
NODE = Path(os.environ.get("CLOTH_NODE", REPO / "target" / "release" / "cloth_node"))
PEER = REPO / "tests" / "python" / "stock_peer.py"
NS = "/twohosts"
ADDR_A, ADDR_B = "192.0.2.1/24", "192.0.2.2/24"
MTU = 1500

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
        wait_ready(node, "in its namespace")
        peer = hosts.run(hosts.b, [sys.executable, str(PEER), "--ns", NS, "--seconds", "5"], namespace_env(),
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            out, err = peer.communicate(timeout=240)
        except subprocess.TimeoutExpired:
            peer.kill()
            out, err = peer.communicate()
        result = peer_result(out, err, peer.returncode)
        print(f"two hosts ({MTU}-byte MTU): {result}")
        yield result
    finally:
        hosts.remove()
        atexit.unregister(hosts.remove)
        signal.signal(signal.SIGTERM, previous)
        leftover = [ns for ns in ip("netns", "list", check=False).stdout.split() if ns in (hosts.a, hosts.b)]
        assert not leftover, f"namespaces left behind: {leftover}"


def test_parameter_and_control_services_answer_across_the_link(across_the_link):
    check_services(across_the_link)
    check_first_calls(across_the_link, 10)


def test_a_reply_over_64_kb_crosses_a_1500_byte_mtu(across_the_link):
    assert across_the_link.get("large_reply_bytes", 0) > 64 * 1024, across_the_link


def test_default_skirt_crosses_the_link_to_a_stock_subscriber(across_the_link):
    check_skirt_delivery(across_the_link)
