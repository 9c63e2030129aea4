#!/usr/bin/env bash
# The freeze's error and speed-up on a full scene (issue 12): each seed run end to end with numerics.freeze off and
# on, both at the same time with THREADS threads each (paired: same seed, same machine state; on 2 cores use 1
# thread), then a table of phi mean / std, H, the powder
# in the window, the ejected and on-tool counts, the sleepers at the end and the wall time, with the mean paired
# difference against the seed-to-seed spread.
# usage: bash benchmarks/freeze_error.sh SCENE "SEEDS" THREADS OUT [-- --set K=V ...]
#   e.g. bash benchmarks/freeze_error.sh scenes/roller_small.toml "1 2 3" 1 /tmp/freeze
#        bash benchmarks/freeze_error.sh scenes/roller_small.toml "1" 2 /tmp/freeze_m -- --set 'numerics.freeze_body_margin=1 mm'
# Runs already complete in OUT are kept (rerun after deleting them).
set -euo pipefail
cd "$(dirname "$0")/.."
SCENE=${1:?scene file}; SEEDS=${2:-1 2 3}; THREADS=${3:-2}; OUT=${4:-/tmp/spreadsim-freeze}
shift $(( $# < 4 ? $# : 4 ))
[ "${1:-}" = "--" ] && shift
SETS=("$@")
BIN=${BIN:-./build/spreadsim}
mkdir -p "$OUT"
for seed in $SEEDS; do
  pids=()
  for freeze in false true; do  # both at once: the same machine state for the pair's wall times
    dir="$OUT/seed${seed}_freeze_${freeze}"
    [ -f "$dir/COMPLETE" ] && continue
    rm -rf "$dir"
    "$BIN" run "$SCENE" --threads "$THREADS" --out "$dir" --set "scene.seed=$seed" \
      --set "numerics.freeze=$freeze" "${SETS[@]}" -q &
    pids+=($!)
  done
  for p in "${pids[@]}"; do wait "$p"; done
done
python3 - "$OUT" $SEEDS <<'EOF'
import json, statistics as st, sys
out, seeds = sys.argv[1], sys.argv[2:]
keys = ["packing_fraction_mean", "packing_fraction_std", "mean_layer_height_m", "particles_in_window",
        "ejected_particles", "excluded_on_tool", "asleep_final", "wall_time_s"]
print("| seed | freeze | phi mean | phi std | H [um] | in window | ejected | on tool | asleep at end | wall [s] |")
print("|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|")
rows = {}
for s in seeds:
    for f in ("false", "true"):
        d = json.load(open(f"{out}/seed{s}_freeze_{f}/summary.json"))
        rows[(s, f)] = d
        print(f"| {s} | {'on' if f == 'true' else 'off'} | {d['packing_fraction_mean']:.4f} | "
              f"{d['packing_fraction_std']:.4f} | {d['mean_layer_height_m'] * 1e6:.1f} | {d['particles_in_window']} | "
              f"{d['ejected_particles']} | {d['excluded_on_tool']} | {d['asleep_final']} | {d['wall_time_s']:.0f} |")
off = [rows[(s, "false")]["packing_fraction_mean"] for s in seeds]
diff = [rows[(s, "true")]["packing_fraction_mean"] - rows[(s, "false")]["packing_fraction_mean"] for s in seeds]
speed = [rows[(s, "false")]["wall_time_s"] / rows[(s, "true")]["wall_time_s"] for s in seeds]
spread = st.stdev(off) if len(off) > 1 else float("nan")
print(f"\nphi without the freeze: mean {st.mean(off):.4f}, seed-to-seed std {spread:.4f}")
print(f"paired change of phi mean (on - off): mean {st.mean(diff):+.4f}, per seed "
      + ", ".join(f"{d:+.4f}" for d in diff))
print("wall-time ratio off/on per seed: " + ", ".join(f"{r:.2f}" for r in speed))
EOF
