#!/usr/bin/env bash
# Same-run comparison of the superpixel example with scikit-image (the peer
# in ../shared/peers): quickshift at (k=2, d=10) and (k=5, d=20), SLIC at
# n=400, alternating the two ROUNDS times; each side reports the median of
# 5 timed runs; prints the medians of those, the ratio, the segment counts,
# and our boundary recall on synth_car.
# Usage: scripts/bench_superpixel_vs_peer.sh [INPUTS_DIR] [ROUNDS]
set -euo pipefail
cd "$(dirname "$0")/.."
IN=${1:-$HOME/.cache/peers/inputs}
ROUNDS=${2:-3}
PY=${PEER_PY:-$HOME/.cache/peers/venv/bin/python}
PEER=../shared/peers/peer_quickshift.py
cargo build --release -q -p superpixel --example quickshift
BIN=target/release/examples/quickshift
median() { sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'; }
for img in synth_car astronaut; do
  for cfg in "--kernel-size 2 --max-dist 10" "--kernel-size 5 --max-dist 20" "--algo slic --n-segments 400"; do
    ours=(); theirs=()
    for _ in $(seq "$ROUNDS"); do
      # shellcheck disable=SC2086
      p=$("$PY" "$PEER" "$IN/$img.png" $cfg | tail -1)
      # shellcheck disable=SC2086
      r=$("$BIN" "$IN/$img.png" $cfg | tail -1)
      theirs+=("$(sed 's/.*seconds=//' <<<"$p")"); ours+=("$(sed 's/.*seconds=//' <<<"$r")")
      pn=$(sed 's/.*value=\([0-9]*\).*/\1/' <<<"$p"); rn=$(sed 's/segments=\([0-9]*\).*/\1/' <<<"$r")
    done
    mo=$(printf '%s\n' "${ours[@]}" | median); mt=$(printf '%s\n' "${theirs[@]}" | median)
    echo "$img [$cfg] ours=${mo}s ($rn segs) skimage=${mt}s ($pn segs) time_ratio=$(python3 -c "print(f'{$mo/$mt:.3f}')") count_ratio=$(python3 -c "print(f'{$rn/$pn:.3f}')")"
  done
done
"$BIN" "$IN/synth_car.png" --mask "$IN/synth_car_mask.png" --runs 1 | grep recall
"$BIN" "$IN/synth_car.png" --mask "$IN/synth_car_mask.png" --runs 1 --link skimage | grep recall
