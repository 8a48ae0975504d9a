# The executors' throughput (bench/RESULTS.md, "Sweeps"): the shortest paper sequence, office1-4
# (169 s, 2,535 depth frames at 15 Hz), orb and bim x two seeds: 4 cells of real length.
scenarios: [../paper/office1-4.yaml]
modes: [orb, bim]
seeds: [1, 2]
set: {sensor.base: d435i-424, sensor.depth.rate_hz: 15}
