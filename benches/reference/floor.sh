#!/usr/bin/env bash
# Ours against the AVX-512 C floor (spring_floor.c) on the throughput scene without capsules,
# interleaved in one run: `cloth_bench throughput --capsules 0` beside spring_floor.c built with
# `cc -O3 -march=native`, the physics (mode 0) and without the square root and division
# (mode 1). The floor shows what a lean sweep in this layout reaches on this CPU (a
# reference, not a proof of a bound).
# Usage: bash benches/reference/floor.sh [GRID] [SECONDS] [REPEATS]
# Prints one JSON line per engine and run; on a shared machine compare the *_per_cpu_s figures.
set -euo pipefail
cd "$(dirname "$0")/../.."
GRID=${1:-64}; SECONDS_=${2:-2}; REPEATS=${3:-3}
if ! grep -qw avx512f /proc/cpuinfo; then
    echo '{"engine":"AVX-512 C floor","error":"this CPU has no AVX-512F"}'
    exit 0
fi
mkdir -p target/reference
cc -O3 -march=native -o target/reference/spring_floor benches/reference/spring_floor.c -lm
bash launch_scripts/cargo_patched.sh build --release --locked --bin cloth_bench >&2
for _ in $(seq "$REPEATS"); do
    target/release/cloth_bench throughput --grid "$GRID" --capsules 0 --seconds "$SECONDS_" --json
    target/reference/spring_floor "$GRID" 0 "$SECONDS_"
    target/reference/spring_floor "$GRID" 1 "$SECONDS_"
done
