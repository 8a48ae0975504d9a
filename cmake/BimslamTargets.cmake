# Shared compile settings for every bimslam target.
function(bimslam_set_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor)
  if(BIMSLAM_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

# bimslam_add_library(NAME ALIAS SOURCES ...): a module library whose public include folder is
# <module>/include, so a module can include only the headers of the modules it links.
function(bimslam_add_library name alias)
  cmake_parse_arguments(ARG "" "INCLUDE_DIR" "SOURCES" ${ARGN})
  add_library(${name} ${ARG_SOURCES})
  add_library(${alias} ALIAS ${name})
  target_include_directories(${name} PUBLIC ${ARG_INCLUDE_DIR})
  target_compile_features(${name} PUBLIC cxx_std_17)
  bimslam_set_warnings(${name})
endfunction()
