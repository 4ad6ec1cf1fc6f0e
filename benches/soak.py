#!/usr/bin/env python3
"""soak.py: cloth_node for a bounded time under 120 Hz skeleton input from rclpy, with a subscriber.

Not a test and not in CI (the full run takes 10 minutes): a soak benchmark that shows the node
holds over time (no memory growth, no creeping skips or latency). Run from the repository root:

    bash launch_scripts/soak.sh [--minutes 10] [--rate 120] [--json FILE]

(soak.sh builds the node, sources launch_scripts/env.sh and runs this with .venv/bin/python.)

It starts one cloth_node (`skeleton.source:=topic`, defaults otherwise) in a run-unique namespace
and a real rclpy (Fast DDS) peer that publishes `cloth_sim/msg/Skeleton` at --rate Hz on an
absolute schedule (the fixture dancer of tests/data/generate_fixtures.py, one 4/3 s hula cycle
precomputed and looped, stamped with the wall clock) and subscribes to `cloth/points` and
`/diagnostics`. Every minute (--interval seconds) it records one row:
- `rss_mib` / `hwm_mib`: the node's VmRSS and VmHWM from /proc/PID/status;
- `frames_skipped`: the node's own counter (diagnostics, cumulative) and its increase this row;
- `node_latency_ms_p99`: p99 over the row of the node's per-second `latency_ms_max` (sample
  received -> frame published, inside the node), with the row's mean of `latency_ms_mean`;
- `sub_latency_ms_p50/p99`: at the subscriber, receive wall time minus the cloud's stamp (= the
  skeleton sample's wall time at the publisher: publish -> DDS -> step -> DDS -> here);
- `clouds_hz`, `sent_hz`, `late_sends`: delivered and published rates, and how many input samples
  the publisher sent over 5 ms late (its own lag on a loaded machine, not the node's);
- `load1`: the machine's 1-minute load average at the row (the machine may be shared).
Rows go to stdout as JSON lines; at the end a markdown table for README. Bounded: the node is
stopped (SIGINT, then kill) after --minutes whatever happens. DDS stays on loopback, in
ROS_DOMAIN_ID (default 140).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
NODE = Path(os.environ.get("CLOTH_NODE", REPO / "target" / "release" / "cloth_node"))
CANONICAL = (
    "pelvis spine chest neck head left_hip left_knee left_ankle left_foot right_hip right_knee right_ankle "
    "right_foot left_shoulder left_elbow left_wrist right_shoulder right_elbow right_wrist"
).split()
LATE_S = 0.005


def percentile(xs, q):
    xs = sorted(xs)
    if not xs:
        return float("nan")
    return xs[min(len(xs) - 1, int(math.ceil(q * len(xs))) - 1)]


def rss_mib(pid: int) -> tuple[float, float]:
    """(VmRSS, VmHWM) of pid in MiB."""
    got = {}
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        k, _, v = line.partition(":")
        if k in ("VmRSS", "VmHWM"):
            got[k] = int(v.split()[0]) / 1024.0
    return got.get("VmRSS", float("nan")), got.get("VmHWM", float("nan"))


def hula_cycle(rate: float) -> list[list[tuple[float, float, float]]]:
    """One 4/3 s hula cycle of the fixture dancer at `rate`: per sample, the canonical joints' positions."""
    sys.path.insert(0, str(REPO / "tests" / "data"))
    import generate_fixtures as fx
    n = max(1, round(rate / fx.HULA_HZ))
    out = []
    for k in range(n):
        s = fx.dance(k / fx.HULA_HZ / n)
        out.append([tuple(float(c) for c in s.joints[j][1]) for j in CANONICAL])
    return out


class NodeProc:
    """cloth_node on topic input, its stderr kept (the last lines go into a failure's message)."""

    def __init__(self, ns: str, env: dict):
        if not NODE.is_file():
            sys.exit(f"soak: {NODE} is not built (bash launch_scripts/build.sh)")
        argv = [str(NODE), "--ros-args", "-r", f"__ns:={ns}", "-p", "skeleton.source:=topic"]
        self.proc = subprocess.Popen(argv, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        self.lines: list[str] = []
        self.ready = threading.Event()
        threading.Thread(target=self._read, daemon=True).start()
        if not self.ready.wait(30):
            self.stop()
            sys.exit("soak: cloth_node not ready after 30 s:\n" + "\n".join(self.lines[-20:]))

    def _read(self):
        for line in self.proc.stderr:
            self.lines.append(line.rstrip())
            del self.lines[:-200]
            if "cloth_node ready" in line:
                self.ready.set()

    def stop(self):
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=5)


