# calib_drivers: transports, device families, discovery/hotplug, ring buffer. No session state.
add_library(calib_drivers STATIC src/placeholder.cpp)
target_include_directories(calib_drivers PUBLIC include)
target_link_libraries(calib_drivers PUBLIC calib_proto Threads::Threads
  PRIVATE PkgConfig::LIBUSB PkgConfig::HIDAPI PkgConfig::LIBUDEV)
calib_target_defaults(calib_drivers)
