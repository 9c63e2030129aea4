#!/usr/bin/env bash
# The freeze's error and speed-up on a full scene: benchmarks/paired_change.sh with the variant
# numerics.freeze=true (the base is the scene's own setting, off by default).
# usage: bash benchmarks/freeze_error.sh SCENE "SEEDS" THREADS OUT [-- --set K=V ...]
#   e.g. bash benchmarks/freeze_error.sh scenes/roller_small.toml "1 2 3" 1 /tmp/freeze
#        bash benchmarks/freeze_error.sh scenes/roller_small.toml "1" 2 /tmp/freeze_m -- --set 'numerics.freeze_body_margin=1 mm'
set -euo pipefail
SCENE=${1:?scene file}; SEEDS=${2:-1 2 3}; THREADS=${3:-2}; OUT=${4:-/tmp/spreadsim-freeze}
shift $(( $# < 4 ? $# : 4 ))
exec bash "$(dirname "$0")/paired_change.sh" "$SCENE" "$SEEDS" "$THREADS" "$OUT" "numerics.freeze=true" "$@"
