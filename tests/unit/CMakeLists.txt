# SPDX-License-Identifier: MIT
# One sub-folder per module; each registers its tests with the "unit" label.
foreach(dir proto firmware mock solver drivers daemon tools)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
