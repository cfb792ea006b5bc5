# SPDX-License-Identifier: MIT
# Installation checks (label install): DESTDIR tree, unit and rules checks, uninstall.
add_test(NAME install_tree_test
  COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/install_tree_test.py ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})
set_tests_properties(install_tree_test PROPERTIES LABELS install TIMEOUT 300 RUN_SERIAL TRUE)
