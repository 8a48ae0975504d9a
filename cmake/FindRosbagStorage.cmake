# Debian's librosbag-storage-dev (ROS 1 bag files without the rest of ROS): its catkin-made
# CMake config is not usable on its own, so the headers and libraries are found directly.
# The bag headers pull in pluginlib, class_loader, rcpputils, rcutils and ament_index_cpp,
# which Debian installs one folder deeper than their includes expect.
find_path(ROSBAG_INCLUDE_DIR rosbag/bag.h REQUIRED)
set(_rosbag_extra_includes)
foreach(sub pluginlib class_loader rcpputils rcutils ament_index_cpp)
  if(EXISTS "${ROSBAG_INCLUDE_DIR}/${sub}/${sub}")
    list(APPEND _rosbag_extra_includes "${ROSBAG_INCLUDE_DIR}/${sub}")
  endif()
endforeach()
set(_rosbag_libraries)
foreach(lib rosbag_storage roscpp_serialization rostime cpp_common console_bridge boost_filesystem)
  find_library(_rosbag_lib_${lib} NAMES ${lib} REQUIRED)
  list(APPEND _rosbag_libraries "${_rosbag_lib_${lib}}")
endforeach()
if(NOT TARGET RosbagStorage::RosbagStorage)
  add_library(RosbagStorage::RosbagStorage INTERFACE IMPORTED)
  set_target_properties(RosbagStorage::RosbagStorage PROPERTIES
    INTERFACE_INCLUDE_DIRECTORIES "${ROSBAG_INCLUDE_DIR};${_rosbag_extra_includes}"
    INTERFACE_SYSTEM_INCLUDE_DIRECTORIES "${ROSBAG_INCLUDE_DIR};${_rosbag_extra_includes}"
    INTERFACE_LINK_LIBRARIES "${_rosbag_libraries}")
endif()
