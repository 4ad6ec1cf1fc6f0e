# env.sh: source me (bash/zsh) for the Python side: built tf2_msgs/cloth_sim rclpy types, loopback-only Fast DDS (stock).
# Usage: source launch_scripts/env.sh   then run tools with "$CLOTH_SIM_PYTHON" (= .venv/bin/python).
# Sets nothing about ROS_DOMAIN_ID: keep the caller's.
if [ -n "${BASH_SOURCE:-}" ]; then _cs_here="${BASH_SOURCE[0]}"; elif [ -n "${ZSH_VERSION:-}" ]; then _cs_here="${(%):-%x}"; else _cs_here="$0"; fi
CLOTH_SIM_ROOT="$(cd "$(dirname "$_cs_here")/.." && pwd)"
export CLOTH_SIM_ROOT
export CLOTH_SIM_PYTHON="$CLOTH_SIM_ROOT/.venv/bin/python"
_cs_inst="$CLOTH_SIM_ROOT/build/python_interfaces/install"

# Prepend once, so sourcing twice does not grow the paths.
_cs_prepend() {  # $1 variable name, $2 directory
    eval "_cs_cur=\${$1:-}"
    case ":$_cs_cur:" in
        *":$2:"*) ;;
        *) if [ -n "$_cs_cur" ]; then eval "export $1=\"\$2:\$_cs_cur\""; else eval "export $1=\"\$2\""; fi ;;
    esac
}
_cs_prepend PYTHONPATH "$_cs_inst/lib/python3.11/site-packages"
_cs_prepend LD_LIBRARY_PATH "$_cs_inst/lib"

export RMW_IMPLEMENTATION=rmw_fastrtps_cpp
# DDS stays on this machine.
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_LOCALHOST_ONLY=1
# Fast DDS runs stock: the node's traffic needs no profile. For messages over 1 MB (large custom
# garments) set CLOTH_SIM_LARGE_MESSAGES=1 before sourcing: 4 MiB socket buffers and shared memory
# (config/fastdds_large_messages.xml).
if [ "${CLOTH_SIM_LARGE_MESSAGES:-0}" = 1 ]; then
    export FASTRTPS_DEFAULT_PROFILES_FILE="$CLOTH_SIM_ROOT/config/fastdds_large_messages.xml"
fi

if [ ! -x "$CLOTH_SIM_PYTHON" ] || [ ! -d "$_cs_inst" ]; then
    echo "env.sh: the Python side is not built yet; run launch_scripts/setup_python.sh" >&2
fi
unset _cs_here _cs_inst _cs_cur
unset -f _cs_prepend
