# SPDX-License-Identifier: MIT
# Test suite. Labels: unit, sim, replay, contract, fuzz, install (ctest -L LABEL).
add_subdirectory(support)
foreach(dir unit sim replay contract fuzz install)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
