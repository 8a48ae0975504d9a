# Four of the paper's sequences, one of each kind (cs1, cs2-mid, office1-1, cs3-furn), x the three
# modes x noise seeds 1-3: 36 cells. The multi-seed part of paper.yaml that fits one session.
scenarios:
  - ../paper/cs1.yaml
  - ../paper/cs2-mid.yaml
  - ../paper/office1-1.yaml
  - ../paper/cs3-furn.yaml
modes: [orb, walls, bim]
seeds: [1, 2, 3]
set: {sensor.base: d435i-424, sensor.depth.rate_hz: 15}
