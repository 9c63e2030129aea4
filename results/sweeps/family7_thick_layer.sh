#!/usr/bin/env bash
# Study family 7 (study.md): the 200 um layer (105,000 particles) in the two best cases, seeds 1-3 (2 x 3 cases).
#   bash results/sweeps/family7_thick_layer.sh                 # here: every case in turn, resumable (a stop exits 4; run it again)
#   bash results/sweeps/family7_thick_layer.sh --slurm submit --time 8:00:00 --cpus 8 --max-running 40   # on a Slurm cluster
#   bash results/sweeps/family7_thick_layer.sh plot            # sweep.csv of each sweep (its complete cases) and the plots
#   bash results/sweeps/family7_thick_layer.sh check           # every case parses; each grid value passes `spreadsim check`
# Output under ${SWEEP_OUT:-out/sweeps}/; the binary is ${SPREADSIM:-build/spreadsim} (results/sweeps/common.sh).
source "$(dirname "$0")/common.sh"

sweep thick_rotation scenes/thick_layer.toml --grid scene.seed=1,2,3
sweep thick_oscillation scenes/thick_layer.toml --set 'tool.roller.motion.omega=0 rpm' \
  --set 'tool.roller.motion.oscillation={amplitude="1 deg", equivalent_rpm="500 rpm"}' \
  --grid scene.seed=1,2,3

plot thick_rotation --x scene.seed -o "$SWEEP_OUT/thick_rotation/phi_vs_seed.png"
plot thick_oscillation --x scene.seed -o "$SWEEP_OUT/thick_oscillation/phi_vs_seed.png"
exit "$STATUS"
