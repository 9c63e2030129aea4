#!/usr/bin/env bash
# Study family 6 (study.md): the flexible (rubber-coated) roller in the two best cases, seeds 1-3 (2 x 3 cases). The rubber-following check (a surface point against the core angle for E, E/10, E/100, E/1000) is tests/validation/test_fem_following.cpp (ctest -L validation).
#   bash results/sweeps/family6_flexible.sh                 # here: every case in turn, resumable (a stop exits 4; run it again)
#   bash results/sweeps/family6_flexible.sh --slurm submit --time 8:00:00 --cpus 8 --max-running 40   # on a Slurm cluster
#   bash results/sweeps/family6_flexible.sh plot            # sweep.csv of each sweep (its complete cases) and the plots
#   bash results/sweeps/family6_flexible.sh check           # every case parses; each grid value passes `spreadsim check`
# Output under ${SWEEP_OUT:-out/sweeps}/; the binary is ${SPREADSIM:-build/spreadsim} (results/sweeps/common.sh).
source "$(dirname "$0")/common.sh"

sweep flexible_rotation scenes/flexible_roller.toml --grid scene.seed=1,2,3
sweep flexible_oscillation scenes/flexible_roller.toml --set 'tool.flexroller.motion.omega=0 rpm' \
  --set 'tool.flexroller.motion.oscillation={amplitude="1 deg", equivalent_rpm="500 rpm"}' \
  --grid scene.seed=1,2,3

plot flexible_rotation --x scene.seed -o "$SWEEP_OUT/flexible_rotation/phi_vs_seed.png"
plot flexible_oscillation --x scene.seed -o "$SWEEP_OUT/flexible_oscillation/phi_vs_seed.png"
exit "$STATUS"
