# A short walk through the cs1 preset (early construction phase) with a D435i at 640x480: the
# benchmark's scenario schema (scenarios/README.md), which `sim export`, `sim render` and `run`
# all read. For example:
#   bimslam sim export scenarios/sim/cs1-walk.yaml --out cs1-walk
#   bimslam sim render scenarios/sim/cs1-walk.yaml --at 5 --out sheet.png
name: cs1-walk
building: {preset: cs1}
stage: cs-early
seed: 1
trajectory:
  walk: {peak_speed: 0.45}
  duration_s: 20
sensor: {base: d435i-640}
