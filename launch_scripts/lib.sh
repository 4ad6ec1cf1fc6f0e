# lib.sh: what the launch scripts share; source it (bash), do not run it.
# Usage: source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"   then call the cs_* functions below.
# Sets CLOTH_SIM_ROOT (the repository) and CLOTH_NODE (the release cloth_node unless the caller set
# one); runs nothing itself.
CLOTH_SIM_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
CLOTH_NODE="${CLOTH_NODE:-$CLOTH_SIM_ROOT/target/release/cloth_node}"

# cs_loopback DEFAULT_DOMAIN: DDS stays on this machine, in the caller's ROS_DOMAIN_ID or DEFAULT_DOMAIN.
cs_loopback() {
    export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$1}"
    export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
    export ROS_LOCALHOST_ONLY=1
}

# cs_ensure_node: builds the release binaries (launch_scripts/build.sh: patched rustdds) when
# cloth_node is missing or any source is newer than it.
cs_ensure_node() {
    local r="$CLOTH_SIM_ROOT"
    if [[ ! -x "$CLOTH_NODE" ]] || [[ -n "$(cd "$r" && find src msg patches Cargo.toml Cargo.lock -newer "$CLOTH_NODE" -print -quit 2>/dev/null)" ]]; then
        echo "[cloth_sim] building cloth_node (launch_scripts/build.sh: patched rustdds)" >&2
        bash "$r/launch_scripts/build.sh"
    fi
}

# cs_python_env: the Python side (setup_python.sh when .venv or the built messages are missing),
# then launch_scripts/env.sh sourced (CLOTH_SIM_PYTHON, PYTHONPATH, loopback Fast DDS).
cs_python_env() {
    local r="$CLOTH_SIM_ROOT"
    if [[ ! -x "$r/.venv/bin/python" || ! -f "$r/build/python_interfaces/interfaces.stamp" ]]; then
        echo "[cloth_sim] setting up the Python side (launch_scripts/setup_python.sh)" >&2
        bash "$r/launch_scripts/setup_python.sh"
    fi
    # shellcheck source=env.sh
    source "$r/launch_scripts/env.sh"
}

# cs_node_start ARGS...: cloth_node in the background with ARGS (after --ros-args), its pid in
# CS_NODE_PID; stderr goes where the caller's CS_NODE_LOG says (default: inherited).
# cs_node_stop: SIGINT, up to 3 s to exit, then SIGKILL. cs_node_trap: stop it on exit and Ctrl-C.
CS_NODE_PID=""
cs_node_start() {
    if [[ -n "${CS_NODE_LOG:-}" ]]; then
        "$CLOTH_NODE" --ros-args "$@" 2>"$CS_NODE_LOG" &
    else
        "$CLOTH_NODE" --ros-args "$@" &
    fi
    CS_NODE_PID=$!
}
cs_node_stop() {
    local pid="$CS_NODE_PID"
    CS_NODE_PID=""
    if [[ -n "$pid" ]] && kill -0 "$pid" 2>/dev/null; then
        kill -INT "$pid" 2>/dev/null || true
        for _ in $(seq 1 30); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
        kill -KILL "$pid" 2>/dev/null || true
    fi
}
cs_node_trap() {
    trap cs_node_stop EXIT
    trap 'exit 130' INT TERM
}

# cs_busy_start N SECONDS: N shell busy loops (one core each), each ended by `timeout` after
# SECONDS at the latest; their pids in CS_BUSY_PIDS. cs_busy_stop ends them now (by pid).
CS_BUSY_PIDS=()
cs_busy_start() {
    local k
    for ((k = 0; k < $1; k++)); do
        timeout "$2" sh -c 'while :; do :; done' &
        CS_BUSY_PIDS+=("$!")
    done
}
cs_busy_stop() {
    local pid
    for pid in "${CS_BUSY_PIDS[@]}"; do
        kill "$pid" 2>/dev/null || true
        wait "$pid" 2>/dev/null || true
    done
    CS_BUSY_PIDS=()
}
