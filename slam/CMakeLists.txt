# The SLAM core. Only the vocabulary (core/) exists so far; frontend, map, walls, bim and backend
# join as their own sub-targets under bimslam::slam. slam/ never links sim, scenes or bench.
add_subdirectory(core)
