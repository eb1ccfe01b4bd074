#!/usr/bin/env bash
# Same-run comparison of the maxflow example with PyMaxflow (the peer in
# ../shared/peers). Alternates the two ROUNDS times per file; each side
# reports the median of 5 timed runs; prints the median of those medians,
# the ratio, and the peak RSS of each process on the last file.
# Usage: scripts/bench_maxflow_vs_peer.sh [INPUTS_DIR] [ROUNDS]
set -euo pipefail
cd "$(dirname "$0")/.."
IN=${1:-$HOME/.cache/peers/inputs}
ROUNDS=${2:-5}
PY=${PEER_PY:-$HOME/.cache/peers/venv/bin/python}
PEER=../shared/peers/peer_maxflow.py
cargo build --release -q -p maxflow --example dimacs
BIN=target/release/examples/dimacs
median() { sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'; }
rss() { python3 -c 'import resource,subprocess,sys; subprocess.run(sys.argv[1:],stdout=subprocess.DEVNULL); print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)' "$@"; }
for f in planar_1000 planar_20000 grid4_500x375 grid8_500x375; do
  ours=(); theirs=()
  for _ in $(seq "$ROUNDS"); do
    p=$("$PY" "$PEER" "$IN/$f.max" | tail -1)
    r=$("$BIN" "$IN/$f.max" | tail -1)
    theirs+=("$(sed 's/.*seconds=//' <<<"$p")"); ours+=("$(sed 's/.*seconds=//' <<<"$r")")
    pv=$(sed 's/.*value=\([0-9]*\).*/\1/' <<<"$p"); rv=$(sed 's/flow=\([0-9]*\).*/\1/' <<<"$r")
    [ "$pv" = "$rv" ] || { echo "VALUE MISMATCH on $f: peer $pv ours $rv"; exit 1; }
  done
  mo=$(printf '%s\n' "${ours[@]}" | median); mt=$(printf '%s\n' "${theirs[@]}" | median)
  echo "$f flow=$rv ours=$mo pymaxflow=$mt ratio=$(python3 -c "print(f'{$mo/$mt:.3f}')")"
done
echo "peak_rss_kb grid8: ours=$(rss "$BIN" "$IN/grid8_500x375.max") pymaxflow=$(rss "$PY" "$PEER" "$IN/grid8_500x375.max")"
