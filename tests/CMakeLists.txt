include(GoogleTest)

# bimslam_add_test(NAME SOURCES ... LIBS ... [LABELS ...] [PROPERTIES ...]): one GoogleTest binary; each test case
# becomes a ctest test, run from the repository root so that ../shared/data resolves.
function(bimslam_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS;LABELS;PROPERTIES" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE
    BIMSLAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    BIMSLAM_CLI="$<TARGET_FILE:bimslam>")
  bimslam_set_warnings(${name})
  set(labels unit)
  if(ARG_LABELS)
    set(labels ${ARG_LABELS})
  endif()
  gtest_discover_tests(${name} WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
    PROPERTIES LABELS "${labels}" ${ARG_PROPERTIES} DISCOVERY_TIMEOUT 60)
endfunction()

bimslam_add_test(test_core
  SOURCES
    slam/core/test_camera_model.cc
    slam/core/test_plane.cc
    slam/core/test_pose.cc
    slam/core/test_trajectory_io.cc
  LIBS bimslam::core)

bimslam_add_test(test_bim
  SOURCES
    bim/test_csv_json.cc
    bim/test_ifc_loader.cc
    bim/test_perturb.cc
    bim/test_plan.cc
    bim/test_wall.cc
    bim/test_wall_fit.cc
  LIBS bimslam::bim)

bimslam_add_test(test_cli
  SOURCES bench/test_cli.cc
  LIBS bimslam::bim)
add_dependencies(test_cli bimslam)

bimslam_add_test(test_scenes
  SOURCES
    scenes/test_builder.cc
    scenes/test_details.cc
    scenes/test_floor_plan.cc
    scenes/test_gltf.cc
    scenes/test_materials.cc
  LIBS bimslam::scenes bimslam::sim)

bimslam_add_test(test_sim
  SOURCES
    sim/test_bag_source.cc
    sim/test_depth_model.cc
    sim/test_export.cc
    sim/test_frame_source.cc
    sim/test_profile.cc
    sim/test_renderer.cc
    sim/test_trajectory.cc
  LIBS bimslam::sim opencv_core opencv_imgcodecs)

# A stand-in for ORB-SLAM3's rgbd_tum (not installed): the external peer's tests run it.
add_executable(rgbd_tum_standin bench/rgbd_tum_standin.cc)
target_link_libraries(rgbd_tum_standin PRIVATE bimslam::core opencv_core opencv_imgcodecs)
target_include_directories(rgbd_tum_standin PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
bimslam_set_warnings(rgbd_tum_standin)

bimslam_add_test(test_eval
  SOURCES
    bench/test_deviations.cc
    bench/test_eval.cc
    bench/test_external_peer.cc
    bench/test_init_walls.cc
    bench/test_map_eval.cc
    bench/test_plane_eval.cc
    bench/test_report.cc
    bench/test_scenario.cc
    bench/test_scenario_slam.cc
    bench/test_sequence.cc
    bench/test_sweep.cc
    bench/test_walk_stats.cc
  LIBS bimslam::bench bimslam::scenes Open3D::Open3D opencv_core opencv_imgcodecs nlohmann_json::nlohmann_json yaml-cpp)
target_compile_definitions(test_eval PRIVATE BIMSLAM_STANDIN="$<TARGET_FILE:rgbd_tum_standin>")
add_dependencies(test_eval rgbd_tum_standin)

bimslam_add_test(test_peers_e2e
  SOURCES
    bench/test_external_peer_e2e.cc
    bench/test_leak_e2e.cc
    bench/test_peers_e2e.cc
    bench/test_run_e2e.cc
    bench/test_sweep_e2e.cc
  LIBS bimslam::bench bimslam::sim nlohmann_json::nlohmann_json
  LABELS e2e)
target_compile_definitions(test_peers_e2e PRIVATE BIMSLAM_STANDIN="$<TARGET_FILE:rgbd_tum_standin>")
add_dependencies(test_peers_e2e rgbd_tum_standin bimslam)

# The SLAM core. The internal headers under slam/src (residuals, optimiser, matcher) are tested
# too, hence that include folder and Ceres.
bimslam_add_test(test_slam
  SOURCES
    slam/backend/test_optimizer.cc
    slam/backend/test_pose_graph.cc
    slam/backend/test_reprojection.cc
    slam/frontend/test_accelerometer_up.cc
    slam/frontend/test_depth_odometry.cc
    slam/frontend/test_gyro.cc
    slam/frontend/test_matcher.cc
    slam/frontend/test_tracker.cc
    slam/loop/test_geometric_check.cc
    slam/loop/test_keyframe_database.cc
    slam/loop/test_loop_closer.cc
    slam/test_local_mapper.cc
    slam/test_map.cc
    slam/test_options.cc
    slam/test_orb_extractor.cc
    slam/test_system.cc
    slam/test_bim.cc
    slam/test_walls.cc
    slam/walls/test_network_segmenter.cc
  LIBS bimslam::slam bimslam::sim Ceres::ceres GTest::gmock opencv_core opencv_rgbd)
target_include_directories(test_slam PRIVATE ${PROJECT_SOURCE_DIR}/slam/src)

# The SLAM core on rendered and on real sequences (seconds each).
bimslam_add_test(test_slam_e2e
  SOURCES slam/test_system_e2e.cc
  LIBS bimslam::bench bimslam::sim bimslam::slam
  LABELS e2e)

# ci/suite: its report on hand-made cells and its run command's cells (a dry run); Python 3's
# standard library only.
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  add_test(NAME ci.suite COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/ci/test_suite.py
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(ci.suite PROPERTIES LABELS unit)
endif()

# The Slurm executor on a real one-node cluster: the fixture `slurm` starts munged, slurmctld and
# slurmd as root (ci/slurm-fixture; it fails, and with it these tests, when it cannot), the tests
# share it one at a time, and the fixture stops it at the end. `ctest -L slurm` runs them alone.
set(BIMSLAM_SLURM_DIR ${CMAKE_BINARY_DIR}/slurm-cluster)
add_test(NAME slurm.cluster.start COMMAND ${PROJECT_SOURCE_DIR}/ci/slurm-fixture start ${BIMSLAM_SLURM_DIR})
add_test(NAME slurm.cluster.stop COMMAND ${PROJECT_SOURCE_DIR}/ci/slurm-fixture stop ${BIMSLAM_SLURM_DIR})
set_tests_properties(slurm.cluster.start PROPERTIES FIXTURES_SETUP slurm LABELS slurm)
set_tests_properties(slurm.cluster.stop PROPERTIES FIXTURES_CLEANUP slurm LABELS slurm)
bimslam_add_test(test_sweep_slurm
  SOURCES bench/test_sweep_slurm.cc
  LIBS bimslam::core
  LABELS slurm
  PROPERTIES FIXTURES_REQUIRED slurm RESOURCE_LOCK slurm ENVIRONMENT SLURM_CONF=${BIMSLAM_SLURM_DIR}/slurm.conf
    TIMEOUT 240)
add_dependencies(test_sweep_slurm bimslam)
