#!/usr/bin/env python3
"""measure_delivery.py: delivered rate and latency of cloth_node's cloud and markers at an rclpy subscriber, against message size, with and without the Fast DDS profile.

Not a test: a measurement that prints a markdown table (for README). Run from the repository root
after `bash launch_scripts/build.sh` and launch_scripts/setup_python.sh:

    .venv/bin/python tests/python/measure_delivery.py [--domain 72] [--seconds 4] [--sizes 48x20,96x40]
        [--profiles off,on] [--link loopback|veth]

It starts one cloth_node on the demo dancer (60 Hz), and for each garment resolution (set live
through `garment.columns` / `garment.rows`, which rebuilds the cloth) counts, at an rclpy
subscriber (reliable, keep last 10, as rclpy's default), the distinct stamps received per second
on `cloth/points` and `cloth/markers` and the latency = receive wall time - header stamp (the demo
stamps with the wall clock, the same clock on one machine). Each profile setting runs in its own
subscriber process: `on` loads config/fastdds_large_messages.xml (FASTRTPS_DEFAULT_PROFILES_FILE,
as env.sh does with CLOTH_SIM_LARGE_MESSAGES=1), `off` runs Fast DDS's defaults (stock, what a
ROS user has). `--link veth` puts the node and the subscriber on two "machines": two network
namespaces joined by a 1500-MTU veth pair (tests/python/test_two_hosts.py makes and removes them;
root needed), discovery SUBNET inside them only. The node's own step time (from
/diagnostics) is shown so a slow simulation is not mistaken for a slow transport.
DDS stays on loopback, in --domain.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
NODE = REPO / "target" / "release" / "cloth_node"
PROFILE = REPO / "config" / "fastdds_large_messages.xml"
DEFAULT_SIZES = "6x3,12x6,24x10,32x14,40x17,48x20,64x28,96x40,128x56"


def loopback_env(domain: int) -> dict:
    return dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
                ROS_LOCALHOST_ONLY="1")


def percentile(xs, q):
    xs = sorted(xs)
    if not xs:
        return float("nan")
    return xs[min(len(xs) - 1, int(round(q * (len(xs) - 1))))]


def worker(args) -> int:
    """One subscriber process: measures every size on the running node, prints one JSON line per size."""
    import struct

    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rcl_interfaces.srv import SetParameters
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import PointCloud2
    from visualization_msgs.msg import MarkerArray

    rclpy.init(domain_id=args.domain)
    node = rclpy.create_node("measure_delivery")
    lock = threading.Lock()
    rec = {"points": [], "markers": []}
    step_ms: list[float] = []
    published_hz: list[float] = []

    def cb(key, off):
        def f(raw):
            now = time.time()
            sec, nsec = struct.unpack_from("<iI", raw, off) if len(raw) >= off + 8 else (0, 0)
            with lock:
                rec[key].append((now, sec + nsec * 1e-9, len(raw)))
        return f

    node.create_subscription(PointCloud2, f"{args.ns}/cloth/points", cb("points", 4), 10, raw=True)
    node.create_subscription(MarkerArray, f"{args.ns}/cloth/markers", cb("markers", 8), 10, raw=True)

    def on_diag(msg):
        for s in msg.status:
            for kv in s.values:
                dest = {"step_time_ms": step_ms, "publish_rate_hz": published_hz}.get(kv.key)
                if dest is not None:
                    try:
                        dest.append(float(kv.value))
                    except ValueError:
                        pass
    node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 10)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    spin = threading.Thread(target=ex.spin, daemon=True)
    spin.start()
    client = node.create_client(SetParameters, f"{args.ns}/cloth_sim/set_parameters")
    if not client.wait_for_service(timeout_sec=15):
        print("measure_delivery: the node's set_parameters service is not there", file=sys.stderr)
        return 1

    def set_size(c, r) -> bool:
        req = SetParameters.Request(parameters=[Parameter("garment.columns", value=c).to_parameter_msg(),
                                                Parameter("garment.rows", value=r).to_parameter_msg()])
        for _ in range(10):
            done = threading.Event()
            fut = client.call_async(req)
            fut.add_done_callback(lambda _f: done.set())
            if done.wait(2.0) and fut.result() is not None:
                return all(x.successful for x in fut.result().results)
            client.remove_pending_request(fut)
        return False

    for size in args.sizes.split(","):
        c, r = (int(v) for v in size.split("x"))
        if not set_size(c, r):
            print(json.dumps({"size": size, "error": "set_parameters failed"}), flush=True)
            continue
        time.sleep(1.5)  # rebuild, rematch, old frames drained
        with lock:
            for v in rec.values():
                v.clear()
            step_ms.clear()
            published_hz.clear()
        t0 = time.time()
        time.sleep(args.seconds)
        t1 = time.time()
        row = {"size": size, "particles": c * r, "profile": args.profile,
               "step_ms": sum(step_ms) / len(step_ms) if step_ms else float("nan"),
               "published_hz": sum(published_hz) / len(published_hz) if published_hz else float("nan")}
        with lock:
            for key, items in rec.items():
                items = [i for i in items if t0 <= i[0] < t1]
                lat = [i[0] - i[1] for i in items]
                row[key] = {"bytes": max((i[2] for i in items), default=0),
                            "hz": len({i[1] for i in items}) / (t1 - t0),
                            "lat_ms_p50": 1e3 * percentile(lat, 0.5), "lat_ms_p95": 1e3 * percentile(lat, 0.95)}
        print(json.dumps(row), flush=True)
    ex.shutdown(timeout_sec=2)
    spin.join(timeout=2)
    node.destroy_node()
    rclpy.shutdown()
    return 0


def fmt_size(b: int) -> str:
    return f"{b / 1e6:.2f} MB" if b >= 1e6 else f"{b / 1e3:.1f} KB" if b >= 1e3 else f"{b} B"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--domain", type=int, default=72, help="ROS_DOMAIN_ID of the run (default 72)")
    ap.add_argument("--seconds", type=float, default=4.0, help="measuring window per size (default 4)")
    ap.add_argument("--sizes", default=DEFAULT_SIZES, help=f"garment columns x rows, comma separated (default {DEFAULT_SIZES})")
    ap.add_argument("--profiles", default="off,on", help="Fast DDS profile settings to run: off (stock), on, or both (default off,on)")
    ap.add_argument("--link", choices=["loopback", "veth"], default="loopback",
                    help="loopback (one machine) or veth (two network namespaces, 1500-byte MTU; root)")
    ap.add_argument("--node", type=Path, default=NODE, help="the cloth_node executable")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--profile", default="on", help=argparse.SUPPRESS)
    ap.add_argument("--ns", default="/measure", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        return worker(args)
    if not args.node.is_file():
        ap.error(f"{args.node} does not exist (bash launch_scripts/build.sh)")
    for size in args.sizes.split(","):
        try:
            c, r = (int(v) for v in size.split("x"))
            assert c >= 3 and r >= 2
        except (ValueError, AssertionError):
            ap.error(f"--sizes: {size!r} is not COLUMNSxROWS with columns >= 3, rows >= 2")

    hosts = None
    env = loopback_env(args.domain)
    wrap = {"node": [], "worker": []}
    if args.link == "veth":
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        import test_two_hosts as two

        reason = two.namespaces_unavailable()
        if reason:
            ap.error(f"--link veth: {reason}")
        hosts = two.TwoHosts()
        hosts.make()
        two.DOMAIN = args.domain
        env = two.namespace_env()
        wrap = {"node": ["ip", "netns", "exec", hosts.a], "worker": ["ip", "netns", "exec", hosts.b]}
    node = subprocess.Popen([*wrap["node"], str(args.node), "--ros-args", "-r", f"__ns:={args.ns}"], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rows = []
    try:
        time.sleep(1.0)
        for profile in args.profiles.split(","):
            wenv = dict(env)
            if profile == "on":
                wenv["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(PROFILE)
            else:
                wenv.pop("FASTRTPS_DEFAULT_PROFILES_FILE", None)
            budget = 60 + len(args.sizes.split(",")) * (args.seconds + 6)
            out = subprocess.run([*wrap["worker"], sys.executable, __file__, "--worker", "--profile", profile, "--domain",
                                  str(args.domain), "--seconds", str(args.seconds), "--sizes", args.sizes,
                                  "--ns", args.ns], env=wenv, capture_output=True, text=True, timeout=budget)
            got = [json.loads(line) for line in out.stdout.splitlines() if line.startswith("{")]
            if out.returncode != 0 or not got:
                print(f"measure_delivery: the profile={profile} subscriber exited {out.returncode}:\n"
                      f"{out.stderr[-2000:]}", file=sys.stderr)
                if not got:
                    return 1
            for r in got:
                r["link"] = args.link
            rows += got
    finally:
        node.send_signal(signal.SIGINT)
        try:
            node.wait(timeout=5)
        except subprocess.TimeoutExpired:
            node.kill()
        if hosts is not None:
            hosts.remove()

    print("| link | garment (cols x rows) | particles | profile | node step [ms] | published Hz | cloud size | cloud Hz "
          "| cloud latency p50 / p95 [ms] | markers size | markers Hz | markers latency p50 / p95 [ms] |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        if "error" in r:
            print(f"| {args.link} | {r['size']} | | | {r['error']} | | | | | | | |")
            continue
        p, m = r["points"], r["markers"]
        print(f"| {r['link']} | {r['size']} | {r['particles']} | {r['profile']} | {r['step_ms']:.2f} | {r['published_hz']:.1f} | {fmt_size(p['bytes'])} | "
              f"{p['hz']:.1f} | {p['lat_ms_p50']:.1f} / {p['lat_ms_p95']:.1f} | {fmt_size(m['bytes'])} | {m['hz']:.1f} | "
              f"{m['lat_ms_p50']:.1f} / {m['lat_ms_p95']:.1f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
