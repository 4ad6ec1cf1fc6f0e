"""conftest.py: what every test module of tests/python shares.

- Each module runs in its own ROS domain, leased from domains.py (ROS_DOMAIN_ID is the first of
  the run's domains) and exported as ROS_DOMAIN_ID for the module, so every process a test starts
  (node, visualiser, publisher) is in it. DDS stays on loopback.
- `require_ros_env()`: a test that needs the Python ROS side (launch_scripts/env.sh sourced) FAILS
  without it, unless CLOTH_SIM_ALLOW_NO_PYTHON=1 says skipping is intended.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from domains import DomainLease  # noqa: E402

REPO = Path(__file__).resolve().parents[2]


def require_ros_env():
    """Fails (or skips, with CLOTH_SIM_ALLOW_NO_PYTHON=1) when launch_scripts/env.sh was not sourced."""
    if "CLOTH_SIM_ROOT" in os.environ:
        return
    why = "the Python ROS side is not set up: source launch_scripts/env.sh (tests/python/run_python_tests.sh does)"
    if os.environ.get("CLOTH_SIM_ALLOW_NO_PYTHON") == "1":
        pytest.skip(why + " [skipped: CLOTH_SIM_ALLOW_NO_PYTHON=1]")
    pytest.fail(why + " (set CLOTH_SIM_ALLOW_NO_PYTHON=1 to skip instead)")


@pytest.fixture
def ros_env():
    """For `pytestmark = pytest.mark.usefixtures("ros_env")`: see require_ros_env()."""
    require_ros_env()


@pytest.fixture(scope="module", autouse=True)
def ros_domain():
    """This module's private ROS domain (int), also in os.environ["ROS_DOMAIN_ID"] meanwhile."""
    lease = DomainLease()
    before = {k: os.environ.get(k) for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_LOCALHOST_ONLY")}
    os.environ.update(ROS_DOMAIN_ID=str(lease.domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
                      ROS_LOCALHOST_ONLY="1")
    try:
        yield lease.domain
    finally:
        for k, v in before.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
        lease.release()
