#!/usr/bin/env bash
# quiet_measure.sh: the README "Speed" quiet tables (issues 11, 12), the costume CPU shares (14) and an idle node,
# each command in turn. Run on a quiet machine from the repo root after launch_scripts/build.sh:
#   bash benches/quiet_measure.sh > /tmp/quiet.log 2>&1
cd "$(dirname "$0")/.."
set -u
B=target/release/cloth_bench
R=target/release/cloth_replay
uptime
for i in 1 2 3; do $B throughput --grid 64 --capsules 16 --json --seconds 1; done
for t in 1 2; do for i in 1 2; do $B throughput --grid 128 --capsules 16 --threads $t --json --seconds 1; done; done
for t in 1 2; do for i in 1 2; do $B throughput --grid 32 --capsules 16 --threads $t --json --seconds 1; done; done
for i in 1 2 3; do $B frame --frames 300 --json; done
for i in 1 2; do $B frame --frames 300 --engine --json; done
# As the node runs frames: one every 1/60 s, sleeping in between (a frame after a sleep costs more).
for i in 1 2 3; do $B frame --frames 300 --json; $B frame --frames 300 --paced --json; done
# A fresh output each time: replacing an old 42 MB file frees it inside rename (about 20 ms).
for i in 1 2; do rm -f /tmp/qm_$i.mcap; /usr/bin/time -f "replay wall %e s cpu %U+%S s" $R tests/data/demo_100hz --out /tmp/qm_$i.mcap >/dev/null 2>/tmp/qm_err_$i; tail -1 /tmp/qm_err_$i; done
for i in 1 2; do rm -f /tmp/qmf_$i.mcap; /usr/bin/time -f "replay fast_implicit wall %e s cpu %U+%S s" $R tests/data/demo_100hz --out /tmp/qmf_$i.mcap --ros-args -p integrator:=fast_implicit >/dev/null 2>/tmp/qmf_err_$i; tail -1 /tmp/qmf_err_$i; done
uptime
echo "== costumes (CPU s per 3.98 simulated s)"
for g in "skirt" "pau -p garment.layers:=2 -p cloth.self_collision:=auto" "pau -p garment.layers:=2 -p cloth.self_collision:=off" "pau -p garment.layers:=3 -p cloth.self_collision:=auto" "pau -p garment.layers:=3 -p cloth.self_collision:=off" "ti_leaf -p cloth.self_collision:=auto" "ti_leaf -p cloth.self_collision:=off"; do
  for i in 1 2; do rm -f /tmp/qc.mcap; /usr/bin/time -f "costume $g: wall %e s cpu %U+%S s" $R tests/data/demo_100hz --out /tmp/qc.mcap --ros-args -p cloth.material:=cotton -p garment.type:=$g >/dev/null 2>/tmp/qc_err; tail -1 /tmp/qc_err; done
done
uptime
$B skirt --seconds 2 --repeats 2 --out /tmp/qm_skirt
uptime
echo "== the node on the demo dancer with a subscriber on points and markers (node_probe, 30 s)"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST ROS_DOMAIN_ID=71
target/release/cloth_node --ros-args --params-file config/cloth_sim.demo.yaml >/tmp/qm_node.log 2>&1 &
NP=$!
sleep 3
bash launch_scripts/cargo_patched.sh bench --locked --bench node_probe -- --seconds 30 --pid $NP 2>/tmp/qm_probe.err
kill -INT $NP
wait $NP
uptime
echo "== an idle node (tf input that never comes): CPU share and wake-ups over 10 s"
target/release/cloth_node --ros-args -p skeleton.source:=tf >/tmp/qm_idle.log 2>&1 &
NP=$!
sleep 3
sleeps() { grep -h '^voluntary_ctxt_switches' /proc/$NP/task/*/status | awk '{s+=$2} END {print s}'; }
ticks() { awk '{print $14 + $15}' /proc/$NP/stat; }
c0=$(sleeps); t0=$(ticks)
sleep 10
c1=$(sleeps); t1=$(ticks)
share=$(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.1f", (b - a) / 10 }')  # 1/100 s ticks over 10 s
echo "idle node: $share % of a core, $(( (c1 - c0) / 10 )) wake-ups/s"
kill -INT $NP
wait $NP
uptime
