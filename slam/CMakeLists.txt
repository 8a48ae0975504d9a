# The SLAM core. core/ is the vocabulary every module speaks (Eigen only); bimslam::slam is the
# RGB-D SLAM system on top of it: frontend (ORB features, matching), map, backend (Ceres),
# tracking, local mapping and the System. slam/ never links sim, scenes or bench.
add_subdirectory(core)


find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc features2d calib3d flann rgbd)

bimslam_add_library(bimslam_slam bimslam::slam
  INCLUDE_DIR ${CMAKE_CURRENT_SOURCE_DIR}/include
  SOURCES
    src/backend/optimizer.cc
    src/backend/pose_graph.cc
    src/bim/bim_prior.cc
    src/bim/bim_state.cc
    src/frontend/accelerometer_up.cc
    src/frontend/depth_odometry.cc
    src/frontend/gyro.cc
    src/frontend/matcher.cc
    src/local_mapper.cc
    src/loop/geometric_check.cc
    src/loop/keyframe_database.cc
    src/loop/loop_closer.cc
    src/map.cc
    src/options.cc
    src/orb_extractor.cc
    src/system.cc
    src/tracker.cc
    src/walls/detector.cc
    src/walls/network_segmenter.cc
    src/walls/segmenter.cc
    src/walls/wall_mapper.cc)
# src/ holds the internal headers (tests of the residuals and matchers include them too).
target_include_directories(bimslam_slam PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(bimslam_slam
  PUBLIC bimslam::core bimslam::bim
  PRIVATE Ceres::ceres opencv_core opencv_imgproc opencv_features2d opencv_calib3d opencv_flann opencv_rgbd Threads::Threads)
