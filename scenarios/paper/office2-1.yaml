# office2-1 of the ivS-Graphs paper (Table "Summary of evaluation sequences"): 10 visible walls,
# 3 spaces, 168 m2, 68 m walked in 268 s. Environment preset office2, stage finished;
# run by the bim mode with the paper's parameters (Table "Key Parameters", the defaults).
# Simulated (`bimslam run --sequences`): 11 walls in view, 3 spaces, 119 m2.
# One office2 layout stands for all four of its sequences; the walk through 3 of its spaces
# comes closest to the table (walls in view: a face in the camera's field, within 4 m, for 2 s).
name: office2-1
building: {preset: office2}
stage: finished
seed: 1
trajectory:
  spaces: [corridor, room 1, room 3]   # the spaces this sequence walks through
  path_length_m: 68
  walk: {peak_turn_rate: 0.3}   # the turns of handheld recordings (bench/RESULTS.md, walk statistics)
  duration_s: 268
sensor:
  base: d435i-848
  depth: {rate_hz: 30}
prior: {omit: 0.0, seed: 1}
init_walls: [W05, W06]          # named as a person at the start would: the first two perpendicular walls in view
slam: {mode: bim}              # the paper's parameters are the bim options' defaults
runs: 1
