# The default scenario: a short walk through an early-phase construction site (the cs1 preset),
# 60 s of sensor time from a D435i in its 424x240 mode at 15 Hz (the low-bandwidth setting
# handheld rigs use), run by the SLAM core's bim mode, aligned to the BIM by the two walls of
# the room the walk starts in (`--mode orb,walls,bim,opencv-odometry` compares the modes and a peer).
# README's first command runs it.
name: default
building: {preset: cs1}
stage: cs-early
seed: 1
trajectory:
  path_length_m: 9
  duration_s: 60
  walk: {peak_turn_rate: 1.2}
sensor: {base: d435i-424}
prior: {omit: 0.0, seed: 1}
init_walls: [W10, W14]
slam: {mode: bim}
runs: 1
