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
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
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

export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-73}"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_LOCALHOST_ONLY=1
NS="${CLOTH_SIM_NS:-/demo}"
NODE="$ROOT/target/release/cloth_node"

# Build when the binary is missing or any source is newer than it.
if [[ ! -x "$NODE" ]] || [[ -n "$(find src msg patches Cargo.toml Cargo.lock -newer "$NODE" -print -quit 2>/dev/null)" ]]; then
    echo "[demo] building cloth_node (launch_scripts/build.sh: patched rustdds)"
    bash "$ROOT/launch_scripts/build.sh"
fi
if [[ ! -x "$ROOT/.venv/bin/python" || ! -f "$ROOT/build/python_interfaces/interfaces.stamp" ]]; then
    echo "[demo] setting up the Python side (launch_scripts/setup_python.sh)"
    bash "$ROOT/launch_scripts/setup_python.sh"
fi
# shellcheck source=env.sh
source "$ROOT/launch_scripts/env.sh"

NODE_PID=""
cleanup() {
    if [[ -n "$NODE_PID" ]] && kill -0 "$NODE_PID" 2>/dev/null; then
        kill -INT "$NODE_PID" 2>/dev/null || true
        for _ in $(seq 1 30); do kill -0 "$NODE_PID" 2>/dev/null || break; sleep 0.1; done
        kill -KILL "$NODE_PID" 2>/dev/null || true
    fi
}
trap cleanup EXIT
trap 'exit 130' INT TERM

echo "[demo] cloth_node in $NS on ROS_DOMAIN_ID=$ROS_DOMAIN_ID (loopback only)"
"$NODE" --ros-args -r "__ns:=$NS" --params-file "$ROOT/config/cloth_sim.demo.yaml" "${NODE_ARGS[@]}" &
NODE_PID=$!
sleep 0.5
kill -0 "$NODE_PID" 2>/dev/null || { wait "$NODE_PID" || true; echo "[demo] cloth_node did not start" >&2; exit 1; }

echo "[demo] visualiser (close the window or Ctrl-C to stop)"
# The demo prefixes its /tf frames with the namespace (demo/pelvis), so two dancers do not clash.
"$CLOTH_SIM_PYTHON" "$ROOT/launch_scripts/visualise.py" --ns "$NS" "${VIS_ARGS[@]}"
