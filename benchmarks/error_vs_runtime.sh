#!/usr/bin/env bash
# Error against run time for the numerical knobs: time step (4 dt to dt/4 against dt/8), contact
# stiffness (x1, x3, x10 with the automatic dt), neighbour skin (run time only: results must not change), on the
# tiny roller and settle scenes. Runs `spreadsim sweep`; then tools/error_vs_runtime.py makes the table and PNG.
# usage: bash benchmarks/error_vs_runtime.sh [OUT] [THREADS]
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-/tmp/spreadsim-errors}; T=${2:-2}
S=./build/spreadsim
for scene in roller_tiny settle_tiny; do
  f=benchmarks/scenes/$scene.toml
  # above 1 the step exceeds physics.md's critical one (a forced choice: how far could one go, at what error);
  # a case that fails numerically is left out of sweep.csv and listed from its FAILED marker
  $S sweep $f --grid numerics.dt_safety=4,3,2,1.5,1,0.5,0.25,0.125 --set numerics.force_dt=true \
    --out "$OUT/$scene/dt" --threads "$T" -q || true
  $S sweep $f --grid material.ti64.stiffness=0.34,1.02,3.4 --out "$OUT/$scene/stiffness" --threads "$T" -q
  $S sweep $f --grid numerics.skin="4 um","8.1 um","16 um" --out "$OUT/$scene/skin" --threads "$T" -q
done
/usr/bin/python3 tools/error_vs_runtime.py "$OUT" -o benchmarks/error_vs_runtime.png --markdown benchmarks/error_vs_runtime.md
