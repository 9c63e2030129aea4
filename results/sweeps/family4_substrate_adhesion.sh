#!/usr/bin/env bash
# Study family 4 (study.md): substrate surface energy 0.1 gamma = 0.064 mJ/m^2; family 2 at v = 25 mm/s (6 x 7 = 42 cases) and family 3 (21 cases) again.
#   bash results/sweeps/family4_substrate_adhesion.sh                 # here: every case in turn, resumable (a stop exits 4; run it again)
#   bash results/sweeps/family4_substrate_adhesion.sh --slurm submit --time 8:00:00 --cpus 8 --max-running 40   # on a Slurm cluster
#   bash results/sweeps/family4_substrate_adhesion.sh plot            # sweep.csv of each sweep (its complete cases) and the plots
#   bash results/sweeps/family4_substrate_adhesion.sh check           # every case parses; each grid value passes `spreadsim check`
# Output under ${SWEEP_OUT:-out/sweeps}/; the binary is ${SPREADSIM:-build/spreadsim} (results/sweeps/common.sh).
source "$(dirname "$0")/common.sh"

sweep substrate_rotation scenes/reduced_substrate_adhesion.toml \
  --grid 'tool.roller.surface.friction=0,0.2,0.4,0.6,0.8,1.0' \
  --grid 'tool.roller.motion.omega=0 rpm,-25 rpm,-50 rpm,-100 rpm,-250 rpm,-500 rpm,-1000 rpm'
sweep substrate_oscillation scenes/roller_oscillation.toml \
  --set 'geometry.substrate.surface_energy=0.064 mJ/m^2' \
  --grid 'tool.roller.motion.oscillation.amplitude=0.08 deg,1 deg,10 deg' \
  --grid 'tool.roller.motion.oscillation.equivalent_rpm=10 rpm,50 rpm,100 rpm,250 rpm,500 rpm,750 rpm,1000 rpm'

plot substrate_rotation --x tool.roller.motion.omega --curve tool.roller.surface.friction \
  -o "$SWEEP_OUT/substrate_rotation/phi_vs_omega.png"
plot substrate_oscillation --x tool.roller.motion.oscillation.equivalent_rpm \
  --curve tool.roller.motion.oscillation.amplitude -o "$SWEEP_OUT/substrate_oscillation/phi_vs_equivalent_rpm.png"
exit "$STATUS"
