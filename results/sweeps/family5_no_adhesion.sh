#!/usr/bin/env bash
# Study family 5 (study.md): the roller without adhesion (roller surface energy 0), the best counter-rotation case (-500 rpm) and the best oscillation case (A = 1 deg at 500 rpm equivalent), v = 25 mm/s, mu = 0.8; seeds 1-3 for the seed-to-seed spread (2 x 3 cases).
#   bash results/sweeps/family5_no_adhesion.sh                 # here: every case in turn, resumable (a stop exits 4; run it again)
#   bash results/sweeps/family5_no_adhesion.sh --slurm submit --time 8:00:00 --cpus 8 --max-running 40   # on a Slurm cluster
#   bash results/sweeps/family5_no_adhesion.sh plot            # sweep.csv of each sweep (its complete cases) and the plots
#   bash results/sweeps/family5_no_adhesion.sh check           # every case parses; each grid value passes `spreadsim check`
# Output under ${SWEEP_OUT:-out/sweeps}/; the binary is ${SPREADSIM:-build/spreadsim} (results/sweeps/common.sh).
source "$(dirname "$0")/common.sh"

sweep no_adhesion_rotation scenes/roller_no_adhesion.toml --grid scene.seed=1,2,3
sweep no_adhesion_oscillation scenes/roller_oscillation.toml --set tool.roller.surface.surface_energy=0 \
  --grid scene.seed=1,2,3

plot no_adhesion_rotation --x scene.seed -o "$SWEEP_OUT/no_adhesion_rotation/phi_vs_seed.png"
plot no_adhesion_oscillation --x scene.seed -o "$SWEEP_OUT/no_adhesion_oscillation/phi_vs_seed.png"
exit "$STATUS"
