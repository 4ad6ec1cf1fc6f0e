"""test_fuzz_rtps.py: hostile packets. Real RTPS datagrams of a live session (the node publishing to a
stock rclpy peer, which calls a service) are captured on loopback, mutated (rtps_fuzz.Mutator: truncated,
flipped, absurd lengths, absurd DATA_FRAG fragment numbers and sizes, absurd sequence numbers and bitmaps,
DATA re-sent as DATA_FRAG, splices, repeats, invented participants) and sent to the node's own UDP ports on
127.0.0.1 only. Bounded: CLOTH_SIM_FUZZ_COUNT datagrams (default 4000) and CLOTH_SIM_FUZZ_SECONDS
(default 25 s), seed CLOTH_SIM_FUZZ_SEED (default 9).

Passes when the node never exits, keeps publishing to the peer that was there, answers ~/pause, and a
fresh stock peer still gets its topics afterwards. The node runs under an address-space limit
(RLIMIT_AS, 3 GiB) so that a datagram that makes it allocate gigabytes kills it (a finding) instead of
the machine.

Run after `source launch_scripts/env.sh`, with the node built:
    .venv/bin/python -m pytest tests/python/test_fuzz_rtps.py -q
Domain: ROS_DOMAIN_ID + 14 (see ros_peer.domain).
"""

from __future__ import annotations

import os
import resource
import socket
import time

import pytest

import rtps_fuzz
from ros_peer import Counter, NodeProc, Peer, domain, wait_for

pytestmark = pytest.mark.skipif(os.environ.get("CLOTH_SIM_ROOT") is None, reason="source launch_scripts/env.sh first")

COUNT = int(os.environ.get("CLOTH_SIM_FUZZ_COUNT", "4000"))
SECONDS = float(os.environ.get("CLOTH_SIM_FUZZ_SECONDS", "25"))
SEED = int(os.environ.get("CLOTH_SIM_FUZZ_SEED", "9"))
ADDRESS_SPACE = 3 << 30


def limit_address_space():
    resource.setrlimit(resource.RLIMIT_AS, (ADDRESS_SPACE, ADDRESS_SPACE))


def rss_mib(pid: int) -> float:
    for line in open(f"/proc/{pid}/status"):
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return 0.0


def test_hostile_datagrams_neither_crash_nor_stall_the_node(tmp_path):
    from sensor_msgs.msg import PointCloud2
    from std_srvs.srv import SetBool
    from visualization_msgs.msg import MarkerArray

    dom = domain(14)
    node = NodeProc(dom, ["-r", "__ns:=/fuzz"], preexec_fn=limit_address_space)
    peer = Peer(dom, "fuzz_peer")
    try:
        points = Counter(peer, PointCloud2, "/fuzz/cloth/points")
        markers = Counter(peer, MarkerArray, "/fuzz/cloth/markers")
        wait_for(lambda: points.count > 5 and markers.count > 2, 20, "clouds and markers before fuzzing")
        node_ports = {port for ip, port in rtps_fuzz.udp_sockets(node.pid)}
        targets = sorted(port for ip, port in rtps_fuzz.udp_sockets(node.pid)
                         if ip in ("127.0.0.1", "0.0.0.0") and port in rtps_fuzz.domain_ports(dom)
                         and port not in (rtps_fuzz.PB + rtps_fuzz.DG * dom, rtps_fuzz.PB + rtps_fuzz.DG * dom + 1))
        assert targets, f"no unicast RTPS port of the node found: {rtps_fuzz.udp_sockets(node.pid)}"

        # A session to capture: clouds and meshes (DATA_FRAG), acks, discovery, a service call.
        peer.call(SetBool, "/fuzz/cloth_sim/pause", SetBool.Request(data=False))
        datagrams, how = rtps_fuzz.capture(dom, node_ports, seconds=3.0)
        corpus = rtps_fuzz.select_corpus(datagrams)
        kinds = sorted({k for d in corpus for k in rtps_fuzz.kinds(d)})
        print(f"captured {len(datagrams)} datagrams by {how}; corpus {len(corpus)}, submessages {kinds}")
        assert len(corpus) >= 5, f"captured only {len(corpus)} RTPS datagrams ({how})"
        if how.startswith("AF_PACKET"):
            for k in ("DATA", "DATA_FRAG", "HEARTBEAT", "ACKNACK"):
                assert k in kinds, f"the capture has no {k}: {kinds}"

        mut = rtps_fuzz.Mutator(corpus, SEED)
        tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sent, by_op, recent = 0, {}, []
        t0 = time.monotonic()
        while sent < COUNT and time.monotonic() - t0 < SECONDS:
            name, data = mut.next()
            for port in targets:
                try:
                    tx.sendto(data, ("127.0.0.1", port))
                except OSError:
                    pass
            sent += 1
            by_op[name] = by_op.get(name, 0) + 1
            recent = (recent + [(name, data)])[-50:]
            if sent % 50 == 0:
                time.sleep(0.005)  # paced: the receive buffers are not what is being tested
            if sent % 200 == 0 and not node.alive():
                break
        tx.close()
        elapsed = time.monotonic() - t0
        print(f"sent {sent} mutated datagrams to ports {targets} in {elapsed:.1f} s: {by_op}")
        if not node.alive():
            crash = tmp_path / "last_datagrams.bin"
            with open(crash, "wb") as f:
                for name, data in recent:
                    f.write(name.encode() + b"\n" + len(data).to_bytes(4, "big") + data)
            pytest.fail(f"cloth_node exited (status {node.proc.returncode}) after {sent} datagrams; the last 50 "
                        f"are in {crash}; log:\n{node.log()}")
        assert sent >= min(COUNT, 500), f"only {sent} datagrams sent in {elapsed:.1f} s"

        # Still publishing to the peer that was there, and still serving.
        after = time.time()
        before = points.count
        wait_for(lambda: points.count > before + 10 and points.last > after, 15,
                 "clouds to the existing peer after fuzzing")
        assert peer.call(SetBool, "/fuzz/cloth_sim/pause", SetBool.Request(data=False), timeout=15).success
        # A stock peer that arrives afterwards is discovered and gets its topics.
        fresh = Peer(dom, "fresh_peer")
        try:
            late = Counter(fresh, PointCloud2, "/fuzz/cloth/points")
            late_markers = Counter(fresh, MarkerArray, "/fuzz/cloth/markers")
            wait_for(lambda: late.count > 5 and late_markers.count > 2, 20, "a fresh peer's clouds and markers")
        finally:
            fresh.close()
        assert node.alive()
        assert rss_mib(node.pid) < 1024, f"node RSS {rss_mib(node.pid):.0f} MiB after fuzzing"
    finally:
        peer.close()
        node.stop()
