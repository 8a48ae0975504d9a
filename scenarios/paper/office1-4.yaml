# office1-4 of the ivS-Graphs paper (Table "Summary of evaluation sequences"): 6 visible walls,
# 2 spaces, 54 m2, 37 m walked in 169 s. Environment preset office1, stage finished;
# run by the bim mode with the paper's parameters (Table "Key Parameters", the defaults).
# Simulated (`bimslam run --sequences`): 7 walls in view, 2 spaces, 51 m2.
# One office1 layout stands for all four of its sequences; the walk through 2 of its spaces
# comes closest to the table (walls in view: a face in the camera's field, within 4 m, for 2 s).
name: office1-4
building: {preset: office1}
stage: finished
seed: 1
trajectory:
  spaces: [corridor, room 1]   # the spaces this sequence walks through
  path_length_m: 37
  walk: {peak_turn_rate: 0.3}   # the turns of handheld recordings (bench/RESULTS.md, walk statistics)
  duration_s: 169
sensor:
  base: d435i-848
  depth: {rate_hz: 30}
prior: {omit: 0.0, seed: 1}
init_walls: [W06, W12]          # named as a person at the start would: the first two perpendicular walls in view
slam: {mode: bim}              # the paper's parameters are the bim options' defaults
runs: 1
