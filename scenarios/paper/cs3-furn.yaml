# cs3-furn of the ivS-Graphs paper (Table "Summary of evaluation sequences"): 13 visible walls,
# 4 spaces, 95 m2, 30 m walked in 180 s. Environment preset cs3-furn, stage cs-furn;
# run by the bim mode with the paper's parameters (Table "Key Parameters", the defaults).
# Simulated (`bimslam run --sequences`): 9 walls in view, 4 spaces, 86 m2.
# Walls in view: a face in the camera's field, within 4 m, for at least 2 s.
name: cs3-furn
building: {preset: cs3-furn}
stage: cs-furn
seed: 1
trajectory:
  path_length_m: 30
  walk: {peak_turn_rate: 0.3}   # the turns of handheld recordings (bench/RESULTS.md, walk statistics)
  duration_s: 180
sensor:
  base: d435i-848
  depth: {rate_hz: 30}
prior: {omit: 0.0, seed: 1}
init_walls: [W06, W12]          # named as a person at the start would: the first two perpendicular walls in view
slam: {mode: bim}              # the paper's parameters are the bim options' defaults
runs: 1