class Soak:
    """The rclpy side: the skeleton publisher thread, the cloud and diagnostics subscriptions."""

    def __init__(self, args, ns: str):
        import rclpy
        from cloth_sim.msg import Skeleton
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import Point
        from rclpy.executors import SingleThreadedExecutor
        from sensor_msgs.msg import PointCloud2

        self.args, self.ns = args, ns
        self.lock = threading.Lock()
        self.clouds: list[tuple[float, float]] = []  # (receive wall time, stamp)
        self.diags: list[dict] = []
        self.sent = 0
        self.late = 0
        self.stop = threading.Event()
        rclpy.init(domain_id=args.domain)
        self.rclpy = rclpy
        self.node = rclpy.create_node(f"soak_p{os.getpid()}")
        self.pub = self.node.create_publisher(Skeleton, f"{ns}/skeleton", 10)
        self.node.create_subscription(PointCloud2, f"{ns}/cloth/points", self._on_cloud, 10, raw=True)
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, 10)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        threading.Thread(target=self.executor.spin, daemon=True).start()
        # Messages built once; only the stamp changes per send (keeps the publisher's CPU low).
        self.msgs = []
        for joints in hula_cycle(args.rate):
            m = Skeleton()
            m.header.frame_id = "world"
            m.joint_names = list(CANONICAL)
            m.positions = [Point(x=p[0], y=p[1], z=p[2]) for p in joints]
            m.confidences = [1.0] * len(CANONICAL)
            self.msgs.append(m)
        self.fqn = f"{ns}/cloth_sim:"

    def _on_cloud(self, raw: bytes):
        now = time.time()
        if len(raw) >= 12:
            sec, nsec = struct.unpack_from("<iI", raw, 4)
            with self.lock:
                self.clouds.append((now, sec + nsec * 1e-9))

    def _on_diag(self, msg):
        for s in msg.status:
            if s.name.startswith(self.fqn):
                with self.lock:
                    self.diags.append({kv.key: kv.value for kv in s.values})

    def publish_loop(self, until: float):
        """Publishes at --rate on an absolute schedule until wall time `until` (bounded)."""
        period = 1.0 / self.args.rate
        t0 = time.time()
        k = 0
        while not self.stop.is_set():
            due = t0 + k * period
            if due >= until:
                break
            now = time.time()
            if now < due:
                time.sleep(due - now)
                now = time.time()
            if now - due > LATE_S:
                self.late += 1
            m = self.msgs[k % len(self.msgs)]
            sec = int(now)
            m.header.stamp.sec, m.header.stamp.nanosec = sec, min(999_999_999, int((now - sec) * 1e9))
            self.pub.publish(m)
            self.sent += 1
            k += 1

    def take(self) -> tuple[list, list]:
        with self.lock:
            c, d = self.clouds, self.diags
            self.clouds, self.diags = [], []
        return c, d

    def close(self):
        self.stop.set()
        self.executor.shutdown(timeout_sec=2)
        self.node.destroy_node()
        self.rclpy.shutdown()


def floats(diags: list[dict], key: str) -> list[float]:
    out = []
    for d in diags:
        try:
            out.append(float(d[key]))
        except (KeyError, ValueError):
            pass
    return out


