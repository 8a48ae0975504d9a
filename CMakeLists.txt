cmake_minimum_required(VERSION 3.20)
project(bimslam VERSION 0.1.0 LANGUAGES CXX)

# bimslam: BIM-informed RGB-D SLAM (slam/) and its simulation harness (bim/, scenes/, sim/, bench/).
# One library target per module; the allowed dependency direction (DESIGN.md) is what the
# target_link_libraries lines below express, and each target exposes only its own include folder.

option(BIMSLAM_BUILD_TESTS "Build the GoogleTest suites" ON)
option(BIMSLAM_BUILD_BENCHMARKS "Build the Google Benchmark micro-benchmarks" ON)
option(BIMSLAM_WERROR "Treat compiler warnings as errors (on in CI)" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

include(cmake/BimslamTargets.cmake)

# Descriptor distances (HammingDistance, features.h) are popcounts, in every match the tracker,
# the mapper and the place database make. Without the instruction, gcc calls libgcc's bit-trick
# popcount (about 8x slower here). Enabled only where the compiler accepts it and the build
# machine runs it; it changes no result (integer arithmetic only).
option(BIMSLAM_POPCNT "Use the CPU's popcount instruction when the build machine has it" ON)
if(BIMSLAM_POPCNT AND CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64)$")
  include(CheckCXXSourceRuns)
  set(CMAKE_REQUIRED_FLAGS -mpopcnt)
  check_cxx_source_runs("int main(int argc, char**) { return __builtin_popcountll(static_cast<unsigned long long>(argc) * 3u) == 2 ? 0 : 1; }"
                        BIMSLAM_HAVE_POPCNT)
  unset(CMAKE_REQUIRED_FLAGS)
  if(BIMSLAM_HAVE_POPCNT)
    add_compile_options(-mpopcnt)
  endif()
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs rgbd)
find_package(Open3D REQUIRED)
find_package(CLI11 2.1 REQUIRED)
find_package(Threads REQUIRED)
find_package(TinyGLTF REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(embree 3 REQUIRED)
find_package(Ceres 2.1 REQUIRED)
include(cmake/FindIfcPlusPlus.cmake)
include(cmake/FindRosbagStorage.cmake)

add_subdirectory(slam)
add_subdirectory(bim)
add_subdirectory(scenes)
add_subdirectory(sim)
add_subdirectory(bench)

if(BIMSLAM_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
