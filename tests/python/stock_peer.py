#!/usr/bin/env python3
"""stock_peer.py: a stock ROS 2 user against a running cloth_node; prints one JSON line of results.

The real rclpy on Fast DDS with nothing of ours: run it with no FASTRTPS_DEFAULT_PROFILES_FILE (the
callers, test_stock_client.py and test_two_hosts.py, start it in a clean environment). It does what
`ros2 param list/describe/get/set`, `ros2 service call` and a default reliable subscriber do:

- every rcl_interfaces parameter service: the first call (timed from the moment the client's own
  side is matched) and a few more; then the first call of several more new clients, each in a
  new node (each a new discovery race); list, describe and get of every parameter, set_parameters,
  set_parameters_atomically; a describe_parameters reply over 64 KB (every name repeated);
- ~/reset and ~/pause;
- cloth/points and cloth/markers with a reliable keep-last-10 subscription (rclpy's default):
  distinct stamps per second over --seconds, and the fraction of the frames the node says it
  published (/diagnostics `frames_published`) that arrived.

Usage: stock_peer.py --ns /NS [--seconds 5] [--domain N]   (exit 0 even when a check fails: the
caller judges the JSON; exit 2 only on bad arguments)
"""

from __future__ import annotations

import argparse
import json
import math
import struct
import sys
import threading
import time

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message

CALL_TIMEOUT = 10.0
LARGE_REPLY = 64 * 1024


class Peer:
    def __init__(self, domain: int | None):
        self.ctx = Context()
        rclpy.init(context=self.ctx, domain_id=domain)
        self.node = rclpy.create_node("stock_peer", context=self.ctx)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()

    def call(self, client, request, timeout: float = CALL_TIMEOUT):
        """(response or None, seconds) of one call."""
        done = threading.Event()
        t0 = time.monotonic()
        fut = client.call_async(request)
        fut.add_done_callback(lambda _f: done.set())
        if done.wait(timeout) and fut.result() is not None:
            return fut.result(), time.monotonic() - t0
        client.remove_pending_request(fut)
        return None, time.monotonic() - t0

    def close(self):
        self.executor.shutdown(timeout_sec=2)
        self.thread.join(timeout=2)
        self.node.destroy_node()
        rclpy.shutdown(context=self.ctx)


def service_checks(peer: Peer, fqn: str, out: dict):
    from rcl_interfaces.srv import (DescribeParameters, GetParameters, ListParameters, SetParameters,
                                    SetParametersAtomically)
    from std_srvs.srv import SetBool, Trigger

    first, repeat, errors = out["first_call_s"], out["repeat_call_max_s"], out["errors"]

    def exercise(srv_type, name: str, make_request, check, repeats: int = 3):
        client = peer.node.create_client(srv_type, f"{fqn}/{name}")
        t0 = time.monotonic()
        if not client.wait_for_service(timeout_sec=30.0):
            errors.append(f"{name}: not discovered within 30 s")
            return None
        out["discovered_s"][name] = round(time.monotonic() - t0, 3)
        resp, dt = peer.call(client, make_request())
        first[name] = round(dt, 4)
        if resp is None:
            errors.append(f"{name}: first call unanswered after {CALL_TIMEOUT} s")
            return None
        problem = check(resp)
        if problem:
            errors.append(f"{name}: {problem}")
        worst = 0.0
        for _ in range(repeats):
            r, dt = peer.call(client, make_request())
            if r is None:
                errors.append(f"{name}: a repeated call unanswered after {CALL_TIMEOUT} s")
                break
            worst = max(worst, dt)
        repeat[name] = round(worst, 4)
        return resp

    listed = exercise(ListParameters, "list_parameters", ListParameters.Request,
                      lambda r: None if len(r.result.names) > 0 else "no names")
    names = list(listed.result.names) if listed else []
    out["parameters"] = len(names)
    exercise(DescribeParameters, "describe_parameters", lambda: DescribeParameters.Request(names=names),
             lambda r: None if [d.name for d in r.descriptors] == names else "descriptors do not match the names")
    exercise(GetParameters, "get_parameters", lambda: GetParameters.Request(names=names),
             lambda r: None if len(r.values) == len(names) and all(v.type != 0 for v in r.values)
             else "values missing or unset")
    safety = Parameter("sim.safety", value=0.85).to_parameter_msg()
    exercise(SetParameters, "set_parameters", lambda: SetParameters.Request(parameters=[safety]),
             lambda r: None if r.results[0].successful else f"refused: {r.results[0].reason}")
    safety2 = Parameter("sim.safety", value=0.9).to_parameter_msg()
    exercise(SetParametersAtomically, "set_parameters_atomically",
             lambda: SetParametersAtomically.Request(parameters=[safety2]),
             lambda r: None if r.result.successful else f"refused: {r.result.reason}")
    exercise(Trigger, "reset", Trigger.Request, lambda r: None if r.success else f"refused: {r.message}", 1)
    exercise(SetBool, "pause", lambda: SetBool.Request(data=False),
             lambda r: None if r.success else f"refused: {r.message}", 1)

    # A reply over 64 KB: more than one UDP datagram on any path, so DATA_FRAG with inline QoS.
    if names:
        client = peer.node.create_client(DescribeParameters, f"{fqn}/describe_parameters")
        client.wait_for_service(timeout_sec=10.0)
        one, _ = peer.call(client, DescribeParameters.Request(names=names))
        if one is not None:
            per_round = len(serialize_message(one))
            rounds = math.ceil(1.25 * LARGE_REPLY / per_round)
            many = names * rounds
            big, dt = peer.call(client, DescribeParameters.Request(names=many))
            if big is None:
                errors.append(f"describe_parameters of {len(many)} names (> 64 KB reply) unanswered")
            else:
                out["large_reply_bytes"] = len(serialize_message(big))
                out["large_reply_s"] = round(dt, 4)
                if [d.name for d in big.descriptors] != many:
                    errors.append("the > 64 KB describe_parameters reply does not match its names")