def row(minute: float, pid: int, clouds, diags, seconds: float, sent: int, late: int, skipped_before: int) -> dict:
    rss, hwm = rss_mib(pid)
    skipped = int(floats(diags, "frames_skipped")[-1]) if floats(diags, "frames_skipped") else skipped_before
    lat = [1e3 * (r - s) for r, s in clouds]
    return {
        "minute": round(minute, 2),
        "rss_mib": round(rss, 1),
        "hwm_mib": round(hwm, 1),
        "frames_skipped": skipped,
        "frames_skipped_delta": skipped - skipped_before,
        "node_latency_ms_p99": round(percentile(floats(diags, "latency_ms_max"), 0.99), 2),
        "node_latency_ms_mean": round(sum(floats(diags, "latency_ms_mean")) / max(1, len(diags)), 2),
        "step_time_ms_p99": round(percentile(floats(diags, "step_time_ms"), 0.99), 2),
        "sub_latency_ms_p50": round(percentile(lat, 0.50), 2),
        "sub_latency_ms_p99": round(percentile(lat, 0.99), 2),
        "clouds_hz": round(len(clouds) / seconds, 1),
        "sent_hz": round(sent / seconds, 1),
        "late_sends": late,
        "diagnostics": len(diags),
        "load1": float(Path("/proc/loadavg").read_text().split()[0]),
    }


def table(rows: list[dict]) -> str:
    cols = ["minute", "rss_mib", "frames_skipped", "node_latency_ms_p99", "sub_latency_ms_p50",
            "sub_latency_ms_p99", "clouds_hz", "sent_hz", "late_sends", "load1"]
    out = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    out += ["| " + " | ".join(str(r[c]) for c in cols) + " |" for r in rows]
    return "\n".join(out)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--minutes", type=float, default=10.0, help="how long the node runs (bounded; 0.5 for a smoke run)")
    ap.add_argument("--interval", type=float, default=60.0, help="seconds per recorded row (default one minute)")
    ap.add_argument("--rate", type=float, default=120.0, help="skeleton input rate, Hz")
    ap.add_argument("--domain", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", "140")))
    ap.add_argument("--json", type=Path, help="also write all rows to this file")
    args = ap.parse_args()
    if not (0 < args.minutes <= 120) or not (0 < args.interval) or not (1 <= args.rate <= 1000):
        ap.error("--minutes in (0, 120], --interval > 0, --rate in [1, 1000]")
    env = dict(os.environ, ROS_DOMAIN_ID=str(args.domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_LOCALHOST_ONLY="1")
    os.environ.update(env)
    ns = f"/soak_p{os.getpid()}"
    node = NodeProc(ns, env)
    soak = Soak(args, ns)
    rows: list[dict] = []
    try:
        # The clock starts at the first cloud: discovery on a loaded machine can take seconds.
        warm = threading.Thread(target=soak.publish_loop, args=(time.time() + 60,), daemon=True)
        warm.start()
        t_wait = time.time()
        while not soak.clouds and time.time() - t_wait < 60:
            if node.proc.poll() is not None:
                print("soak: the node exited:\n" + "\n".join(node.lines[-20:]), file=sys.stderr)
                return 1
            time.sleep(0.1)
        soak.stop.set()
        warm.join(timeout=2)
        if not soak.clouds:
            print("soak: no cloud from the node within 60 s (discovery?):\n" + "\n".join(node.lines[-20:]),
                  file=sys.stderr)
            return 1
        print(f"soak: first cloud after {time.time() - t_wait:.1f} s", file=sys.stderr)
        soak.stop.clear()
        soak.take()
        soak.sent = soak.late = 0
        deadline = time.time() + 60 * args.minutes
        pub = threading.Thread(target=soak.publish_loop, args=(deadline,), daemon=True)
        t_start = time.time()
        pub.start()
        skipped, sent0, late0 = 0, 0, 0
        t_row = t_start
        while time.time() < deadline - 1e-3:
            time.sleep(max(0.0, min(t_row + args.interval, deadline) - time.time()))
            if node.proc.poll() is not None:
                print("soak: the node exited:\n" + "\n".join(node.lines[-20:]), file=sys.stderr)
                return 1
            now = time.time()
            clouds, diags = soak.take()
            sent, late = soak.sent, soak.late
            r = row((now - t_start) / 60.0, node.proc.pid, clouds, diags, now - t_row, sent - sent0,
                    late - late0, skipped)
            skipped, sent0, late0, t_row = r["frames_skipped"], sent, late, now
            rows.append(r)
            print(json.dumps(r), flush=True)
        pub.join(timeout=2)
    finally:
        soak.close()
        node.stop()
    print("\n" + table(rows))
    if args.json:
        args.json.write_text(json.dumps({"rate_hz": args.rate, "minutes": args.minutes, "rows": rows}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
