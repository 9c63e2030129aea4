#!/usr/bin/env bash
# Study family 2 (study.md): counter-rotation, v x roller friction mu x omega at gamma = 8 gamma0 (4 x 6 x 7 = 168 cases).
#   bash results/sweeps/family2_counter_rotation.sh                 # here: every case in turn, resumable (a stop exits 4; run it again)
#   bash results/sweeps/family2_counter_rotation.sh --slurm submit --time 8:00:00 --cpus 8 --max-running 40   # on a Slurm cluster
#   bash results/sweeps/family2_counter_rotation.sh plot            # sweep.csv of each sweep (its complete cases) and the plots
#   bash results/sweeps/family2_counter_rotation.sh check           # every case parses; each grid value passes `spreadsim check`
# Output under ${SWEEP_OUT:-out/sweeps}/; the binary is ${SPREADSIM:-build/spreadsim} (results/sweeps/common.sh).
source "$(dirname "$0")/common.sh"

sweep counter_rotation scenes/roller_counter_rotation.toml \
  --grid 'stages.spread_velocity=5 mm/s,10 mm/s,25 mm/s,50 mm/s' \
  --grid 'tool.roller.surface.friction=0,0.2,0.4,0.6,0.8,1.0' \
  --grid 'tool.roller.motion.omega=0 rpm,-25 rpm,-50 rpm,-100 rpm,-250 rpm,-500 rpm,-1000 rpm'

for v in 5 10 25 50; do
  plot counter_rotation --x tool.roller.motion.omega --curve tool.roller.surface.friction \
    --where "stages.spread_velocity=$v mm/s" -o "$SWEEP_OUT/counter_rotation/phi_vs_omega_v${v}mm_s.png"
done
plot counter_rotation --x stages.spread_velocity --curve tool.roller.motion.omega \
  --where tool.roller.surface.friction=0.8 -o "$SWEEP_OUT/counter_rotation/phi_vs_v_mu0.8.png"
exit "$STATUS"
