# cs2-mid of the ivS-Graphs paper (Table "Summary of evaluation sequences"): 17 visible walls,
# 5 spaces, 68 m2, 46 m walked in 215 s. Environment preset cs2-mid, stage cs-mid;
# the method's parameters are the paper's (Table "Key Parameters") once the bim mode exists.
name: cs2-mid
building: {preset: cs2-mid}
stage: cs-mid
seed: 1
trajectory:
  path_length_m: 46
  walk: {peak_turn_rate: 1.5}   # people turn a handheld camera briskly
  duration_s: 215
sensor:
  base: d435i-848
  depth: {rate_hz: 30}
prior: {omit: 0.0, seed: 1}
slam: {mode: opencv-odometry}
runs: 1
