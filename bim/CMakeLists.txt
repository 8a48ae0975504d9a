bimslam_add_library(bimslam_bim bimslam::bim
  INCLUDE_DIR ${CMAKE_CURRENT_SOURCE_DIR}/include
  SOURCES
    src/csv_io.cc
    src/ifc_loader.cc
    src/json_io.cc
    src/load.cc
    src/model.cc
    src/perturb.cc
    src/plan.cc
    src/wall.cc
    src/wall_fit.cc)
target_link_libraries(bimslam_bim
  PUBLIC bimslam::core
  PRIVATE IfcPlusPlus::IfcPlusPlus nlohmann_json::nlohmann_json opencv_core opencv_imgproc
          opencv_imgcodecs)
