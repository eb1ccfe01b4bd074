#!/usr/bin/env bash
# Same-run comparison of `infer --box` (the true box of each single-car IG02
# validation photo, one process per photo) with OpenCV GrabCut
# (../shared/peers/peer_grabcut.py, which scores both sets of masks).
# Prints our median seconds per photo, GrabCut's, the ratio and both car I/U.
# Usage: scripts/bench_infer_box_vs_grabcut.sh [IG02_DIR] [OUT_DIR] [XTASK_BIN]
set -euo pipefail
cd "$(dirname "$0")/.."
R=${1:-../shared/data/real/ig02}
OUT=${2:-target/bench/infer_box}
BIN=${3:-target/release/xtask}
PY=${PEER_PY:-$HOME/.cache/peers/venv/bin/python}
[ -x "$BIN" ] || cargo build --release -q -p xtask
cargo build --release -q -p experiments --example ig02_boxes
mkdir -p "$OUT"
target/release/examples/ig02_boxes "$R" cars_val.txt 1000 > "$OUT/boxes.txt"
times=()
while read -r id box; do
  s=$("$BIN" infer --image "$R/cars/$id.image.png" --box "$box" --out "$OUT/$id" 2>/dev/null | tail -1)
  times+=("$(sed 's/.*seconds=\([0-9.]*\).*/\1/' <<<"$s")")
done < "$OUT/boxes.txt"
ours=$(printf '%s\n' "${times[@]}" | sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}')
all=$("$PY" ../shared/peers/peer_grabcut.py --ig02 "$R" --split val --ours-masks "$OUT")
p=$(tail -1 <<<"$all")
gc=$(sed 's/.*seconds=\([0-9.]*\).*/\1/' <<<"$p")
iou=$(grep -o 'ours_iou=[0-9.]*' <<<"$all" | tail -1)
echo "photos=${#times[@]} ours_s=$ours grabcut_s=$gc ratio=$(python3 -c "print(f'{$ours/$gc:.3f}')") $iou $p"
