#!/usr/bin/env bash
# Study family 8 (study.md): roller diameter, 5 and 20 mm (20 mm with 105,000 particles and thick_layer.toml's reservoir) at -500 rpm and oscillating (A = 1 deg at 500 rpm equivalent), and the 10 mm roller at -250 and -1000 rpm (the 5 and 20 mm rollers' surface speeds at -500 rpm); v = 25 mm/s, mu = 0.8 (2 + 2 + 2 cases, seed 1: add seeds with --grid scene.seed=1,2,3 where an effect is within twice the
# seed spread).
#   bash results/sweeps/family8_diameter.sh                 # here: every case in turn, resumable (a stop exits 4; run it again)
#   bash results/sweeps/family8_diameter.sh --slurm submit --time 8:00:00 --cpus 8 --max-running 40   # on a Slurm cluster
#   bash results/sweeps/family8_diameter.sh plot            # sweep.csv of each sweep (its complete cases) and the plots
#   bash results/sweeps/family8_diameter.sh check           # every case parses; each grid value passes `spreadsim check`
# Output under ${SWEEP_OUT:-out/sweeps}/; the binary is ${SPREADSIM:-build/spreadsim} (results/sweeps/common.sh).
source "$(dirname "$0")/common.sh"

D20=(--set 'tool.roller.diameter=20 mm' --set powder.count=105000 --set 'geometry.reservoir_length=2 mm'
  --set 'geometry.reservoir_depth=2.5 mm')
OSC=(--set 'tool.roller.motion.omega=0 rpm'
  --set 'tool.roller.motion.oscillation={amplitude="1 deg", equivalent_rpm="500 rpm"}')
sweep diameter_5mm scenes/roller_diameter.toml --grid scene.seed=1
sweep diameter_5mm_oscillation scenes/roller_diameter.toml "${OSC[@]}" --grid scene.seed=1
sweep diameter_20mm scenes/roller_diameter.toml "${D20[@]}" --grid scene.seed=1
sweep diameter_20mm_oscillation scenes/roller_diameter.toml "${D20[@]}" "${OSC[@]}" --grid scene.seed=1
sweep diameter_10mm_equal_speed scenes/roller_counter_rotation.toml --grid 'tool.roller.motion.omega=-250 rpm,-1000 rpm'

plot diameter_10mm_equal_speed --x tool.roller.motion.omega -o "$SWEEP_OUT/diameter_10mm_equal_speed/phi_vs_omega.png"
exit "$STATUS"
