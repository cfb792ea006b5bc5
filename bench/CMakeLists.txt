# SPDX-License-Identifier: MIT
# Benchmarks: Google Benchmark programs and studies that print their figures.
foreach(dir proto solver drivers daemon)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
