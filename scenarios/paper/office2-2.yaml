# office2-2 of the ivS-Graphs paper (Table "Summary of evaluation sequences"): 10 visible walls,
# 3 spaces, 168 m2, 73 m walked in 370 s. Environment preset office2, stage finished;
# run by the bim mode with the paper's parameters (Table "Key Parameters", the defaults).
# Not reproduced yet: preset office2 has 12 walls, 4 spaces and 168 m2 for all its sequences, and
# the default walk (through every space) has 12 of its walls in view and visits all 4 spaces.
name: office2-2
building: {preset: office2}
stage: finished
seed: 1
trajectory:
  path_length_m: 73
  walk: {peak_turn_rate: 1.5}   # people turn a handheld camera briskly
  duration_s: 370
sensor:
  base: d435i-848
  depth: {rate_hz: 30}
prior: {omit: 0.0, seed: 1}
slam: {mode: bim}              # the paper's parameters are the bim options' defaults
runs: 1
