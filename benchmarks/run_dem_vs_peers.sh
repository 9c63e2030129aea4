#!/usr/bin/env bash
# spreadsim against LAMMPS and LIGGGHTS on the peers' "dense" scene, back to back on this machine.
# usage: bash benchmarks/run_dem_vs_peers.sh [N] [steps]   (defaults: 20000, 10000)
# Writes $OUT/spreadsim.csv (bench_dem rows) and the peers' results.tsv under $PEERS_WORK; prints both.
set -euo pipefail
cd "$(dirname "$0")/.."
N=${1:-20000}; STEPS=${2:-10000}
OUT=${OUT:-/tmp/spreadsim-bench}; mkdir -p "$OUT"
export PEERS_WORK=${PEERS_WORK:-$OUT/peers}
PEERS=../shared/bench/peers
BENCH=./build/bench_dem
[ -x "$BENCH" ] || { echo "build bench_dem first (tools/setup.sh)"; exit 1; }
: > "$OUT/spreadsim.csv"
header=""
for law in base coh; do
  for t in 1 2; do
    "$BENCH" --data "$PEERS/data" --scene dense --law "$law" -n "$N" --steps "$STEPS" --threads "$t" $header \
      | tee -a "$OUT/spreadsim.csv"
    header="--no-header"
  done
done
SCENE=dense COH_NS="$N" QUIET_WAIT=60 bash "$PEERS/run_peers.sh" "$N" "$STEPS"
/usr/bin/python3 "$PEERS/tsv2md.py" "$PEERS_WORK/results.tsv"
