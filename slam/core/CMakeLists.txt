bimslam_add_library(bimslam_core bimslam::core
  INCLUDE_DIR ${CMAKE_CURRENT_SOURCE_DIR}/include
  SOURCES
    src/atomic_file.cc
    src/camera_model.cc
    src/input_error.cc
    src/plane.cc
    src/pose.cc
    src/rgbd_frame.cc
    src/trajectory_io.cc)
target_link_libraries(bimslam_core PUBLIC Eigen3::Eigen)
