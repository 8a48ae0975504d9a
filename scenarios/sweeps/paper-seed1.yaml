# The eleven paper sequences x the three modes, noise seed 1 only: 33 cells, about 2.2 h on this
# 2-core machine. With paper-named.yaml (the four named sequences over seeds 1-3) it is the part
# of paper.yaml that fits one working session; paper.yaml is the whole suite.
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
seeds: [1]
set: {sensor.base: d435i-424, sensor.depth.rate_hz: 15}
