#!/usr/bin/env bash
# make_pictures.sh: regenerates README's pictures with the project's own tools: cloth_node on the demo dancer, rendered by visualise.py.
#
# Usage: launch_scripts/make_pictures.sh [OUT_DIR]   (default launch_scripts/pictures)
# Writes OUT_DIR/skirt.png (a snapshot) and OUT_DIR/dance.gif (a few seconds of dance), checks
# the snapshot with tests/python/check_snapshot.py and the total size (at most 1 MB); then one
# snapshot per costume: OUT_DIR/pau.png (two layers, the built-in hula print) and
# OUT_DIR/ti_leaf.png. `--costumes-only` makes only those.
# Environment: ROS_DOMAIN_ID (default 74); DDS stays on loopback.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
ROOT="$CLOTH_SIM_ROOT"
cd "$ROOT"
COSTUMES_ONLY=0
if [[ "${1:-}" == "--costumes-only" ]]; then COSTUMES_ONLY=1; shift; fi
OUT="${1:-$ROOT/launch_scripts/pictures}"
mkdir -p "$OUT"

cs_loopback 74
export MPLBACKEND=Agg
NS=/pictures
cs_ensure_node
bash "$ROOT/launch_scripts/setup_python.sh" >/dev/null
cs_python_env
cs_node_trap
CS_NODE_LOG=/dev/null

# A view framed on the dancer; the same for every picture.
VIEW=(--ns "$NS" --joint-prefix "${NS#/}/" --bounds=-0.55,0.55,-0.55,0.55,0.0,1.65 --elev 10 --azim -65)

# costume NAME PARAMS...: a snapshot of the node in one garment after 3 s of dance.
costume() {
    local name="$1"; shift
    cs_node_start -r "__ns:=$NS" --params-file "$ROOT/config/cloth_sim.demo.yaml" "$@"
    "$CLOTH_SIM_PYTHON" launch_scripts/visualise.py "${VIEW[@]}" --snapshot "$OUT/$name.png" --frames 180 \
        --width 480 --height 480 --timeout 60
    cs_node_stop
}
if (( COSTUMES_ONLY )); then
    costume pau -p garment.type:=pau -p cloth.material:=cotton
    costume ti_leaf -p garment.type:=ti_leaf -p cloth.material:=cotton
    exit 0
fi

cs_node_start -r "__ns:=$NS" --params-file "$ROOT/config/cloth_sim.demo.yaml"
# The first seconds: the skirt falls from its rest shape onto the hips; let the dance get going.
"$CLOTH_SIM_PYTHON" launch_scripts/visualise.py "${VIEW[@]}" --snapshot "$OUT/skirt.png" --frames 240 \
    --width 640 --height 640 --timeout 30
"$CLOTH_SIM_PYTHON" launch_scripts/visualise.py "${VIEW[@]}" --gif "$OUT/dance.gif" --seconds 4 --fps 8 \
    --width 360 --height 360 --timeout 30

"$CLOTH_SIM_PYTHON" tests/python/check_snapshot.py "$OUT/skirt.png" --rgb 0.86,0.18,0.24
total=$(( $(stat -c %s "$OUT/skirt.png") + $(stat -c %s "$OUT/dance.gif") ))
echo "make_pictures: $OUT/skirt.png + $OUT/dance.gif = $((total / 1024)) KiB"
if (( total > 1048576 )); then
    echo "make_pictures: the pictures are larger than 1 MB together; use a smaller --width/--fps" >&2
    exit 1
fi
cs_node_stop
costume pau -p garment.type:=pau -p cloth.material:=cotton
costume ti_leaf -p garment.type:=ti_leaf -p cloth.material:=cotton
