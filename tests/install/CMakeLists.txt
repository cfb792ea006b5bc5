# SPDX-License-Identifier: MIT
# Installation checks (label install): DESTDIR tree, unit and rules checks, uninstall.
add_test(NAME install_tree_test
  COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/install_tree_test.py ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})
set_tests_properties(install_tree_test PROPERTIES LABELS install TIMEOUT 300 RUN_SERIAL TRUE)

add_test(NAME service_activation_test
  COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/service_activation_test.py $<TARGET_FILE:calibd> $<TARGET_FILE:calibctl>)
set_tests_properties(service_activation_test PROPERTIES LABELS install TIMEOUT 120)
