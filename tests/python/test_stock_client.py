"""test_stock_client.py: a stock ROS 2 user (real rclpy on Fast DDS, no profile of ours) gets every service and the full skirt.

What a user's `ros2 param`, rqt and RViz do, checked by tests/python/stock_peer.py run in a clean
environment (no FASTRTPS_DEFAULT_PROFILES_FILE, default Fast DDS transports and socket buffers):
list, describe and get of every parameter, set_parameters and set_parameters_atomically, ~/reset and
~/pause, a describe_parameters reply over 64 KB, and cloth/points + cloth/markers of the default skirt
at a reliable keep-last-10 subscriber.

These fail without our rustdds patches (patches/rustdds/, README "Patched dependencies"):
- 0001: a reply longer than one datagram goes as DATA_FRAG, whose inline QoS rustdds 0.15.1 writes
  with a stray byte; Fast DDS drops it and list_parameters (62 names, ~1.6 KB) never answers;
- 0003 + 0005: a client's first request, sent before the node has matched the client's writer,
  waited for Fast DDS's next HEARTBEAT (3 s): in 2 of 3 fresh clients without 0003, and in about 1
  in 70 first calls on this loaded machine without 0005 (the on-match request for it was lost to
  Fast DDS's nack suppression). Every first call of 37 new clients must answer within 2.5 s, so
  one heartbeat wait fails the test (it can, not must: without 0005 it failed 1 run in 4 here);
- 0002: the default skirt's markers (147 KB) overflowed the 208 KB receive buffer: 13-24 Hz.
Bounds are functional and generous (the machine is shared; tests/python/stock_checks.py): the
subscriber must get at least 0.8 of the frames the node says it published, whatever rate a loaded
machine lets the node reach. The rates themselves are measured by tests/python/measure_delivery.py
(README "Delivered rate to rclpy").

Environment: CLOTH_NODE (default target/release/cloth_node); the module leases its own domain (conftest.py).
DDS stays on loopback.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from stock_checks import (check_first_calls, check_services, check_skirt_delivery, peer_result,
                          wait_ready)

REPO = Path(__file__).resolve().parents[2]
NODE = Path(os.environ.get("CLOTH_NODE", REPO / "target" / "release" / "cloth_node"))
PEER = REPO / "tests" / "python" / "stock_peer.py"
NS = "/stock"
# New clients timed after the seven services' own first calls (each a new discovery race).
FIRST_CALL_TRIALS = 30
# A call once both sides know each other (target 100 ms; generous for a shared machine).
REPEAT_CALL_BOUND_S = 1.0
SERVICES = ["list_parameters", "describe_parameters", "get_parameters", "set_parameters",
            "set_parameters_atomically", "reset", "pause"]

pytestmark = pytest.mark.usefixtures("ros_env")


def stock_env() -> dict:
    """The caller's environment minus anything that configures Fast DDS: a user's shell."""
    env = {k: v for k, v in os.environ.items() if not k.startswith(("FASTRTPS_", "FASTDDS_"))}
    env.update(ROS_DOMAIN_ID=os.environ["ROS_DOMAIN_ID"], ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_LOCALHOST_ONLY="1")
    return env


@pytest.fixture(scope="module")
def results():
    if not NODE.is_file():
        pytest.fail(f"{NODE} is not built: run `bash launch_scripts/build.sh`")
    node = subprocess.Popen([str(NODE), "--ros-args", "-r", f"__ns:={NS}"], env=stock_env(),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        log = wait_ready(node, "")
        peer = subprocess.run([sys.executable, str(PEER), "--ns", NS, "--seconds", "5",
                               "--first-call-trials", str(FIRST_CALL_TRIALS)], env=stock_env(),
                              capture_output=True, text=True, timeout=240)
        result = peer_result(peer.stdout, peer.stderr, peer.returncode)
        if result["errors"]:
            # Whether the node lived and what it said, in every assertion's message.
            result["node_running"] = node.poll() is None
            result["node_log_tail"] = log[-15:]
        yield result
    finally:
        node.send_signal(signal.SIGINT)
        try:
            node.wait(timeout=5)
        except subprocess.TimeoutExpired:
            node.kill()


def test_every_service_answers_a_stock_client(results):
    check_services(results, SERVICES)


def test_first_call_after_a_client_appears_does_not_wait_for_a_heartbeat(results):
    check_first_calls(results, FIRST_CALL_TRIALS + len(SERVICES))


def test_calls_once_discovered_answer_promptly(results):
    slow = {k: v for k, v in results["repeat_call_max_s"].items() if v > REPEAT_CALL_BOUND_S}
    assert not slow, f"repeated calls slower than {REPEAT_CALL_BOUND_S} s: {slow}"


def test_a_reply_over_64_kb_arrives_whole(results):
    assert results.get("large_reply_bytes", 0) > 64 * 1024, results


def test_default_skirt_reaches_a_stock_reliable_subscriber(results):
    check_skirt_delivery(results)
