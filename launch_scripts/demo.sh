#!/usr/bin/env bash
# demo.sh: the whole system in one command: cloth_node on the built-in hula dancer plus the rclpy visualiser, DDS kept on this machine.
#
# Usage: launch_scripts/demo.sh [visualise.py options...] [-- cloth_node --ros-args ...]
#   launch_scripts/demo.sh                                  # live window
#   launch_scripts/demo.sh --snapshot skirt.png --frames 20 # headless picture, then exit
#   launch_scripts/demo.sh --gif dance.gif --seconds 4      # headless animation, then exit
#   launch_scripts/demo.sh -- -p integrator:=rk4            # node arguments after --
# Builds target/release/cloth_node if it is missing or older than the sources, and runs
# setup_python.sh if .venv/ is not ready. Environment: ROS_DOMAIN_ID (default 73, a private
# domain so the demo does not meet other ROS graphs), CLOTH_SIM_NS (node namespace, default
# /demo). The node is stopped (SIGINT) when the visualiser exits or on Ctrl-C.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
ROOT="$CLOTH_SIM_ROOT"
cd "$ROOT"

VIS_ARGS=()
NODE_ARGS=()
while [[ $# -gt 0 ]]; do
    case "$1" in
        --) shift; NODE_ARGS=("$@"); break ;;
        -h|--help) sed -n '2,12p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
        *) VIS_ARGS+=("$1"); shift ;;
    esac
done

cs_loopback 73
NS="${CLOTH_SIM_NS:-/demo}"
cs_ensure_node
cs_python_env
cs_node_trap

echo "[demo] cloth_node in $NS on ROS_DOMAIN_ID=$ROS_DOMAIN_ID (loopback only)"
cs_node_start -r "__ns:=$NS" --params-file "$ROOT/config/cloth_sim.demo.yaml" "${NODE_ARGS[@]}"
sleep 0.5
kill -0 "$CS_NODE_PID" 2>/dev/null || { wait "$CS_NODE_PID" || true; echo "[demo] cloth_node did not start" >&2; exit 1; }

echo "[demo] visualiser (close the window or Ctrl-C to stop)"
# The demo prefixes its /tf frames with the namespace (demo/pelvis), so two dancers do not clash.
"$CLOTH_SIM_PYTHON" "$ROOT/launch_scripts/visualise.py" --ns "$NS" "${VIS_ARGS[@]}"