def first_call_trials(peer: Peer, fqn: str, trials: int, out: dict):
    """The first call of `trials` new clients, each in a new node (new DDS endpoints, a new discovery race)."""
    from rcl_interfaces.srv import GetParameters

    times = []
    for i in range(trials):
        node = rclpy.create_node(f"stock_peer_trial_{i}", context=peer.ctx)
        peer.executor.add_node(node)
        try:
            client = node.create_client(GetParameters, f"{fqn}/get_parameters")
            if not client.wait_for_service(timeout_sec=30.0):
                out["errors"].append(f"trial {i}: get_parameters not discovered within 30 s")
                continue
            resp, dt = peer.call(client, GetParameters.Request(names=["sim.rate_hz"]))
            if resp is None:
                out["errors"].append(f"trial {i}: first get_parameters call unanswered after {CALL_TIMEOUT} s")
            times.append(round(dt, 4))
        finally:
            peer.executor.remove_node(node)
            node.destroy_node()
    out["first_call_trials_s"] = times


def rate_checks(peer: Peer, ns: str, seconds: float, out: dict):
    """Distinct stamps per second of cloth/points and cloth/markers, and the fraction of the frames
    the node published in the window (its own `frames_published` on /diagnostics, once a second)
    that arrived: DDS loss, whatever the node's own rate on a loaded machine."""
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import PointCloud2
    from visualization_msgs.msg import MarkerArray

    lock = threading.Lock()
    seen = {"points": [], "markers": []}
    published: list[tuple[float, int]] = []

    def recorder(key: str, stamp_offset: int):
        def cb(raw: bytes):
            now = time.monotonic()
            if len(raw) >= stamp_offset + 8:
                sec, nsec = struct.unpack_from("<iI", raw, stamp_offset)
                with lock:
                    seen[key].append((now, sec + nsec * 1e-9, len(raw)))
        return cb

    def on_diag(msg):
        now = time.monotonic()
        for kv in (kv for s in msg.status for kv in s.values if kv.key == "frames_published"):
            with lock:
                published.append((now, int(kv.value)))

    base = ns.rstrip("/")
    subs = [peer.node.create_subscription(PointCloud2, f"{base}/cloth/points", recorder("points", 4), 10, raw=True),
            peer.node.create_subscription(MarkerArray, f"{base}/cloth/markers", recorder("markers", 8), 10, raw=True),
            peer.node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 10)]
    deadline = time.monotonic() + 30.0
    while time.monotonic() < deadline and not (seen["points"] and seen["markers"]):
        time.sleep(0.05)
    time.sleep(1.0)  # past the first burst of matching and history
    t0 = time.monotonic()
    time.sleep(seconds)
    t1 = time.monotonic()
    with lock:
        for key, items in seen.items():
            window = [i for i in items if t0 <= i[0] < t1]
            out[f"{key}_hz"] = round(len({i[1] for i in window}) / (t1 - t0), 2)
            out[f"{key}_bytes"] = max((i[2] for i in window), default=0)
        delivered_fractions(seen, [d for d in published if t0 <= d[0] < t1], out)
    for s in subs:
        peer.node.destroy_subscription(s)


def delivered_fractions(seen: dict, published: list, out: dict):
    """Between the first and last diagnostics of the window: frames received / frames published.
    Both ends are reception times of messages on the same path, so the edges cost a frame or two."""
    if len(published) < 2 or published[-1][1] <= published[0][1]:
        out["published_frames"] = 0
        return
    (a, fa), (b, fb) = published[0], published[-1]
    out["published_frames"] = fb - fa
    for key, items in seen.items():
        got = len({i[1] for i in items if a < i[0] <= b})
        out[f"{key}_delivered"] = round(got / (fb - fa), 3)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ns", required=True, help="the node's namespace, e.g. /stock")
    ap.add_argument("--node-name", default="cloth_sim")
    ap.add_argument("--seconds", type=float, default=5.0, help="rate window (default 5)")
    ap.add_argument("--domain", type=int, default=None, help="ROS domain (default: ROS_DOMAIN_ID)")
    ap.add_argument("--skip-rates", action="store_true")
    ap.add_argument("--first-call-trials", type=int, default=7,
                    help="new clients whose first call is timed (default 7)")
    args = ap.parse_args()
    out = {"discovered_s": {}, "first_call_s": {}, "repeat_call_max_s": {}, "errors": []}
    peer = Peer(args.domain)
    try:
        service_checks(peer, f"{args.ns.rstrip('/')}/{args.node_name}", out)
        first_call_trials(peer, f"{args.ns.rstrip('/')}/{args.node_name}", args.first_call_trials, out)
        if not args.skip_rates:
            rate_checks(peer, args.ns, args.seconds, out)
    finally:
        print(json.dumps(out), flush=True)
        peer.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
