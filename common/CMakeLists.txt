# SPDX-License-Identifier: MIT
# calib_common: the project-wide error type (calib::Error, calib::Result<T>) and the default
# socket rule of calibd and its clients. Every library sits on it; it depends on nothing but
# the C++ standard library and POSIX.
add_library(calib_common STATIC src/result.cpp src/socket_path.cpp)
target_include_directories(calib_common PUBLIC include)
calib_target_defaults(calib_common)
