bimslam_add_library(bimslam_scenes bimslam::scenes
  INCLUDE_DIR ${CMAKE_CURRENT_SOURCE_DIR}/include
  SOURCES
    src/builder.cc
    src/details.cc
    src/floor_plan.cc
    src/gltf_io.cc
    src/materials.cc
    src/mesh_builder.cc
    src/scene.cc)
target_link_libraries(bimslam_scenes
  PUBLIC bimslam::core bimslam::bim
  PRIVATE TinyGLTF::TinyGLTF nlohmann_json::nlohmann_json Threads::Threads)
