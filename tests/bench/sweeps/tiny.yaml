# A 2 x 2 sweep small enough for the tests: the default scenario cut to a 4 s walk of 0.3 m at
# 6 depth frames/s, bim mode, two values of alpha x two seeds (about 3 s per cell).
scenarios: [../../../scenarios/default.yaml]
modes: [bim]
seeds: [1, 2]
set: {trajectory.duration_s: 4, trajectory.path_length_m: 0.3, sensor.depth.rate_hz: 6}
grid: {slam.bim.alpha: [0.5, 0.9]}
