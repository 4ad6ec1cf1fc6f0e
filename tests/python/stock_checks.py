"""stock_checks.py: what test_stock_client.py and test_two_hosts.py share.

Both start cloth_node, run tests/python/stock_peer.py (a stock rclpy user) against it and judge
its one JSON line with the same checks. Bounds are functional and generous for a shared machine;
the rates themselves are measured by tests/python/measure_delivery.py.
"""

from __future__ import annotations

import json
import threading
import subprocess

import pytest

# Every first call of a new client (target 1 s): a request lost to the discovery race waits for
# Fast DDS's 3 s heartbeat, which fails this bound.
FIRST_CALL_BOUND_S = 2.5
# Fraction of the frames the node published that reached the stock subscriber. Patched: 0.92-1.0
# on loopback and across the veth; without patch 0002 the markers got 13-24 of 60 Hz (<= 0.4).
DELIVERED_BOUND = 0.8
# The window must hold frames at all (about 4 s of diagnostics; 60 Hz when the machine keeps up).
MIN_PUBLISHED_FRAMES = 30


def wait_ready(node: subprocess.Popen, where: str, timeout_s: float = 30.0) -> list[str]:
    """Reads the node's stderr until "cloth_node ready"; fails with its last lines otherwise.
    Returns the node's log lines, which go on filling while it runs (for failure messages)."""
    ready = threading.Event()
    log: list[str] = []

    def read():
        for line in node.stderr:
            log.append(line.rstrip())
            if "cloth_node ready" in line:
                ready.set()
    threading.Thread(target=read, daemon=True).start()
    if not ready.wait(timeout_s):
        pytest.fail(f"cloth_node not ready {where} after {timeout_s:.0f} s:\n" + "\n".join(log[-20:]))
    return log


def peer_result(stdout: str, stderr: str, returncode: int | None) -> dict:
    """stock_peer.py's last JSON line."""
    lines = [ln for ln in stdout.splitlines() if ln.startswith("{")]
    if not lines:
        pytest.fail(f"stock_peer.py printed no result (exit {returncode}):\n{stderr[-3000:]}")
    return json.loads(lines[-1])


def check_services(r: dict, services: list[str] | None = None):
    assert r["errors"] == [], r
    assert r["parameters"] >= 60, r
    if services is not None:
        assert set(r["first_call_s"]) == set(services), r


def check_first_calls(r: dict, expected: int):
    trials = r["first_call_trials_s"] + list(r["first_call_s"].values())
    assert len(trials) >= expected, r
    slow = [t for t in trials if t >= FIRST_CALL_BOUND_S]
    assert not slow, f"{len(slow)} of {len(trials)} first calls took >= {FIRST_CALL_BOUND_S} s: {sorted(trials)}"


def check_skirt_delivery(r: dict):
    """The whole default skirt arrives, and DDS loses at most a fifth of what the node published."""
    assert r["points_bytes"] > 15_000 and r["markers_bytes"] > 100_000, r
    assert r.get("published_frames", 0) >= MIN_PUBLISHED_FRAMES, r
    for key in ("points", "markers"):
        assert r[f"{key}_delivered"] >= DELIVERED_BOUND, (key, r)
