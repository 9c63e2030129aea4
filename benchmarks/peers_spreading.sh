#!/usr/bin/env bash
# spreadsim against LIGGGHTS and LAMMPS on the blade scene's spread, side by side from one start.
# usage: bash benchmarks/peers_spreading.sh CHECKPOINT.h5 [steps]      (steps default 2000)
#   CHECKPOINT: bench_scene's checkpoint of the Hertz blade scene in its spread, without sleepers:
#     ./build/bench_scene scenes/blade.toml --set contact.normal_law=hertz_mindlin \
#       --set 'material.ti64.young_modulus=0.2 MPa' --set numerics.freeze=false \
#       --make-checkpoint CK.h5 --spread-steps 24000 --threads 2
#   env: OUT (default /tmp/spreadsim-peers-spreading), NPS ("1 2": threads / ranks), REPEATS (1; each repeat
#        runs the codes in the other order), CODES ("spreadsim liggghts lammps"), FREEZE_ON (1: spreadsim also
#        with the freeze on, reported, not in the ratio), ROLL (LIGGGHTS rolling law: epsd2 | cdt | off),
#        QUIET_WAIT (60: before each run wait up to this many seconds for an idle machine; 0: no wait)
# Writes OUT/start/ (the converted start), OUT/<run>.log and .time, OUT/commands.txt, OUT/runs.tsv, OUT/table.md.
set -euo pipefail
cd "$(dirname "$0")/.."
CK=${1:?usage: peers_spreading.sh CHECKPOINT.h5 [steps]}
STEPS=${2:-2000}
OUT=${OUT:-/tmp/spreadsim-peers-spreading}; mkdir -p "$OUT"
NPS=${NPS:-"1 2"}; REPEATS=${REPEATS:-1}; CODES=${CODES:-"spreadsim liggghts lammps"}
FREEZE_ON=${FREEZE_ON:-1}; ROLL=${ROLL:-epsd2}; QUIET_WAIT=${QUIET_WAIT:-60}
BENCH=./build/bench_scene
HERE=benchmarks/peers_spreading
[ -x "$BENCH" ] || { echo "build bench_scene first (cmake --build build --target bench_scene)" >&2; exit 1; }
[ -f "$CK" ] || { echo "no checkpoint $CK" >&2; exit 1; }
for c in $CODES; do
  case $c in
    liggghts) command -v liggghts >/dev/null || { echo "liggghts missing (apt-get install liggghts)" >&2; exit 1; } ;;
    lammps) command -v lmp >/dev/null || { echo "lmp missing (apt-get install lammps)" >&2; exit 1; } ;;
    spreadsim) ;;
    *) echo "unknown code $c" >&2; exit 1 ;;
  esac
done
command -v mpirun >/dev/null || { echo "mpirun missing (apt-get install openmpi-bin)" >&2; exit 1; }
[ "$(id -u)" = 0 ] && export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
/usr/bin/python3 $HERE/ck2liggghts.py "$CK" "$OUT/start" | tee "$OUT/start.txt"

busy_jiffies() { awk '/^cpu /{print $2+$3+$4+$7+$8+$9}' /proc/stat; }
wait_quiet() {  # as ../shared/bench/peers/run_peers.sh: other processes below 0.3 CPU-s in 3 s
  local t0=$SECONDS a b; [ "$QUIET_WAIT" -gt 0 ] || return 0
  while :; do
    a=$(busy_jiffies); sleep 3; b=$(busy_jiffies)
    [ $(( (b - a) * 100 / $(getconf CLK_TCK) )) -lt 30 ] && return 0
    [ $((SECONDS - t0)) -ge "$QUIET_WAIT" ] && { echo "   machine not idle after ${QUIET_WAIT}s: running anyway" >&2; return 0; }
    sleep 5
  done
}
: > "$OUT/runs.tsv"; : > "$OUT/commands.txt"
run() {  # code variant np tag command...
  local code=$1 variant=$2 np=$3 tag=$4; shift 4
  echo "== $tag" >&2
  echo "$*" >> "$OUT/commands.txt"
  wait_quiet
  local b0 b1; b0=$(busy_jiffies)
  /usr/bin/time -v -o "$OUT/$tag.time" "$@" > "$OUT/$tag.log" 2>&1 || echo "   FAILED (see $OUT/$tag.log)" >&2
  b1=$(busy_jiffies)
  echo "machine_busy_cpu_s: $(( (b1 - b0) / $(getconf CLK_TCK) ))" >> "$OUT/$tag.time"
  printf "%s\t%s\t%s\t%s\t%s\t%s\n" "$code" "$variant" "$np" "$STEPS" "$OUT/$tag.log" "$OUT/$tag.time" >> "$OUT/runs.tsv"
}
peer() {  # code np rep
  local code=$1 np=$2 rep=$3 mpi=()
  [ "$np" -gt 1 ] && mpi=(mpirun -np "$np")  # one rank: the binary itself (a bare mpirun -np 1 pins to core 0)
  if [ "$code" = liggghts ]; then
    run liggghts "hertz+sjkr+$ROLL" "$np" "liggghts_np${np}_r$rep" "${mpi[@]}" liggghts -in $HERE/in.liggghts.blade \
      -var dir "$OUT/start" -var steps "$STEPS" -var roll "$ROLL" -var thermo "$STEPS" \
      -var dump "$OUT/liggghts_np${np}_r$rep.dump" -log none
  else
    run lammps "dmt+mindlin+sds" "$np" "lammps_np${np}_r$rep" "${mpi[@]}" lmp -in $HERE/in.lammps.blade \
      -var dir "$OUT/start" -var steps "$STEPS" -var thermo "$STEPS" -var dump "$OUT/lammps_np${np}_r$rep.dump" -log none
  fi
}
ours() {  # np rep freeze
  run spreadsim "freeze $3" "$1" "spreadsim_t$1_f$3_r$2" "$BENCH" scenes/blade.toml --checkpoint "$CK" \
    --steps "$STEPS" --threads "$1" --freeze "$3"
}
for rep in $(seq 1 "$REPEATS"); do
  for np in $NPS; do
    order=$CODES; [ $((rep % 2)) = 0 ] && order=$(echo "$CODES" | tr ' ' '\n' | tac | tr '\n' ' ')
    for c in $order; do
      if [ "$c" = spreadsim ]; then ours "$np" "$rep" off; [ "$FREEZE_ON" = 1 ] && ours "$np" "$rep" on
      else peer "$c" "$np" "$rep"; fi
    done
  done
done
/usr/bin/python3 $HERE/table.py "$OUT" | tee "$OUT/table.md"
