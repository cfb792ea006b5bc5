# SPDX-License-Identifier: MIT
# calib_firmware: freestanding C (no heap) shared by device firmware, the mock device and the host.
add_library(calib_firmware STATIC
  firmware/cal_crc32c.c
  firmware/cal_record.c
  firmware/cal_store.c)
target_include_directories(calib_firmware PUBLIC include firmware)
target_compile_options(calib_firmware PRIVATE -Wall -Wextra -Wpedantic)

# calib_proto: the wire codec (COBS, CRC-32C, messages, HID reports). Pure functions, no I/O.
add_library(calib_proto STATIC
  src/cobs.cpp
  src/frame.cpp
  src/msg_info.cpp
  src/msg_samples.cpp
  src/msg_cal.cpp
  src/msg_control.cpp
  src/names.cpp
  src/hid_report.cpp)
target_include_directories(calib_proto PUBLIC include)
target_link_libraries(calib_proto PUBLIC calib_common calib_firmware)
calib_target_defaults(calib_proto)

# calib_proto_golden: loads the frozen example frames (proto/wire/examples) for tests.
add_library(calib_proto_golden STATIC src/golden.cpp)
target_link_libraries(calib_proto_golden PUBLIC calib_proto)
target_compile_definitions(calib_proto_golden PRIVATE
  CALIB_PROTO_EXAMPLES_DIR="${CMAKE_CURRENT_SOURCE_DIR}/wire/examples")
calib_target_defaults(calib_proto_golden)
