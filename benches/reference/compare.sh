#!/usr/bin/env bash
# Throughput side by side, in one run: cloth_bench (ours), the scalar C reference (built here
# with cc) and Taichi's CPU backend (PyPI `taichi`, installed into target/taichi-venv if it is
# not there). Usage: bash benches/reference/compare.sh [GRID] [CAPSULES] [SECONDS] [REPEATS]
# Prints one JSON line per engine and run; on a shared machine compare the *_per_cpu_s figures.
set -euo pipefail
cd "$(dirname "$0")/../.."
GRID=${1:-64}; CAPS=${2:-16}; SECONDS_=${3:-2}; REPEATS=${4:-3}
mkdir -p target/reference
cc -O2 -fno-tree-vectorize -o target/reference/cloth_ref benches/reference/cloth_ref.c -lm
# The patched build, as every other script: a plain `cargo build` would swap target/'s crates.
bash launch_scripts/cargo_patched.sh build --release --locked --bin cloth_bench >&2
TAICHI=target/taichi-venv/bin/python
if [ ! -x "$TAICHI" ] || ! "$TAICHI" -c 'import taichi' 2>/dev/null; then
    python3 -m venv target/taichi-venv >&2 && target/taichi-venv/bin/pip install -q taichi >&2 \
        || echo '{"engine":"Taichi","error":"taichi did not install from PyPI here"}'
fi
for _ in $(seq "$REPEATS"); do
    target/release/cloth_bench throughput --grid "$GRID" --capsules "$CAPS" --seconds "$SECONDS_" --json
    target/reference/cloth_ref "$GRID" "$CAPS" "$SECONDS_"
    if "$TAICHI" -c 'import taichi' 2>/dev/null; then
        "$TAICHI" benches/reference/taichi_ref.py "$GRID" "$CAPS" "$SECONDS_" 1 2>/dev/null | tail -1
    fi
done
