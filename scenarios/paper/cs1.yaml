# cs1 of the ivS-Graphs paper (Table "Summary of evaluation sequences"): 16 visible walls,
# 5 spaces, 48 m2, 51 m walked in 377 s. Environment preset cs1, stage cs-early;
# run by the bim mode with the paper's parameters (Table "Key Parameters", the defaults).
# Simulated (`bimslam run --sequences`): 15 walls in view, 5 spaces, 41 m2.
# Walls in view: a face in the camera's field, within 4 m, for at least 2 s.
name: cs1
building: {preset: cs1}
stage: cs-early
seed: 1
trajectory:
  path_length_m: 51
  walk: {peak_turn_rate: 0.3}   # the turns of handheld recordings (bench/RESULTS.md, walk statistics)
  duration_s: 377
sensor:
  base: d435i-848
  depth: {rate_hz: 30}
prior: {omit: 0.0, seed: 1}
init_walls: [W07, W14]          # named as a person at the start would: the first two perpendicular walls in view
slam: {mode: bim}              # the paper's parameters are the bim options' defaults
runs: 1
