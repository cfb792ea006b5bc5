# calib_drivers: transports, device families, discovery/hotplug, ring buffer. No session state.
add_library(calib_drivers STATIC
  transport/fd_io.cpp
  transport/fd_transport.cpp
  transport/serial_transport.cpp
  transport/packet_transport.cpp
  transport/hid_link.cpp
  transport/hidapi_io.cpp
  transport/usb_bulk.cpp
  calibd_wire/mailbox.cpp
  calibd_wire/cal_compare.cpp
  calibd_wire/cal_write.cpp
  calibd_wire/wire_device.cpp
  text_stream/text_parser.cpp
  text_stream/text_device.cpp
  discovery/device_spec.cpp
  discovery/port_scan.cpp
  discovery/device_tracker.cpp
  discovery/hotplug_monitor.cpp
  discovery/device_discovery.cpp
  registry.cpp)
target_include_directories(calib_drivers PUBLIC include PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(calib_drivers PUBLIC calib_proto Threads::Threads
  PRIVATE PkgConfig::HIDAPI PkgConfig::LIBUDEV)
# libusb is public: usb_error() takes libusb codes and tests include its header.
target_link_libraries(calib_drivers PUBLIC PkgConfig::LIBUSB)
calib_target_defaults(calib_drivers)

# calib_family_protocols: pure protocol codecs of the x-IMU3, MAVLink and WitMotion families
# (no I/O, no threads; the device classes on top of them live with the family seam).
add_library(calib_family_protocols STATIC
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
target_include_directories(calib_family_protocols PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(calib_family_protocols PUBLIC calib_proto nlohmann_json::nlohmann_json)
calib_target_defaults(calib_family_protocols)
