#!/usr/bin/env bash
# run_python_tests.sh: the Python side's tests in one command (for .ci/run): setup_python.sh, then pytest over tests/python with DDS on loopback.
# Usage: tests/python/run_python_tests.sh [pytest args...]   (ROS_DOMAIN_ID, default 77: the first domain the modules lease theirs from, see conftest.py)
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
cd "$ROOT"
launch_scripts/setup_python.sh
# shellcheck source=../../launch_scripts/env.sh
source launch_scripts/env.sh
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-77}"
export MPLBACKEND=Agg
exec "$CLOTH_SIM_PYTHON" -m pytest tests/python -q "$@"
