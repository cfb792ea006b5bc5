# calib_firmware: freestanding C (no heap) shared by device firmware, the mock device and the host.
add_library(calib_firmware STATIC
  firmware/cal_record.c
  firmware/cal_store.c)
target_include_directories(calib_firmware PUBLIC include firmware)
target_compile_options(calib_firmware PRIVATE -Wall -Wextra -Wpedantic)

# calib_proto: the wire codec (COBS, CRC-32C, messages, HID reports). Pure functions, no I/O.
add_library(calib_proto STATIC
  src/result.cpp)
target_include_directories(calib_proto PUBLIC include)
target_link_libraries(calib_proto PUBLIC calib_firmware)
calib_target_defaults(calib_proto)
