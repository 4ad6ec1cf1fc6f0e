"""test_fuzz_rtps.py: hostile packets. Real RTPS datagrams of a live session (the node publishing to a
stock rclpy peer, which calls a service) are captured on loopback, mutated (rtps_fuzz.Mutator: truncated,
flipped, absurd lengths, absurd DATA_FRAG fragment numbers and sizes, absurd sequence numbers and bitmaps,
DATA re-sent as DATA_FRAG, splices, repeats, invented participants) and sent to the node's own UDP ports on
127.0.0.1 only. Bounded: CLOTH_SIM_FUZZ_COUNT datagrams (default 20000) and CLOTH_SIM_FUZZ_SECONDS
(default 25 s), seed CLOTH_SIM_FUZZ_SEED (default 9).

The node must have every socket on 127.0.0.1 (patches/rustdds/0020): a mutated SPDP locator then
cannot make it send anywhere but loopback. Passes when the node never exits, keeps publishing to the peer that was there, answers ~/pause, and a
fresh stock peer still gets its topics afterwards. The node runs under an address-space limit
(RLIMIT_AS, 3 GiB) so that a datagram that makes it allocate gigabytes kills it (a finding) instead of
the machine.

Run after `source launch_scripts/env.sh`, with the node built:
    .venv/bin/python -m pytest tests/python/test_fuzz_rtps.py -q
Domain: the module's leased one (conftest.py).
"""

from __future__ import annotations

import os
import resource
import socket
import threading
import time

import pytest

import rtps_fuzz
from ros_peer import Counter, NodeProc, Peer, domain, wait_for

pytestmark = pytest.mark.usefixtures("ros_env")

COUNT = int(os.environ.get("CLOTH_SIM_FUZZ_COUNT", "20000"))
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
    from diagnostic_msgs.msg import DiagnosticArray
    from std_srvs.srv import SetBool
    from visualization_msgs.msg import MarkerArray

    dom = domain(14)
    node = NodeProc(dom, ["-r", "__ns:=/fuzz"], preexec_fn=limit_address_space)
    peer = Peer(dom, "fuzz_peer")
    try:
        points = Counter(peer, PointCloud2, "/fuzz/cloth/points")
        markers = Counter(peer, MarkerArray, "/fuzz/cloth/markers")
        wait_for(lambda: points.count > 5 and markers.count > 2, 20, "clouds and markers before fuzzing")
        # Mutated SPDP may name any locator address: the node must be unable to send off this host.
        sockets = rtps_fuzz.udp_sockets(node.pid)
        assert all(ip == "127.0.0.1" for ip, _ in sockets), (
            f"the node has sockets off loopback {sockets}: build with patches/rustdds (0020) before fuzzing, so "
            f"that mutated locators cannot make it send anywhere but 127.0.0.1")
        node_ports = {port for ip, port in sockets}
        targets = sorted(port for ip, port in sockets if port in rtps_fuzz.domain_ports(dom))
        assert targets, f"no unicast RTPS port of the node found: {rtps_fuzz.udp_sockets(node.pid)}"

        # A session to capture: clouds and meshes (DATA_FRAG), diagnostics (DATA), acks, discovery,
        # service calls (requests and replies).
        peer.node.create_subscription(DiagnosticArray, "/diagnostics", lambda _m: None, 10)
        result = {}
        cap = threading.Thread(target=lambda: result.update(r=rtps_fuzz.capture(dom, node_ports, seconds=4.0)))
        cap.start()
        time.sleep(0.5)
        for data in (True, False):
            peer.call(SetBool, "/fuzz/cloth_sim/pause", SetBool.Request(data=data))
        cap.join()
        datagrams, how = result["r"]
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
                        f"are in {crash}; log:\n{node.log(200)}")
        assert sent >= min(COUNT, 500), f"only {sent} datagrams sent in {elapsed:.1f} s"

        # A stock peer that arrives afterwards is discovered and gets its topics; the node's own
        # diagnostics (through it) say whether frames are still made and handed to DDS.
        fresh = Peer(dom, "fresh_peer")
        try:
            late = Counter(fresh, PointCloud2, "/fuzz/cloth/points")
            late_markers = Counter(fresh, MarkerArray, "/fuzz/cloth/markers")
            diags = []
            fresh.node.create_subscription(DiagnosticArray, "/diagnostics", diags.append, 10)

            def state() -> str:
                vals = {v.key: v.value for d in diags[-1:] for s in d.status for v in s.values}
                keep = ("frames_published", "publish_rate_hz", "points_dropped", "markers_dropped", "paused")
                return f"node diagnostics: { {k: vals.get(k) for k in keep} }; log:\n{node.log(200)}"
            # Replayed ~/pause requests (captured, then given fresh sequence numbers) are real
            # requests: the node may have been paused by them. Resuming is also the service check,
            # from the fresh peer: a valid-looking HEARTBEAT forged with the old peer's GUID (its
            # firstSN moved forward) legitimately makes the node ignore that client's request writer,
            # which no RTPS implementation can tell from the real one without DDS Security.
            resumed = fresh.call(SetBool, "/fuzz/cloth_sim/pause", SetBool.Request(data=False), timeout=15)
            assert resumed.success, resumed.message
            wait_for(lambda: late.count > 5 and late_markers.count > 2, 20,
                     lambda: "a fresh peer's clouds and markers (" + state() + ")")
            # Still publishing to the peer that was there, and still serving.
            after = time.time()
            before = points.count
            wait_for(lambda: points.count > before + 10 and points.last > after, 15,
                     lambda: "clouds to the existing peer after fuzzing (" + state() + ")")
        finally:
            fresh.close()
        assert node.alive()
        assert rss_mib(node.pid) < 1024, f"node RSS {rss_mib(node.pid):.0f} MiB after fuzzing"
    finally:
        peer.close()
        node.stop()
