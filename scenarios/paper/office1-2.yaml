# office1-2 of the ivS-Graphs paper (Table "Summary of evaluation sequences"): 12 visible walls,
# 3 spaces, 109 m2, 48 m walked in 265 s. Environment preset office1, stage finished;
# run by the bim mode with the paper's parameters (Table "Key Parameters", the defaults).
# Simulated (`bimslam run --sequences`): 12 walls in view, 3 spaces, 76 m2.
# One office1 layout stands for all four of its sequences; the walk through 3 of its spaces
# comes closest to the table.
name: office1-2
building: {preset: office1}
stage: finished
seed: 1
trajectory:
  spaces: [corridor, room 1, room 3]   # the spaces this sequence walks through
  path_length_m: 48
  walk: {peak_turn_rate: 0.3}   # the turns of handheld recordings (bench/RESULTS.md, walk statistics)
  duration_s: 265
sensor:
  base: d435i-848
  depth: {rate_hz: 30}
prior: {omit: 0.0, seed: 1}
init_walls: [W06, W07]          # named as a person at the start would: the first two perpendicular walls in view
slam: {mode: bim}              # the paper's parameters are the bim options' defaults
runs: 1
