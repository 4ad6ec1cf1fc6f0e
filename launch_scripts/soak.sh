#!/usr/bin/env bash
# soak.sh: the soak benchmark (benches/soak.py): cloth_node for --minutes (default 10) under 120 Hz
# rclpy skeleton input with a subscriber; one row a minute of RSS, frames skipped and p99 latency.
# Usage: bash launch_scripts/soak.sh [--minutes 10] [--interval 60] [--rate 120] [--json FILE]
#   bash launch_scripts/soak.sh --minutes 0.5 --interval 10   # smoke run, 30 s
# Not part of CI (too long). Builds the node and the Python side when missing. Environment:
# ROS_DOMAIN_ID (default 75); DDS stays on loopback.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
cd "$CLOTH_SIM_ROOT"
case "${1:-}" in -h|--help) sed -n '2,7p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;; esac
cs_loopback 75
cs_ensure_node
cs_python_env
exec "$CLOTH_SIM_PYTHON" benches/soak.py "$@"
