# office1-4 of the ivS-Graphs paper (Table "Summary of evaluation sequences"): 6 visible walls,
# 2 spaces, 54 m2, 37 m walked in 169 s. Environment preset office1, stage finished;
# run by the bim mode with the paper's parameters (Table "Key Parameters", the defaults).
# Not reproduced yet: preset office1 has 13 walls, 4 spaces and 113 m2 for all its sequences, and
# the default walk (through every space) has 13 of its walls in view and visits all 4 spaces.
name: office1-4
building: {preset: office1}
stage: finished
seed: 1
trajectory:
  path_length_m: 37
  walk: {peak_turn_rate: 1.5}   # people turn a handheld camera briskly
  duration_s: 169
sensor:
  base: d435i-848
  depth: {rate_hz: 30}
prior: {omit: 0.0, seed: 1}
slam: {mode: bim}              # the paper's parameters are the bim options' defaults
runs: 1
