#!/usr/bin/env bash
# Study family 3 (study.md): angular oscillation at v = 25 mm/s, mu = 0.8: amplitude x equivalent maximal rotational velocity (3 x 7 = 21 cases; 0.955 Hz to 11.9 kHz).
#   bash results/sweeps/family3_oscillation.sh                 # here: every case in turn, resumable (a stop exits 4; run it again)
#   bash results/sweeps/family3_oscillation.sh --slurm submit --time 8:00:00 --cpus 8 --max-running 40   # on a Slurm cluster
#   bash results/sweeps/family3_oscillation.sh plot            # sweep.csv of each sweep (its complete cases) and the plots
#   bash results/sweeps/family3_oscillation.sh check           # every case parses; each grid value passes `spreadsim check`
# Output under ${SWEEP_OUT:-out/sweeps}/; the binary is ${SPREADSIM:-build/spreadsim} (results/sweeps/common.sh).
source "$(dirname "$0")/common.sh"

sweep oscillation scenes/roller_oscillation.toml \
  --grid 'tool.roller.motion.oscillation.amplitude=0.08 deg,1 deg,10 deg' \
  --grid 'tool.roller.motion.oscillation.equivalent_rpm=10 rpm,50 rpm,100 rpm,250 rpm,500 rpm,750 rpm,1000 rpm'

plot oscillation --x tool.roller.motion.oscillation.equivalent_rpm --curve tool.roller.motion.oscillation.amplitude \
  -o "$SWEEP_OUT/oscillation/phi_vs_equivalent_rpm.png"
exit "$STATUS"
