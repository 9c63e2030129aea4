#!/usr/bin/env bash
# Study family 1 (study.md): blade vs roller vs cohesion at v = 50 mm/s; gamma / gamma0 from 0.25 to 16 (blade) and to 32 (roller; without rotation and at -500 rpm), gamma0 = 0.08 mJ/m^2. 7 + 16 cases.
#   bash results/sweeps/family1_cohesion.sh                 # here: every case in turn, resumable (a stop exits 4; run it again)
#   bash results/sweeps/family1_cohesion.sh --slurm submit --time 8:00:00 --cpus 8 --max-running 40   # on a Slurm cluster
#   bash results/sweeps/family1_cohesion.sh plot            # sweep.csv of each sweep (its complete cases) and the plots
#   bash results/sweeps/family1_cohesion.sh check           # every case parses; each grid value passes `spreadsim check`
# Output under ${SWEEP_OUT:-out/sweeps}/; the binary is ${SPREADSIM:-build/spreadsim} (results/sweeps/common.sh).
source "$(dirname "$0")/common.sh"

sweep blade scenes/blade.toml \
  --grid 'material.ti64.surface_energy=0.02 mJ/m^2,0.04 mJ/m^2,0.08 mJ/m^2,0.16 mJ/m^2,0.32 mJ/m^2,0.64 mJ/m^2,1.28 mJ/m^2'
sweep roller scenes/roller_cohesion.toml \
  --grid 'tool.roller.motion.omega=0 rpm,-500 rpm' \
  --grid 'material.ti64.surface_energy=0.02 mJ/m^2,0.04 mJ/m^2,0.08 mJ/m^2,0.16 mJ/m^2,0.32 mJ/m^2,0.64 mJ/m^2,1.28 mJ/m^2,2.56 mJ/m^2'

plot blade --x material.ti64.surface_energy --logx -o "$SWEEP_OUT/blade/phi_vs_gamma.png"
plot roller --x material.ti64.surface_energy --curve tool.roller.motion.omega --logx \
  -o "$SWEEP_OUT/roller/phi_vs_gamma.png"
exit "$STATUS"
