"""test_interfaces.py: pytest wrapper: the built tf2_msgs/cloth_sim types and a 1 MB cloud round-trip through rclpy (check_interfaces.py)."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent


@pytest.mark.usefixtures("ros_env")
def test_built_types_round_trip_through_rclpy():
    r = subprocess.run([sys.executable, str(HERE / "check_interfaces.py"), "--timeout", "20"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stdout + r.stderr
