// SPDX-License-Identifier: MIT
// USB bulk transport via libusb-1.0: the wire protocol's byte stream as is over a bulk
// IN/OUT endpoint pair. Several asynchronous bulk IN transfers stay in flight so the
// device never waits for the host between packets; OUT uses synchronous bulk writes with
// the caller's deadline. The link runs inside a PacketTransport (packet_transport.hpp).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "calib/drivers/packet_transport.hpp"

namespace calib::drivers {

struct UsbBulkOptions {
  std::uint16_t vendor_id = 0;
  std::uint16_t product_id = 0;
  std::string serial;  // empty: first matching device
  int interface_number = 0;
  std::uint8_t endpoint_in = 0x81;
  std::uint8_t endpoint_out = 0x01;
  bool detach_kernel_driver = false;  // detach (and re-attach on close) a bound kernel driver
  int transfers_in_flight = 4;
  int transfer_bytes = 4096;
};

// Maps a libusb error code to an error value (LIBUSB_ERROR_NO_DEVICE → kDeviceGone, ...).
Error usb_error(int libusb_code, const std::string& what);

std::unique_ptr<PacketLink> make_usb_bulk_link(UsbBulkOptions options);
std::unique_ptr<Transport> make_usb_transport(UsbBulkOptions options);

struct UsbDeviceInfo {
  std::uint16_t vendor_id = 0;
  std::uint16_t product_id = 0;
  std::uint8_t bus = 0;
  std::uint8_t address = 0;
  std::string serial;  // empty when the device has no serial string or cannot be opened
};

// Lists USB devices (optionally only VID:PID; 0 = any). Returns an empty list, not an
// error, on a machine without a USB bus; kUnsupported when libusb cannot initialise.
Result<std::vector<UsbDeviceInfo>> enumerate_usb(std::uint16_t vendor_id = 0, std::uint16_t product_id = 0);

}  // namespace calib::drivers
