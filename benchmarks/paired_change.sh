#!/usr/bin/env bash
# What a change of scene keys does to the layer, against the seed-to-seed spread (the freeze, a step
# beyond the critical one): each seed run end to end as the scene is (base) and with VARIANT (K=V settings,
# space-separated), both at the same time with THREADS threads each (paired: same seed, same machine state; on 2
# cores use 1 thread); then a table of phi mean / std, H, the powder in the window, the ejected and on-tool counts,
# the sleepers at the end and the wall time, with the mean paired difference against the base's seed-to-seed spread.
# usage: bash benchmarks/paired_change.sh SCENE "SEEDS" THREADS OUT "VARIANT" [-- --set K=V ...]
#   e.g. bash benchmarks/paired_change.sh scenes/roller_small.toml "1 2 3" 1 /tmp/dt2 \
#          "numerics.dt_safety=2 numerics.force_dt=true"
# The settings after -- apply to both runs. Runs already complete in OUT are kept (rerun after deleting them).
set -euo pipefail
cd "$(dirname "$0")/.."
SCENE=${1:?scene file}; SEEDS=${2:?seeds}; THREADS=${3:?threads}; OUT=${4:?output folder}; VARIANT=${5:?K=V ...}
shift 5
[ "${1:-}" = "--" ] && shift
SETS=("$@")
VARIANT_SETS=()
for kv in $VARIANT; do VARIANT_SETS+=(--set "$kv"); done
BIN=${BIN:-./build/spreadsim}
mkdir -p "$OUT"
echo "$VARIANT" > "$OUT/VARIANT"
for seed in $SEEDS; do
  pids=()
  for run in base variant; do  # both at once: the same machine state for the pair's wall times
    dir="$OUT/seed${seed}_$run"
    [ -f "$dir/COMPLETE" ] && continue
    rm -rf "$dir"
    extra=()
    [ "$run" = variant ] && extra=("${VARIANT_SETS[@]}")
    "$BIN" run "$SCENE" --threads "$THREADS" --out "$dir" --set "scene.seed=$seed" "${SETS[@]}" "${extra[@]}" -q &
    pids+=($!)
  done
  for p in "${pids[@]}"; do wait "$p" || true; done  # a stopped run shows in the table, the others still count
done
python3 - "$OUT" $SEEDS <<'EOF'
import json, os, statistics as st, sys
out, seeds = sys.argv[1], sys.argv[2:]
print("variant: " + open(f"{out}/VARIANT").read().strip() + "\n")
print("| seed | run | phi mean | phi std | H [um] | in window | ejected | on tool | asleep at end | steps | wall [s] |")
print("|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
rows = {}
for s in seeds:
    for r in ("base", "variant"):
        path = f"{out}/seed{s}_{r}/summary.json"
        if not os.path.exists(path):
            print(f"| {s} | {r} | no summary: the run stopped before its result (see its folder) |||||||||")
            continue
        d = json.load(open(path))
        rows[(s, r)] = d
        tail = "" if d.get("complete") else f" (stopped: {d.get('stop_reason', '?')})"
        print(f"| {s} | {r}{tail} | {d['packing_fraction_mean']:.4f} | {d['packing_fraction_std']:.4f} | "
              f"{d['mean_layer_height_m'] * 1e6:.1f} | {d['particles_in_window']} | {d['ejected_particles']} | "
              f"{d['excluded_on_tool']} | {d['asleep_final']} | {d['steps']} | {d['wall_time_s']:.0f} |")
paired = [s for s in seeds if (s, "base") in rows and (s, "variant") in rows
          and rows[(s, "base")].get("complete") and rows[(s, "variant")].get("complete")]
base = [rows[(s, "base")]["packing_fraction_mean"] for s in seeds if (s, "base") in rows]
diff = [rows[(s, "variant")]["packing_fraction_mean"] - rows[(s, "base")]["packing_fraction_mean"] for s in paired]
speed = [rows[(s, "base")]["wall_time_s"] / rows[(s, "variant")]["wall_time_s"] for s in paired]
spread = st.stdev(base) if len(base) > 1 else float("nan")
print(f"\nphi of the base: mean {st.mean(base):.4f}, seed-to-seed std {spread:.4f}" if base else "\nno base run")
if diff:
    print(f"paired change of phi mean (variant - base): mean {st.mean(diff):+.4f}, per seed "
          + ", ".join(f"{d:+.4f}" for d in diff))
    print("wall-time ratio base/variant per seed: " + ", ".join(f"{r:.2f}" for r in speed))
EOF
