#!/usr/bin/env bash
# run_tests.sh: every test of cloth_sim in one command, on a fresh machine too: the Python side
# (real rclpy wheels, rosidl-built tf2_msgs and cloth_sim msgs, rosbags), the Rust tests (engine,
# ROS layer, node and replay against real peers), then the rclpy/pytest suite, and its node tests
# once more beside two bounded busy loops (a loaded machine). DDS stays on loopback.
# Usage: bash launch_scripts/run_tests.sh   (ROS_DOMAIN_ID, default 77, is the first of the CLOTH_SIM_DOMAIN_COUNT=16 domains the tests lease one each)
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
ROOT="$CLOTH_SIM_ROOT"
cd "$ROOT"
cs_loopback 77

step() { printf '\n== %s\n' "$*"; }

# The two-hosts test (tests/python/test_two_hosts.py) makes network namespaces with iproute2.
if ! command -v ip >/dev/null 2>&1 && [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    step "iproute2 (for the two-hosts test)"
    { apt-get install -y iproute2 || { apt-get update && apt-get install -y iproute2; }; } >/dev/null 2>&1 \
        || echo "iproute2 could not be installed: the two-hosts test will skip"
fi

step "Python side (.venv: rclpy, message types, rosbags)"
bash launch_scripts/setup_python.sh

# Built and tested against our patched rustdds (patches/rustdds/, see README "Patched dependencies").
step "Rust build (patched rustdds)"
bash launch_scripts/build.sh

# Issue 13: no function over about 80 lines in src/, declarative tables excepted.
step "Function lengths (launch_scripts/fn_lengths.py)"
"$ROOT/.venv/bin/python" launch_scripts/fn_lengths.py src

step "Rust tests"
CLOTH_SIM_PYTHON="$ROOT/.venv/bin/python" bash launch_scripts/cargo_patched.sh test --release --locked

step "Python tests (rclpy against the node, visualiser, fixtures)"
bash tests/python/run_python_tests.sh

# Issue 13, item 4b: the tests must hold on a loaded machine. The rclpy tests of the node
# (test_node_rclpy.py: rates, time windows, TF and topic input, services) run again with two busy
# loops beside them, one per core of a 2-core CI machine, each ended by `timeout` at the latest.
# That module and the looping bag (test_loop_bag.py): their waits depend on the node keeping pace
# (the failure seen while the machine compiled was there); the whole suite twice would cost CI ~10
# more minutes.
step "Python node tests again, beside two busy loops (loaded machine)"
BUSY_S="${CLOTH_SIM_BUSY_SECONDS:-900}"
cs_busy_start 2 "$BUSY_S"
trap cs_busy_stop EXIT
rc=0
(source launch_scripts/env.sh && MPLBACKEND=Agg "$CLOTH_SIM_PYTHON" -m pytest tests/python/test_node_rclpy.py tests/python/test_loop_bag.py -q) \
    || rc=$?
cs_busy_stop
exit "$rc"
