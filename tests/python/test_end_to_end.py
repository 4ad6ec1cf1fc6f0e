"""test_end_to_end.py: pytest round trips over DDS: fake publisher -> visualise.py --snapshot -> check_snapshot.py, and the failure paths.

Run after `source launch_scripts/env.sh`: the module's processes inherit its leased domain (conftest.py):
    .venv/bin/python -m pytest tests/python -q
Every subprocess is bounded by a timeout.
"""

import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
PY = sys.executable
VISUALISE = REPO / "launch_scripts" / "visualise.py"
FAKE = REPO / "tests" / "python" / "fake_cloth_publisher.py"
CHECK = REPO / "tests" / "python" / "check_snapshot.py"

pytestmark = pytest.mark.usefixtures("ros_env")


def run(*args, timeout=60):
    return subprocess.run([PY, *map(str, args)], capture_output=True, text=True, timeout=timeout)


@pytest.fixture
def publisher(request):
    ns, *extra = request.param
    ns = f"{ns}_p{os.getpid()}"  # unique to this run
    proc = subprocess.Popen([PY, str(FAKE), "--ns", ns, "--seconds", "40", *extra],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    yield ns
    proc.terminate()
    proc.wait(timeout=10)


@pytest.mark.parametrize("publisher", [("/e2e_best_effort",), ("/e2e_reliable", "--reliable")], indirect=True)
def test_snapshot_of_a_publisher_shows_a_shaded_cloth(publisher, tmp_path):
    png = tmp_path / "snap.png"
    r = run(VISUALISE, "--ns", publisher, "--snapshot", png, "--frames", "3", "--timeout", "30")
    assert r.returncode == 0, r.stderr
    c = run(CHECK, png)
    assert c.returncode == 0, c.stdout + c.stderr


def test_snapshot_without_a_publisher_times_out_with_a_reason(tmp_path):
    png = tmp_path / "none.png"
    r = run(VISUALISE, "--ns", "/e2e_nobody", "--snapshot", png, "--timeout", "2")
    assert r.returncode == 1
    assert "timed out after 2 s" in r.stderr and "/e2e_nobody/cloth/points" in r.stderr
    assert not png.exists()


def test_blank_picture_fails_the_check(tmp_path):
    from PIL import Image

    png = tmp_path / "blank.png"
    Image.new("RGB", (400, 300), "#f4f4f4").save(png)
    c = run(CHECK, png)
    assert c.returncode == 1 and "almost blank" in c.stderr


def test_bad_arguments_exit_2():
    r = run(VISUALISE, "--snapshot", "/nonexistent-dir/x.png")
    assert r.returncode == 2 and "does not exist" in r.stderr
