# office1-3 of the ivS-Graphs paper (Table "Summary of evaluation sequences"): 12 visible walls,
# 4 spaces, 113 m2, 99 m walked in 524 s. Environment preset office1, stage finished;
# run by the bim mode with the paper's parameters (Table "Key Parameters", the defaults).
# Simulated (`bimslam run --sequences`): 13 walls in view, 4 spaces, 105 m2.
# One office1 layout stands for all four of its sequences; the walk through all of its spaces
# comes closest to the table (walls in view: a face in the camera's field, within 4 m, for 2 s).
name: office1-3
building: {preset: office1}
stage: finished
seed: 1
trajectory:
  path_length_m: 99
  walk: {peak_turn_rate: 0.3}   # the turns of handheld recordings (bench/RESULTS.md, walk statistics)
  duration_s: 524
sensor:
  base: d435i-848
  depth: {rate_hz: 30}
prior: {omit: 0.0, seed: 1}
init_walls: [W06, W07]          # named as a person at the start would: the first two perpendicular walls in view
slam: {mode: bim}              # the paper's parameters are the bim options' defaults
runs: 1
