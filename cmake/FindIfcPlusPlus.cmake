# Debian's libifcplusplus-dev ships neither a CMake package nor a pkg-config file:
# headers under /usr/include/ifcpp, libIfcPlusPlus and libcarve under /usr/lib.
find_path(IFCPP_INCLUDE_DIR ifcpp/model/BuildingModel.h REQUIRED)
find_library(IFCPP_LIBRARY NAMES IfcPlusPlus PATH_SUFFIXES ifcplusplus REQUIRED)
find_library(CARVE_LIBRARY NAMES carve PATH_SUFFIXES ifcplusplus REQUIRED)
if(NOT TARGET IfcPlusPlus::IfcPlusPlus)
  add_library(IfcPlusPlus::IfcPlusPlus INTERFACE IMPORTED)
  # IFC++ headers include each other both as <ifcpp/...> and relative to ifcpp/; they are
  # third-party, so mark them SYSTEM to keep their warnings out of our -Werror build.
  set_target_properties(IfcPlusPlus::IfcPlusPlus PROPERTIES
    INTERFACE_INCLUDE_DIRECTORIES "${IFCPP_INCLUDE_DIR};${IFCPP_INCLUDE_DIR}/ifcpp"
    INTERFACE_SYSTEM_INCLUDE_DIRECTORIES "${IFCPP_INCLUDE_DIR};${IFCPP_INCLUDE_DIR}/ifcpp"
    INTERFACE_LINK_LIBRARIES "${IFCPP_LIBRARY};${CARVE_LIBRARY}")
endif()
