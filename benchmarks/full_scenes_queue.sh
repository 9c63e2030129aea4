#!/usr/bin/env bash
# Runs the study's full-scale scenes one after another, one thread each, resumably (issue 11's runs):
#   bash benchmarks/full_scenes_queue.sh [LIST] [OUT] [BIN]
# LIST (default benchmarks/results/full_scenes/queue.txt): lines "SCENE MAX_TIME_S [SEED]" or "SCENE full [SEED]";
# a MAX_TIME stops the run there (`stages.max_time`: the partial runs that show a tool working the pile for 2 mm);
# a SEED other than the scene's own (`scene.seed`) runs as case SCENE_seedSEED.
# OUT (default /work/runs/q): OUT/SCENE per case, with its log and --status file beside it. BIN (default
# build/spreadsim). A case with OUT/SCENE/DONE is skipped; one with a checkpoint and INCOMPLETE is resumed.
# Stop it with SIGTERM to the running spreadsim: the case checkpoints, the queue stops; run it again to go on.
# A max_time stop exits 4 like a signal: the summary's stop_reason tells them apart.
set -uo pipefail
cd "$(dirname "$0")/.."
LIST=${1:-benchmarks/results/full_scenes/queue.txt}
OUT=${2:-/work/runs/q}
BIN=$(realpath "${3:-build/spreadsim}")
mkdir -p "$OUT"
while read -r scene tmax seed; do
  [[ -z "$scene" || "$scene" == \#* ]] && continue
  name=$scene
  seed_args=()
  if [ -n "${seed:-}" ]; then name=${scene}_seed$seed; seed_args=(--set "scene.seed=$seed"); fi
  out=$OUT/$name
  [ -f "$out/DONE" ] && continue
  if [ -f "$out/checkpoint.h5" ] && [ -f "$out/INCOMPLETE" ]; then
    "$BIN" run --resume "$out" --threads 1 --checkpoint-every wall:10m --status "$out.status" >>"$out.log" 2>&1
  else
    extra=()
    [ "$tmax" != full ] && extra=(--set "stages.max_time=$tmax s")
    "$BIN" run "scenes/$scene.toml" --overwrite --threads 1 "${seed_args[@]}" "${extra[@]}" --out "$out" --checkpoint-every wall:10m \
      --status "$out.status" >"$out.log" 2>&1
  fi
  rc=$?
  echo "$name rc=$rc $(date -u +%FT%H:%M)" >>"$OUT/queue.done"
  reason=$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['stop_reason'])" "$out/summary.json" 2>/dev/null)
  if [ "$rc" -eq 4 ] && [ "${reason#max_time reached}" = "$reason" ]; then exit 4; fi  # stopped: resume later
  touch "$out/DONE"
done <"$LIST"
