# Where frames come from. So far: the sensor profiles and the per-pixel depth physics; the
# Embree renderer, trajectories, IMU and dataset readers join here (issue 4).
bimslam_add_library(bimslam_sim bimslam::sim
  INCLUDE_DIR ${CMAKE_CURRENT_SOURCE_DIR}/include
  SOURCES
    src/bag_source.cc
    src/building.cc
    src/d435i_profile.cc
    src/dataset_writer.cc
    src/depth_alignment.cc
    src/export_source.cc
    src/frame_source.cc
    src/noise_stream.cc
    src/renderer.cc
    src/trajectory.cc)
target_link_libraries(bimslam_sim
  PUBLIC bimslam::core bimslam::bim bimslam::scenes
  PRIVATE yaml-cpp embree Threads::Threads opencv_core opencv_imgcodecs nlohmann_json::nlohmann_json
          RosbagStorage::RosbagStorage)
# The renderer's per-pixel loops vectorise only when sqrt need not set errno (it never does for
# their non-negative arguments) and comparisons and conversions need not keep the floating-point
# exception flags (nothing reads them). Neither changes a computed value. No FMA contraction
# (the ISO default, made explicit): the kernels built for several instruction sets
# (target_clones) then do the same IEEE operations and agree bit for bit on any x86-64.
set_source_files_properties(src/renderer.cc src/depth_alignment.cc src/noise_stream.cc PROPERTIES
  COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math;-ffp-contract=off")
