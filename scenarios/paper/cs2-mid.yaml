# cs2-mid of the ivS-Graphs paper (Table "Summary of evaluation sequences"): 17 visible walls,
# 5 spaces, 68 m2, 46 m walked in 215 s. Environment preset cs2-mid, stage cs-mid;
# run by the bim mode with the paper's parameters (Table "Key Parameters", the defaults).
# Simulated (`bimslam run --sequences`): 16 walls in view, 5 spaces, 60 m2.
# Walls in view: a face in the camera's field, within 4 m, for at least 2 s.
name: cs2-mid
building: {preset: cs2-mid}
stage: cs-mid
seed: 1
trajectory:
  path_length_m: 46
  walk: {peak_turn_rate: 0.4}   # the least that fits the paper's 46 m in 215 s (0.3 elsewhere, as handheld recordings turn)
  duration_s: 215
sensor:
  base: d435i-848
  depth: {rate_hz: 30}
prior: {omit: 0.0, seed: 1}
init_walls: [W08, W15]          # named as a person at the start would: the first two perpendicular walls in view
slam: {mode: bim}              # the paper's parameters are the bim options' defaults
runs: 1
