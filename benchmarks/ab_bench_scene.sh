#!/usr/bin/env bash
# Two bench_scene binaries, alternated on one checkpoint: the way to compare builds on a noisy shared machine
# (run-to-run drift of +-20 % over minutes is common here; alternation puts both builds in the same drift).
# usage: bash benchmarks/ab_bench_scene.sh BASE_BENCH NEW_BENCH SCENE CHECKPOINT [STEPS] [THREADS] [REPS]
#   e.g. bash benchmarks/ab_bench_scene.sh /tmp/base/build/bench_scene build/bench_scene \
#          scenes/roller_counter_rotation.toml /tmp/spreadsim-headline/roller_counter_rotation_spread2000.h5 400 1 3
# PAUSE_PID=pid: SIGSTOP that process (a background run) while measuring, SIGCONT after.
# BASE_CHECKPOINT=CK3: the base starts from this file instead (a build that reads only format 3, such as
#   02d2495: `python3 benchmarks/checkpoint_as_v3.py CK CK3`); the two must print the same state hash.
# Prints, per run, the wall time and the main kernels' seconds; compare kernels by their ratio to one that did
# not change (the noise cancels in it).
set -euo pipefail
BASE=${1:?base bench_scene}; NEW=${2:?new bench_scene}; SCENE=${3:?scene}; CK=${4:?checkpoint}
STEPS=${5:-400}; THREADS=${6:-1}; REPS=${7:-3}
if [ -n "${PAUSE_PID:-}" ]; then
  kill -STOP "$PAUSE_PID"
  trap 'kill -CONT "$PAUSE_PID"' EXIT
fi
BASE_CK=${BASE_CHECKPOINT:-$CK}
for _ in $(seq "$REPS"); do
  for b in "$BASE" "$NEW"; do
    start=$CK
    [ "$b" = "$BASE" ] && start=$BASE_CK
    printf '%s: ' "$b"
    "$b" "$SCENE" --checkpoint "$start" --steps "$STEPS" --threads "$THREADS" 2>&1 |
      awk '/^wall |^contacts.pairs |^contacts.walls_gather_kick |^pairs.search |^integrate.kick_drift /{printf "%s %s  ", $1, $2}
           /^state hash /{printf "hash %s  ", $3}'
    echo
  done
done
