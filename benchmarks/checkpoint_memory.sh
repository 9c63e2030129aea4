#!/usr/bin/env bash
# Peak memory of a 105,000-particle run across a resume and a checkpoint's write (<= 150 MB).
#
#   bash benchmarks/checkpoint_memory.sh [BIN [CHECKPOINT]]
#
# BIN: the spreadsim binary (default build/spreadsim). CHECKPOINT: a checkpoint.h5 of scenes/thick_layer.toml;
# without one it is made first (the 105k reservoir settling, step 36,000, t = 0.045 s: about 25 minutes on one
# thread) and kept as /tmp/spreadsim_ckmem/settle.h5 for the next call. A copy is then resumed on one thread for
# 90 s of wall time with a checkpoint written at 40 s, its VmRSS and VmHWM sampled every 0.2 s; printed: the
# peak of the load (VmHWM over the first 8 s), the resident set between checkpoints (median VmRSS), the largest
# resident set after the load (the checkpoint's write, the final result's), and the overall peak (kB, as
# /proc and `time -v` count them: 1 kB = 1024 B).
set -euo pipefail
cd "$(dirname "$0")/.."
bin=$(realpath "${1:-build/spreadsim}")
work=/tmp/spreadsim_ckmem
mkdir -p "$work"
ck=${2:-$work/settle.h5}
if [[ ! -f $ck ]]; then
  echo "making the 105k settle checkpoint ($ck): about 25 minutes on one thread" >&2
  rm -rf "$work/make"
  "$bin" run scenes/thick_layer.toml --threads 1 --set 'stages.max_time=0.045 s' \
    --checkpoint-every steps:36000 --out "$work/make" -q || [[ $? == 4 ]]  # 4: stopped by max_time
  cp "$work/make/checkpoint.h5" "$ck"
fi
run=$work/resume
rm -rf "$run" && mkdir -p "$run" && cp "$ck" "$run/checkpoint.h5"
"$bin" run --resume "$run" --threads 1 --walltime 0:01:30 --checkpoint-every wall:40s -q >"$run.log" 2>&1 &
pid=$!
t0=$(date +%s.%N)
: >"$run.rss"
while kill -0 "$pid" 2>/dev/null; do
  now=$(date +%s.%N)
  mem=$(awk '/^VmHWM|^VmRSS/{print $2}' "/proc/$pid/status" 2>/dev/null | tr '\n' ' ') || true
  [[ -n $mem ]] && echo "$(awk -v a="$now" -v b="$t0" 'BEGIN{printf "%.1f", a - b}') $mem" >>"$run.rss"
  sleep 0.2
done
wait "$pid" || true  # 4: stopped by the wall-time limit, as asked
median=$(awk '{print $3}' "$run.rss" | sort -n | awk '{v[NR] = $1} END {print v[int((NR + 1) / 2)]}')
awk -v median="$median" '$1 < 8 { load = $2 } $1 >= 8 && $3 > after { after = $3 } { peak = $2 }
     END {
       printf "load peak (VmHWM, first 8 s)      %8d kB\n", load
       printf "between checkpoints (median RSS)  %8d kB\n", median
       printf "largest RSS after the load        %8d kB\n", after
       printf "overall peak (VmHWM)              %8d kB\n", peak
     }' "$run.rss"
grep -E "particle-steps/s" "$run.log" || true
