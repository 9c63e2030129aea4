#!/usr/bin/env bash
# Per-kernel breakdown of a spreading scene in its spread stage, 1 and 2 threads, from one checkpoint.
# usage: bash benchmarks/headline_breakdown.sh SCENE [STEPS] [SPREAD_STEPS] [MAX_MAKE_STEPS] [-- --set K=V ...]
#   SCENE           e.g. scenes/roller_small.toml, scenes/roller_counter_rotation.toml
#   STEPS           steps measured per thread count (default 2000)
#   SPREAD_STEPS    steps into the spread at which the checkpoint is taken (default 2000)
#   MAX_MAKE_STEPS  step budget for making the checkpoint (default 0: none; the checkpoint is then taken where the
#                   budget ends, in whatever stage, and the breakdown says which stage it measured)
# The checkpoint is made once ($OUT/<scene>_spread<SPREAD_STEPS>.h5, kept for later runs: delete it after a
# change of the scene or of the physics). Prints bench_scene's report: wall time, particle-steps/s, rebuilds and
# steps per rebuild, the System's stage timers and every device launch label.
# FROM_START=1: no checkpoint, STEPS steps from the scene's start (the fill and settle, not the spread).
set -euo pipefail
cd "$(dirname "$0")/.."
SCENE=${1:?scene file}; STEPS=${2:-2000}; SPREAD=${3:-2000}; BUDGET=${4:-0}
shift $(( $# < 4 ? $# : 4 ))
[ "${1:-}" = "--" ] && shift
SETS=("$@")
BENCH=${BENCH:-./build/bench_scene}
[ -x "$BENCH" ] || { echo "build bench_scene first (cmake --build build --target bench_scene)"; exit 1; }
OUT=${OUT:-/tmp/spreadsim-headline}; mkdir -p "$OUT"
name=$(basename "$SCENE" .toml)
if [ "${FROM_START:-0}" = 1 ]; then
  START=()
else
  CK="$OUT/${name}_spread${SPREAD}.h5"
  if [ ! -f "$CK" ]; then
    "$BENCH" "$SCENE" "${SETS[@]}" --threads 2 --make-checkpoint "$CK" --spread-steps "$SPREAD" --max-steps "$BUDGET"
  fi
  START=(--checkpoint "$CK")
fi
for t in 1 2; do
  echo "== $name, $t thread(s), $STEPS steps"
  "$BENCH" "$SCENE" "${SETS[@]}" "${START[@]}" --steps "$STEPS" --threads "$t"
done
