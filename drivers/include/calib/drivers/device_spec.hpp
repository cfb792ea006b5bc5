// SPDX-License-Identifier: MIT
// Device specs: the strings operators and configuration use to name a device.
//
//   spec   := tty | usb | hid | text
//   tty    := ["tty:"] PATH ["?" opts]             PATH absolute or ./relative; symlinks allowed
//   usb    := "usb:" VID ":" PID [":" SERIAL] ["?" opts]   VID/PID 1–4 hex digits
//   hid    := "hid:" PATH ["?" opts]
//   text   := "text:" PATH ["?" opts]
//   opts   := KEY "=" VALUE ("&" KEY "=" VALUE)*
//
// Options (unknown keys are rejected so typos do not pass silently): the transport options
// (family, baud, rtscts, interface, ep_in, ep_out, detach) and the options the family
// descriptors declare (calib/drivers/family.hpp; e.g. text-stream: serial, units, time,
// counts_per_g, rate, probe_ms). docs/drivers.md describes each.
#pragma once

#include <cstdint>
#include <map>
#include <span>
#include <string>
#include <string_view>

#include "calib/result.hpp"

namespace calib::drivers {

enum class SpecKind : std::uint8_t { kTty, kUsb, kHid, kText };

struct DeviceSpec {
  SpecKind kind = SpecKind::kTty;
  std::string path;              // tty, hid, text
  std::uint16_t vendor_id = 0;   // usb
  std::uint16_t product_id = 0;  // usb
  std::string usb_serial;        // usb (optional)
  std::map<std::string, std::string> options;

  std::string option(const std::string& key, const std::string& fallback = {}) const {
    auto it = options.find(key);
    return it == options.end() ? fallback : it->second;
  }
  bool operator==(const DeviceSpec&) const = default;
};

struct FamilyDescriptor;
using FamilyList = std::span<const FamilyDescriptor* const>;

// Keys are checked against the transport options and the built-in families' options.
Result<DeviceSpec> parse_device_spec(std::string_view text);
// The same against `families` (tests with a test-only family).
Result<DeviceSpec> parse_device_spec(std::string_view text, FamilyList families);
// Canonical text form; parse_device_spec(format_device_spec(s)) == s.
std::string format_device_spec(const DeviceSpec& spec);

}  // namespace calib::drivers
