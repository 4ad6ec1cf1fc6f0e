"""test_demo_snapshot.py: the one-command demo, headless: launch_scripts/demo.sh (cloth_node on the demo dancer + visualise.py --snapshot), and check_snapshot.py finds the node's skirt in the picture.

Needs the built node (run_tests.sh builds it) and the venv; DDS on loopback in the module's leased
domain (conftest.py).
"""

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
DEMO = REPO / "launch_scripts" / "demo.sh"
CHECK = REPO / "tests" / "python" / "check_snapshot.py"
NODE = REPO / "target" / "release" / "cloth_node"
CLOTH_RGB = "0.86,0.18,0.24"  # the node's cloth colour (its mesh marker's)

pytestmark = pytest.mark.usefixtures("ros_env")


def test_demo_sh_snapshot_shows_the_skirt_and_stops_the_node(tmp_path, ros_domain):
    if not NODE.is_file():
        pytest.fail(f"{NODE} is not built: run `bash launch_scripts/build.sh`")
    png = tmp_path / "demo.png"
    ns = f"/snap_test_{os.getpid()}"
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain), CLOTH_SIM_NS=ns, MPLBACKEND="Agg")
    r = subprocess.run(["bash", str(DEMO), "--snapshot", str(png), "--frames", "60", "--timeout", "30"],
                       env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-3000:]
    assert png.is_file()
    c = subprocess.run([sys.executable, str(CHECK), str(png), "--rgb", CLOTH_RGB],
                       capture_output=True, text=True, timeout=60)
    assert c.returncode == 0, c.stdout + c.stderr
    # demo.sh's trap stopped its node: no process left with this namespace (bounded wait).
    deadline = time.monotonic() + 5
    while True:
        ps = subprocess.run(["ps", "-eo", "args"], capture_output=True, text=True, timeout=10).stdout
        left = [ln for ln in ps.splitlines() if f"__ns:={ns}" in ln]
        if not left or time.monotonic() > deadline:
            break
        time.sleep(0.2)
    assert not left, f"demo.sh left its node running: {left}"


def test_the_wrong_colour_fails_the_check(tmp_path):
    # The check is specific: the committed README picture has the node's red skirt, not a blue one.
    png = REPO / "launch_scripts" / "pictures" / "skirt.png"
    ok = subprocess.run([sys.executable, str(CHECK), str(png), "--rgb", CLOTH_RGB], capture_output=True, text=True,
                        timeout=60)
    assert ok.returncode == 0, ok.stdout + ok.stderr
    bad = subprocess.run([sys.executable, str(CHECK), str(png), "--rgb", "0.1,0.3,0.9"], capture_output=True,
                         text=True, timeout=60)
    assert bad.returncode == 1 and "no cloth" in bad.stderr, bad.stdout + bad.stderr
