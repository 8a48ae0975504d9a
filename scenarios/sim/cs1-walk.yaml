# A short walk through the cs1 preset (early construction phase) with a D435i at 640x480.
preset: cs1
stage: cs-early
seed: 1
sensor: d435i-640
walk: {peak_speed: 0.45}
duration_s: 20
