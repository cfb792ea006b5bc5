# SPDX-License-Identifier: MIT
# Sim tests (label sim): real binaries talking over ptys and Unix sockets they create.
foreach(dir mock drivers daemon)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
