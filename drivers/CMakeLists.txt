# SPDX-License-Identifier: MIT
# calib_drivers: transports, device families, discovery/hotplug, ring buffer. No session state.
# Every family folder (a drivers/<folder>/ with a family.cpp, listed once in family_list.cpp)
# is built here whole, except the pure protocol codecs of CALIB_FAMILY_PROTOCOL_SOURCES,
# which are the library calib_family_protocols (linked by calib_drivers, so each source is
# compiled into exactly one library). Folders without a family.cpp (drivers/_template/) are
# not built.

# calib_family_protocols: pure protocol codecs of the x-IMU3, MAVLink and WitMotion families
# (no I/O, no threads); their device classes and descriptors are part of calib_drivers.
set(CALIB_FAMILY_PROTOCOL_SOURCES
  mavlink/frame.cpp
  mavlink/messages.cpp
  mavlink/params.cpp
  mavlink/probe.cpp
  x_imu3/framing.cpp
  x_imu3/data_messages.cpp
  x_imu3/commands.cpp
  x_imu3/probe.cpp
  witmotion/packets.cpp
  witmotion/probe.cpp)
add_library(calib_family_protocols STATIC ${CALIB_FAMILY_PROTOCOL_SOURCES})
target_include_directories(calib_family_protocols PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(calib_family_protocols PUBLIC calib_proto nlohmann_json::nlohmann_json)
calib_target_defaults(calib_family_protocols)

set(CALIB_FAMILY_PROTOCOL_PATHS)
foreach(source IN LISTS CALIB_FAMILY_PROTOCOL_SOURCES)
  list(APPEND CALIB_FAMILY_PROTOCOL_PATHS ${CMAKE_CURRENT_SOURCE_DIR}/${source})
endforeach()
file(GLOB CALIB_DRIVER_FAMILY_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*/family.cpp)
set(CALIB_DRIVER_FAMILY_SOURCES)
foreach(family_file IN LISTS CALIB_DRIVER_FAMILY_FILES)
  get_filename_component(family_dir ${family_file} DIRECTORY)
  file(GLOB family_sources CONFIGURE_DEPENDS ${family_dir}/*.cpp)
  list(REMOVE_ITEM family_sources ${CALIB_FAMILY_PROTOCOL_PATHS})
  list(APPEND CALIB_DRIVER_FAMILY_SOURCES ${family_sources})
endforeach()
add_library(calib_drivers STATIC
  transport/fd_io.cpp
  transport/fd_transport.cpp
  transport/serial_transport.cpp
  transport/packet_transport.cpp
  transport/hid_link.cpp
  transport/hidapi_io.cpp
  transport/usb_bulk.cpp
  common/streaming_device.cpp
  common/drain_pacer.cpp
  common/family_options.cpp
  common/device_strings.cpp
  common/plausibility.cpp
  common/stream_health.cpp
  discovery/device_spec.cpp
  discovery/port_scan.cpp
  discovery/probe_chain.cpp
  discovery/device_tracker.cpp
  discovery/hotplug_monitor.cpp
  discovery/device_discovery.cpp
  ${CALIB_DRIVER_FAMILY_SOURCES}
  family_list.cpp
  registry.cpp)
# The source dir is public for calibd_wire/record_mapping.hpp (the daemon maps its records).
target_include_directories(calib_drivers PUBLIC include ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(calib_drivers PUBLIC calib_proto calib_family_protocols Threads::Threads
  PRIVATE PkgConfig::HIDAPI PkgConfig::LIBUDEV)
# libusb is public: usb_error() takes libusb codes and tests include its header.
target_link_libraries(calib_drivers PUBLIC PkgConfig::LIBUSB)
calib_target_defaults(calib_drivers)

