# The matching gates' sensitivity: the plane-distance gate tau_p x the score weight alpha of the
# bim mode (the paper's Table "Key Parameters": tau_p = 0.77, alpha = 0.70) on four sequences,
# three sensor-noise seeds, at the 424x240, 15 Hz depth setting: 5 x 3 x 4 x 3 = 180 cells.
# `bimslam report` draws the heat maps of the ATE change and the strict matching precision over
# alpha x tau_p. How to run it, and how long it takes: README.md, "Sweeps".
scenarios:
  - ../paper/cs1.yaml
  - ../paper/cs2-mid.yaml
  - ../paper/office1-1.yaml
  - ../paper/cs3-furn.yaml
modes: [bim]
seeds: [1, 2, 3]
set: {sensor.base: d435i-424, sensor.depth.rate_hz: 15}
grid:
  slam.bim.alpha: [0.5, 0.6, 0.7, 0.8, 0.9]
  slam.bim.tau_p: [0.4, 0.77, 1.2]
