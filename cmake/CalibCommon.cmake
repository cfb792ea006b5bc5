# SPDX-License-Identifier: MIT
# Shared compile settings: warnings, sanitizers and small helpers for targets and tests.

# ccache, when installed, makes rebuilds and the sanitizer stages cheap; it never changes a result.
find_program(CALIB_CCACHE ccache)
if(CALIB_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_C_COMPILER_LAUNCHER ${CALIB_CCACHE})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CALIB_CCACHE})
endif()

# clang 16 implements what libstdc++ 12's <expected> needs but still reports __cpp_concepts
# 201907, so the header hides std::expected; the clang-16 builds (sanitizer presets, fuzz) raise the macro.
if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang" AND CMAKE_CXX_COMPILER_VERSION VERSION_GREATER_EQUAL 16
   AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 17)
  add_compile_options("$<$<COMPILE_LANGUAGE:CXX>:-D__cpp_concepts=202002L;-Wno-macro-redefined>")
  set(CMAKE_REQUIRED_FLAGS "${CMAKE_REQUIRED_FLAGS} -D__cpp_concepts=202002L -Wno-macro-redefined")
endif()

add_library(calib_warnings INTERFACE)
target_compile_options(calib_warnings INTERFACE -Wall -Wextra -Wpedantic)

if(CALIB_SANITIZE)
  string(REPLACE ";" "," _calib_san "${CALIB_SANITIZE}")
  add_compile_options(-fsanitize=${_calib_san} -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=${_calib_san})
endif()

# calib_target_defaults(TARGET): warnings on for a first-party target.
function(calib_target_defaults target)
  target_link_libraries(${target} PRIVATE calib_warnings)
endfunction()

# calib_add_gtest(NAME LABEL label SOURCES ... LIBS ... [TIMEOUT s])
# Builds one GoogleTest executable and registers its tests with ctest under LABEL.
function(calib_add_gtest name)
  cmake_parse_arguments(ARG "" "LABEL;TIMEOUT" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  calib_target_defaults(${name})
  set_property(GLOBAL APPEND PROPERTY CALIB_TEST_TARGETS_${ARG_LABEL} ${name})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} calib_test_paths GTest::gtest GTest::gmock GTest::gtest_main)
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  gtest_discover_tests(${name}
    PROPERTIES LABELS "${ARG_LABEL}" TIMEOUT ${ARG_TIMEOUT}
    DISCOVERY_TIMEOUT 60)
endfunction()

# calib_write_test_target_lists(): writes BUILD/test-targets/LABEL.txt, one test executable per
# line, so CI's sanitizer stages build only the executables of the labels they run.
function(calib_write_test_target_lists)
  foreach(label unit study sim replay contract fuzz)
    get_property(targets GLOBAL PROPERTY CALIB_TEST_TARGETS_${label})
    list(JOIN targets "\n" text)
    file(WRITE ${PROJECT_BINARY_DIR}/test-targets/${label}.txt "${text}\n")
  endforeach()
endfunction()
