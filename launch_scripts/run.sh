#!/usr/bin/env bash
# run.sh: the main job in one command: builds the patched release binaries (build.sh) and runs
# cloth_node on the built-in hula dancer. Arguments go to cloth_node (e.g. --ros-args -r __ns:=/dancer).
# Usage: bash launch_scripts/run.sh [cloth_node args...]
# DDS: ROS_DOMAIN_ID and ROS_AUTOMATIC_DISCOVERY_RANGE are the caller's; unset, they default to a
# private domain (73) on this machine only (LOCALHOST).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/launch_scripts/build.sh" >&2
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-73}"
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
exec "$ROOT/target/release/cloth_node" "$@"
