# The helpers every family file of results/sweeps/ sources (see results/README.md, "Sweeps").
#   bash results/sweeps/FAMILY.sh [SWEEP ARGS...]   run every sweep of the family here (resumable), or on a
#                                                   cluster with --slurm submit|script|status|collect ...
#   bash results/sweeps/FAMILY.sh plot              sweep.csv of each sweep (its complete cases) and its plots
#   bash results/sweeps/FAMILY.sh check             every case parsed (sweep --slurm script into $SWEEP_OUT)
#                                                   and `spreadsim check` on each grid value
# SPREADSIM (default build/spreadsim) and SWEEP_OUT (default out/sweeps) may be set. The paths are the
# repository's: the family file changes into it first.
set -uo pipefail
cd "$(dirname "${BASH_SOURCE[1]}")/../.." || exit 1
SPREADSIM=${SPREADSIM:-build/spreadsim}
SWEEP_OUT=${SWEEP_OUT:-out/sweeps}
PYTHON=${PYTHON:-/usr/bin/python3}
MODE=run
case "${1:-}" in
  plot | check) MODE=$1; shift ;;
esac
EXTRA=("$@")
STATUS=0

# sweep NAME SCENE [--set K=V ...] --grid K=V1,V2 ...: one `spreadsim sweep` into $SWEEP_OUT/NAME.
sweep() {
  local name=$1 scene=$2 rc=0
  shift 2
  local out="$SWEEP_OUT/$name"
  case $MODE in
    run)
      if [ "$STATUS" -eq 4 ]; then return; fi  # stopped: the next sweeps wait for the next round
      "$SPREADSIM" sweep "$scene" "$@" --out "$out" "${EXTRA[@]}" || rc=$?
      if [ "$rc" -eq 4 ] || [ "$STATUS" -eq 0 ]; then STATUS=$rc; fi ;;
    plot)
      "$SPREADSIM" sweep "$scene" "$@" --out "$out" --slurm collect || STATUS=1 ;;
    check)
      "$SPREADSIM" sweep "$scene" "$@" --out "$out" --slurm script >/dev/null || { echo "FAILED: sweep $name"; STATUS=1; }
      check_values "$name" "$scene" "$@" ;;
  esac
}

# Each grid value once (the other grids at their first values), with the sweep's --set overrides.
check_values() {
  local name=$1 scene=$2
  shift 2
  local sets=() grids=() g key v
  while [ $# -gt 0 ]; do
    case $1 in
      --set) sets+=(--set "$2"); shift 2 ;;
      --grid) grids+=("$2"); shift 2 ;;
      *) shift ;;
    esac
  done
  local firsts=()
  for g in "${grids[@]}"; do firsts+=(--set "${g%%,*}"); done
  for g in "${grids[@]}"; do
    key=${g%%=*}
    IFS=',' read -ra vals <<<"${g#*=}"
    for v in "${vals[@]}"; do
      if "$SPREADSIM" check "$scene" "${sets[@]}" "${firsts[@]}" --set "$key=$v" --threads 1 >/dev/null 2>"$SWEEP_OUT/check.err"; then
        echo "ok     $name: $key=$v"
      else
        echo "FAILED $name: $key=$v: $(cat "$SWEEP_OUT/check.err")"
        STATUS=1
      fi
    done
  done
}

# plot NAME PLOT_SWEEP_ARGS... -o FILE: tools/plot_sweep.py on $SWEEP_OUT/NAME/sweep.csv (plot mode only).
plot() {
  [ "$MODE" = plot ] || return 0
  local name=$1 file
  shift
  file=$SWEEP_OUT/$name/sweep.csv
  if [ ! -s "$file" ] || [ "$(wc -l <"$file")" -lt 2 ]; then
    echo "skip: $name: no complete case in $file"
    return 0
  fi
  "$PYTHON" tools/plot_sweep.py "$file" "$@" || STATUS=1
}

mkdir -p "$SWEEP_OUT"
