#!/usr/bin/env bash
# What each knob of a list does to the layer, paired by seed against the scene as it is: for every seed the base
# run and one run per knob, one at a time with THREADS threads, then a table per knob of the paired change of phi
# mean and std (the default bin-height reading), of H, of the powder laid per area, of the other readings' phi,
# with the standard error of the mean paired change over the seeds, and the cost (particle-steps and wall time
# against the base). Runs already complete in OUT are kept, so an interrupted screen goes on where it stopped.
# usage: bash benchmarks/knob_screen.sh SCENE "SEEDS" THREADS OUT KNOBS_FILE [-- --set K=V ...]
#   e.g. bash benchmarks/knob_screen.sh scenes/roller_small.toml "1 2 3" 2 /tmp/screen benchmarks/knobs_fidelity.txt
# KNOBS_FILE: lines NAME<TAB>KEY=VALUE[;KEY=VALUE...] ('#' starts a comment). The settings after -- apply to all runs.
# TABLE_ONLY=1: no runs, the table of what OUT holds (while a screen is still running).
set -euo pipefail
cd "$(dirname "$0")/.."
SCENE=${1:?scene file}; SEEDS=${2:?seeds}; THREADS=${3:?threads}; OUT=${4:?output folder}; KNOBS=${5:?knobs file}
shift 5
[ "${1:-}" = "--" ] && shift
COMMON=("$@")
BIN=${BIN:-./build/spreadsim}
mkdir -p "$OUT"
[ -n "${TABLE_ONLY:-}" ] || cp "$KNOBS" "$OUT/knobs.txt"
run_case() {  # DIR then --set arguments
  local dir=$1
  shift
  [ -f "$dir/COMPLETE" ] && return 0
  rm -rf "$dir"
  "$BIN" run "$SCENE" --threads "$THREADS" --out "$dir" "${COMMON[@]}" "$@" -q || echo "run $dir: exit $?" >&2
}
for seed in $SEEDS; do
  [ -n "${TABLE_ONLY:-}" ] && break
  run_case "$OUT/seed${seed}_base" --set "scene.seed=$seed"
  while IFS=$'\t' read -r name sets; do
    [[ -z "$name" || "$name" == \#* ]] && continue
    args=()
    IFS=';' read -ra kvs <<<"$sets"
    for kv in "${kvs[@]}"; do args+=(--set "$kv"); done
    run_case "$OUT/seed${seed}_$name" --set "scene.seed=$seed" "${args[@]}"
  done <"$KNOBS"
done
python3 - "$OUT" "$SCENE" $SEEDS <<'EOF'
import json, math, os, sys
out, scene, seeds = sys.argv[1], sys.argv[2], sys.argv[3:]
knobs = []
for line in open(f"{out}/knobs.txt"):
    if line.strip() and not line.startswith("#"):
        name, sets = line.rstrip("\n").split("\t", 1)
        knobs.append((name, sets))
def load(seed, name):
    p = f"{out}/seed{seed}_{name}/summary.json"
    if not os.path.exists(f"{out}/seed{seed}_{name}/COMPLETE"):
        return None
    return json.load(open(p))
def mean_se(d):
    if not d:
        return float("nan"), float("nan")
    m = sum(d) / len(d)
    if len(d) < 2:
        return m, float("nan")
    var = sum((x - m) ** 2 for x in d) / (len(d) - 1)
    return m, math.sqrt(var / len(d))
def fmt(m, se, scale=1.0, digits=4):
    if math.isnan(m):
        return "-"
    s = f"{m * scale:+.{digits}f}"
    return s + (f" +- {se * scale:.{digits}f}" if not math.isnan(se) else "")
print(f"scene: {scene}; seeds {' '.join(seeds)}; paired change against the base (mean +- standard error over seeds)\n")
bases = {s: load(s, "base") for s in seeds}
print("| base seed | phi mean | phi std | H [um] | powder laid [um] | phi surface_mean | phi subbin_max | phi centre_max |")
print("|---:|---:|---:|---:|---:|---:|---:|---:|")
for s, b in bases.items():
    if b:
        print(f"| {s} | {b['packing_fraction_mean']:.4f} | {b['packing_fraction_std']:.4f} | {b['mean_layer_height_m']*1e6:.1f} "
              f"| {b['powder_laid_per_area_m']*1e6:.2f} | {b['packing_fraction_mean_surface_mean']:.4f} "
              f"| {b['packing_fraction_mean_subbin_max']:.4f} | {b['packing_fraction_mean_centre_max']:.4f} |")
print()
print("| knob | settings | seeds | d phi mean | d phi std | d H [um] | d powder laid [um] | d phi surface_mean | particle-steps ratio | wall ratio |")
print("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|")
for name, sets in knobs:
    rows = [(bases[s], load(s, name)) for s in seeds if bases[s] and load(s, name)]
    if not rows:
        print(f"| {name} | `{sets}` | 0 | not run | | | | | | |")
        continue
    d = lambda k: mean_se([v[k] - b[k] for b, v in rows])
    ps = sum(v["particle_steps"] for _, v in rows) / sum(b["particle_steps"] for b, _ in rows)
    wall = sum(v["wall_time_s"] for _, v in rows) / sum(b["wall_time_s"] for b, _ in rows)
    print(f"| {name} | `{sets}` | {len(rows)} | {fmt(*d('packing_fraction_mean'))} | {fmt(*d('packing_fraction_std'))} "
          f"| {fmt(*d('mean_layer_height_m'), 1e6, 1)} | {fmt(*d('powder_laid_per_area_m'), 1e6, 2)} "
          f"| {fmt(*d('packing_fraction_mean_surface_mean'))} | {ps:.2f} | {wall:.2f} |")
EOF
