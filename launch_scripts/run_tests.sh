#!/usr/bin/env bash
# run_tests.sh: every test of cloth_sim in one command, on a fresh machine too: the Python side
# (real rclpy wheels, rosidl-built tf2_msgs and cloth_sim msgs, rosbags), the Rust tests (engine,
# ROS layer, node and replay against real peers), then the rclpy/pytest suite. DDS stays on loopback.
# Usage: bash launch_scripts/run_tests.sh   (ROS_DOMAIN_ID, default 77, is the first of the CLOTH_SIM_DOMAIN_COUNT=16 domains the tests lease one each)
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_LOCALHOST_ONLY=1
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-77}"

step() { printf '\n== %s\n' "$*"; }

step "Python side (.venv: rclpy, message types, rosbags)"
bash launch_scripts/setup_python.sh

step "Rust build"
cargo build --release --bins

step "Rust tests"
CLOTH_SIM_PYTHON="$ROOT/.venv/bin/python" cargo test --release

step "Python tests (rclpy against the node, visualiser, fixtures)"
bash tests/python/run_python_tests.sh
