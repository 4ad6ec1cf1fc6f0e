"""test_param_dump.py: a parameter dump of the running node (launch_scripts/param_dump.py, rclpy only),
in `ros2 param dump` YAML form, loads back with --params-file and reproduces every value and type.

The first node gets values from the command line *and* from set_parameters while running (so the dump can
only come from get_parameters); the second node starts from the dump alone. Both are read back over
get_parameters by a stock rclpy peer and compared, name by name, type by type; the second node's own dump
is the same text.

Run after `source launch_scripts/env.sh`, with the node built:
    .venv/bin/python -m pytest tests/python/test_param_dump.py -q
Domain: the module's leased one (conftest.py).
"""

from __future__ import annotations

import os
import subprocess
import sys

import pytest
import yaml

from ros_peer import REPO, NodeProc, Peer, domain, loopback_env

pytestmark = pytest.mark.usefixtures("ros_env")

DUMP = REPO / "launch_scripts" / "param_dump.py"
FQN = "/dumped/cloth_sim"


def dump(dom: int, out) -> str:
    r = subprocess.run([sys.executable, str(DUMP), FQN, "--output", str(out)], env=loopback_env(dom),
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    return out.read_text()


def test_dump_loads_back_with_the_same_values(tmp_path):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters

    dom = domain(15)
    peer = Peer(dom)
    nodes = []
    try:
        first = NodeProc(dom, ["-r", "__ns:=/dumped", "-p", "integrator:=rk4", "-p", "cloth.material:=silk",
                               "-p", "sim.gravity:=[0.0, 0.5, -9.0]", "-p", "skeleton.frame_prefix:=mocap_"])
        nodes.append(first)
        # A change made while running: only get_parameters knows it.
        req = SetParameters.Request()
        req.parameters = [Parameter(name="collision.friction",
                                    value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=0.7125))]
        res = peer.call(SetParameters, f"{FQN}/set_parameters", req)
        assert res.results[0].successful, res.results[0].reason
        want = peer.all_parameters(FQN)
        assert want["collision.friction"] == (ParameterType.PARAMETER_DOUBLE, 0.7125)
        text = dump(dom, tmp_path / "dump.yaml")
        first.stop()

        doc = yaml.safe_load(text)
        assert list(doc) == [FQN] and list(doc[FQN]) == ["ros__parameters"], text[:200]
        tree = doc[FQN]["ros__parameters"]
        assert tree["integrator"] == "rk4" and tree["sim"]["gravity"] == [0.0, 0.5, -9.0]
        assert tree["collision"]["friction"] == 0.7125 and tree["skeleton"]["frame_prefix"] == "mocap_"
        assert len(want) >= 30

        second = NodeProc(dom, ["-r", "__ns:=/dumped", "--params-file", str(tmp_path / "dump.yaml")])
        nodes.append(second)
        got = peer.all_parameters(FQN)
        diff = {n: (want.get(n), got.get(n)) for n in set(want) | set(got) if want.get(n) != got.get(n)}
        assert diff == {}, f"values that did not survive the round trip (dumped, loaded): {diff}"
        again = dump(dom, tmp_path / "again.yaml")
        second.stop()
        assert again == text
    finally:
        for n in nodes:
            n.kill()
        peer.close()
