"""test_loop_bag.py: a looping bag drives a tf-mode node through every pass (issue 15, item 10).

What ROS users do to test: `ros2 bag play --loop`. Here `cloth_replay play BAG --loop` (stamps
not rewritten, as ros2 bag play) into `cloth_node` with `skeleton.source:=tf`, watched by a real
rclpy peer. Each pass starts 3-4 s back in time; the node has to notice (TF buffer cleared, the
cloth reset onto the body) and follow the second pass, not freeze on the last pose of the first.
"""

from __future__ import annotations

import subprocess
import time

import numpy as np
import pytest

pytestmark = pytest.mark.usefixtures("ros_env")

from node_peer import REPLAY, REPO, NodeProc, Peer, Recorder, dds_env, diag_since, points_recorder, wait_for, xyz  # noqa: E402

# bag, its messages per pass, its first and last stamp (tests/data/README.md), the node's arguments.
CASES = {
    "demo_100hz": (400, 1_700_000_000.0, 1_700_000_003.99, ["skeleton.source:=tf"], ()),
    "ros4hri_tf": (90, 1_700_000_000.0, 1_700_000_002.97, ["skeleton.body_id:=k3f9q"],
                   ("--params-file", str(REPO / "config" / "cloth_sim.ros4hri_tf.yaml"))),
}


@pytest.fixture(scope="module")
def peer(ros_domain):
    from diagnostic_msgs.msg import DiagnosticArray
    p = Peer()
    p.diagnostics = Recorder(p, DiagnosticArray, "/diagnostics", stamp_offset=4, keep=200)
    yield p
    p.close()


@pytest.mark.parametrize("bag", list(CASES))
def test_a_looping_bag_keeps_moving_the_cloth(peer, bag):
    _, first, last, params, args = CASES[bag]
    if not REPLAY.is_file():
        pytest.fail(f"{REPLAY} is not built: run `bash launch_scripts/build.sh` (or set CLOTH_REPLAY)")
    node = NodeProc(f"/loop_{bag}", *params, args=args)
    node.points = points_recorder(peer, node.topic("cloth/points"))
    play = subprocess.Popen([str(REPLAY), "play", str(REPO / "tests" / "data" / bag), "--loop",
                             "--wait-for-subscriber", "20", "--duration", "60"],
                            env=dds_env(RUST_LOG="warn,rustdds=off,ros2_client=off"),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        t0 = time.time()
        # The node saw the stamps jump back and reset the cloth (its own counter, not another node's).
        loop = wait_for(lambda: next((d for d in diag_since(peer, node, t0) if int(d["input_reset_loop"]) >= 1), None),
                        45, f"{bag}: a loop reset in {node.fqn()}'s diagnostics")
        assert int(loop["tf_loops"]) >= 1, loop
        t_loop = time.time()

        # Then it follows the second pass: clouds stamped inside the bag's span again (a frozen node
        # would only publish held frames stamped after the bag's end), over a second of bag time.
        def second_pass():
            s = [i for i in node.points.since(t_loop) if i[1] is not None and first - 1e-6 <= i[1] <= last + 1e-6]
            return len(s) > 1 and s[-1][1] - s[0][1] > 1.0 and s
        clouds = wait_for(second_pass, 20, f"{bag}: clouds of the second pass")
        stamps = [i[1] for i in clouds]
        assert all(b > a for a, b in zip(stamps, stamps[1:])), f"{bag}: second-pass stamps not increasing"
        # The skirt moves with the dance (a frozen one would not), and stays finite and on the body.
        c = np.array([xyz(i[2]).mean(axis=0) for i in clouds])
        assert np.isfinite(c).all()
        assert np.ptp(c[:, :2], axis=0).max() > 0.01, f"{bag}: the cloth did not move in the second pass: {c[[0, -1]]}"
        assert np.abs(c[:, :2]).max() < 0.3 and 0.3 < c[:, 2].min() and c[:, 2].max() < 1.2, c.min(0)
        d = wait_for(lambda: next((d for d in diag_since(peer, node, clouds[-1][0])), None), 5,
                     f"{bag}: diagnostics after the second pass")
        # Inputs kept arriving after the loop reset. Not a count against the bag's size: on a busy
        # machine a best-effort /tf sample can be lost, and the node's own count is what it saw.
        assert int(d["input_received"]) > int(loop["input_received"]), (loop["input_received"], d["input_received"])
        assert any("/tf jumped back in time" in ln for ln in node.lines), node.log()
    finally:
        play.terminate()
        try:
            play.wait(timeout=10)
        except subprocess.TimeoutExpired:
            play.kill()
        node.kill()
