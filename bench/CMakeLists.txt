# Scoring: trajectories (ATE, RPE), wall matching, map accuracy and runtime; figures and outputs.
# overview.png is rendered off-screen with OSMesa (Debian libosmesa6-dev, ci/packages.txt).
find_package(PkgConfig REQUIRED)
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)

bimslam_add_library(bimslam_bench bimslam::bench
  INCLUDE_DIR ${CMAKE_CURRENT_SOURCE_DIR}/include
  SOURCES
    src/deviations.cc
    src/eval.cc
    src/external_peer.cc
    src/map_eval.cc
    src/metrics.cc
    src/overview.cc
    src/peers.cc
    src/plane_eval.cc
    src/plots.cc
    src/point_cloud_io.cc
    src/process.cc
    src/report.cc
    src/report_heatmap.cc
    src/runner.cc
    src/scenario.cc
    src/sequence.cc
    src/setup.cc
    src/slam_mode.cc
    src/summary.cc
    src/sweep.cc
    src/walk_stats.cc
    src/wall_eval.cc)
target_link_libraries(bimslam_bench PUBLIC bimslam::core bimslam::bim bimslam::scenes bimslam::sim bimslam::slam
  PRIVATE Open3D::Open3D PkgConfig::OSMESA opencv_core opencv_imgproc opencv_imgcodecs opencv_rgbd yaml-cpp nlohmann_json::nlohmann_json)
# The peers folder `--mode external:NAME` looks in when BIMSLAM_PEERS is not set.
target_compile_definitions(bimslam_bench PRIVATE BIMSLAM_VERSION="${PROJECT_VERSION}"
  BIMSLAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# The bimslam command-line tool. Evaluation, the scenario runner and the peers join here as
# bimslam::bench when they exist; bench/ is the one place allowed to see every module.
add_executable(bimslam
  cli/bim_commands.cc
  cli/eval_commands.cc
  cli/main.cc
  cli/replay_commands.cc
  cli/run_commands.cc
  cli/scene_commands.cc
  cli/sim_commands.cc
  cli/stats_commands.cc
  cli/sweep_commands.cc)
target_link_libraries(bimslam PRIVATE bimslam::bench bimslam::sim bimslam::scenes bimslam::bim bimslam::core
  CLI11::CLI11 nlohmann_json::nlohmann_json opencv_core opencv_imgproc opencv_imgcodecs)
target_compile_definitions(bimslam PRIVATE BIMSLAM_VERSION="${PROJECT_VERSION}")
bimslam_set_warnings(bimslam)

if(BIMSLAM_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_executable(bimslam_micro_benchmarks
    micro/bim_load_benchmark.cc
    micro/render_benchmark.cc
    micro/scene_benchmark.cc
    micro/slam_benchmark.cc)
  target_link_libraries(bimslam_micro_benchmarks PRIVATE bimslam::bench bimslam::slam bimslam::sim bimslam::scenes
    bimslam::bim benchmark::benchmark)
  # The simulated walk's scenario (scenarios/paper/).
  target_compile_definitions(bimslam_micro_benchmarks PRIVATE BIMSLAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  # The place-recognition benchmark times the SLAM core's internal keyframe database.
  target_include_directories(bimslam_micro_benchmarks PRIVATE ${PROJECT_SOURCE_DIR}/slam/src)
  bimslam_set_warnings(bimslam_micro_benchmarks)
endif()
