# office1-3 of the ivS-Graphs paper (Table "Summary of evaluation sequences"): 12 visible walls,
# 4 spaces, 113 m2, 99 m walked in 524 s. Environment preset office1, stage finished;
# the method's parameters are the paper's (Table "Key Parameters") once the bim mode exists.
name: office1-3
building: {preset: office1}
stage: finished
seed: 1
trajectory:
  path_length_m: 99
  walk: {peak_turn_rate: 1.5}   # people turn a handheld camera briskly
  duration_s: 524
sensor:
  base: d435i-848
  depth: {rate_hz: 30}
prior: {omit: 0.0, seed: 1}
slam: {mode: opencv-odometry}
runs: 1
