# The ivS-Graphs paper's suite: its eleven sequences (scenarios/paper) x the three modes of the
# SLAM core (orb ~ ORB-SLAM3, walls ~ vS-Graphs, bim ~ ivS-Graphs) x three sensor-noise seeds,
# at the 424x240, 15 Hz depth setting all our results use (as ci/suite runs them): 99 cells.
# `bimslam report` gives the paper's ATE table (Diff % of bim against walls), the map RMSE table
# and matching precision. How to run it, and how long it takes: README.md, "Sweeps".
scenarios:
  - ../paper/office1-1.yaml
  - ../paper/office1-2.yaml
  - ../paper/office1-3.yaml
  - ../paper/office1-4.yaml
  - ../paper/office2-1.yaml
  - ../paper/office2-2.yaml
  - ../paper/office2-3.yaml
  - ../paper/office2-4.yaml
  - ../paper/cs1.yaml
  - ../paper/cs2-mid.yaml
  - ../paper/cs3-furn.yaml
modes: [orb, walls, bim]
seeds: [1, 2, 3]
set: {sensor.base: d435i-424, sensor.depth.rate_hz: 15}
