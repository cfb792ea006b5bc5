// SPDX-License-Identifier: MIT
// HID transport: the wire protocol's byte stream in 64-byte reports (proto/wire/hid.md,
// calib/proto/hid_report.hpp) over hidapi's hidraw backend. Split in two so the framing is
// testable without hardware: HidReportIo moves whole reports (hidapi, or in memory in
// tests); make_hid_link() packs/unpacks reports around it.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "calib/drivers/packet_transport.hpp"
#include "calib/proto/hid_report.hpp"

namespace calib::drivers {

class HidReportIo {
 public:
  virtual ~HidReportIo() = default;
  virtual Result<void> open() = 0;
  virtual void close() noexcept = 0;
  // One input report (report id first) into `out`: its size, 0 on timeout,
  // kDeviceGone when the device vanished (hid_read returned -1).
  virtual Result<std::size_t> read_report(std::span<std::uint8_t> out, int timeout_ms) = 0;
  virtual Result<void> write_report(const proto::HidReport& report) = 0;
  virtual std::string description() const = 0;
};

// Report framing around `io`. A malformed report is dropped and a 0x00 delimiter is put
// into the stream instead, so the frame it tore is rejected and the next one starts clean.
std::unique_ptr<PacketLink> make_hid_link(std::unique_ptr<HidReportIo> io);

// hidapi (hidraw) report I/O for a device node such as /dev/hidraw3.
std::unique_ptr<HidReportIo> make_hidapi_report_io(std::string path);

// hid:PATH as a Transport.
std::unique_ptr<Transport> make_hid_transport(std::string path);

struct HidDeviceInfo {
  std::string path;
  std::uint16_t vendor_id = 0;
  std::uint16_t product_id = 0;
  std::string serial;
  std::string product;
};

// Every hidraw device hidapi sees (optionally filtered by VID/PID; 0 = any). Empty, not an
// error, on a machine without hidraw devices.
Result<std::vector<HidDeviceInfo>> enumerate_hid(std::uint16_t vendor_id = 0, std::uint16_t product_id = 0);

}  // namespace calib::drivers
