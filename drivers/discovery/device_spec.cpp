// SPDX-License-Identifier: MIT
// Parser for device spec strings (grammar in device_spec.hpp). Problem: specs come from
// operators and config files; a typo must produce a clear error, never a half-parsed spec
// that opens the wrong port. Survives: missing parts, bad hex, empty paths, duplicate or
// unknown option keys, option values with '=' or ':' in them.
#include "calib/drivers/device_spec.hpp"

#include <charconv>
#include <cstdio>

#include "calib/drivers/family.hpp"
#include "calib/drivers/registry.hpp"

namespace calib::drivers {
namespace {

// A key the transport or any of `families` declares (the values are checked when the
// family is known, at open).
bool known_option(std::string_view key, FamilyList families) {
  for (const auto& o : transport_options()) {
    if (o.key == key) return true;
  }
  for (const auto* f : families) {
    for (const auto& o : f->options) {
      if (o.key == key) return true;
    }
  }
  return false;
}

Result<std::uint16_t> parse_hex16(std::string_view s, const char* what) {
  if (s.empty() || s.size() > 4)
    return fail(ErrorCode::kInvalidArgument, std::string(what) + " must be 1-4 hex digits");
  std::uint16_t v = 0;
  auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v, 16);
  if (ec != std::errc() || p != s.data() + s.size()) {
    return fail(ErrorCode::kInvalidArgument, std::string(what) + " is not hex: " + std::string(s));
  }
  return v;
}

Result<void> parse_options(std::string_view text, DeviceSpec& spec, FamilyList families) {
  while (!text.empty()) {
    const std::size_t amp = text.find('&');
    std::string_view item = text.substr(0, amp);
    text = amp == std::string_view::npos ? std::string_view{} : text.substr(amp + 1);
    const std::size_t eq = item.find('=');
    if (eq == std::string_view::npos || eq == 0) {
      return fail(ErrorCode::kInvalidArgument, "option '" + std::string(item) + "' is not key=value");
    }
    std::string key(item.substr(0, eq));
    if (!known_option(key, families)) return fail(ErrorCode::kInvalidArgument, "unknown option '" + key + "'");
    if (!spec.options.emplace(key, std::string(item.substr(eq + 1))).second) {
      return fail(ErrorCode::kInvalidArgument, "option '" + key + "' given twice");
    }
  }
  return {};
}

}  // namespace

Result<DeviceSpec> parse_device_spec(std::string_view text) {
  return parse_device_spec(text, device_families());
}

Result<DeviceSpec> parse_device_spec(std::string_view text, FamilyList families) {
  DeviceSpec spec;
  const std::size_t q = text.find('?');
  std::string_view head = text.substr(0, q);
  if (q != std::string_view::npos) {
    if (auto r = parse_options(text.substr(q + 1), spec, families); !r) return std::unexpected(r.error());
  }
  auto take_path = [&](std::string_view rest) -> Result<void> {
    if (rest.empty()) return fail(ErrorCode::kInvalidArgument, "spec '" + std::string(text) + "' has no path");
    spec.path = std::string(rest);
    return {};
  };
  Result<void> r;
  if (head.starts_with("usb:")) {
    spec.kind = SpecKind::kUsb;
    std::string_view rest = head.substr(4);
    const std::size_t c1 = rest.find(':');
    if (c1 == std::string_view::npos) return fail(ErrorCode::kInvalidArgument, "usb spec needs VID:PID");
    auto vid = parse_hex16(rest.substr(0, c1), "USB vendor id");
    if (!vid) return std::unexpected(vid.error());
    rest = rest.substr(c1 + 1);
    const std::size_t c2 = rest.find(':');
    auto pid = parse_hex16(rest.substr(0, c2), "USB product id");
    if (!pid) return std::unexpected(pid.error());
    spec.vendor_id = *vid;
    spec.product_id = *pid;
    if (c2 != std::string_view::npos) {
      spec.usb_serial = std::string(rest.substr(c2 + 1));
      if (spec.usb_serial.empty()) return fail(ErrorCode::kInvalidArgument, "usb spec has an empty serial");
    }
  } else if (head.starts_with("hid:")) {
    spec.kind = SpecKind::kHid;
    r = take_path(head.substr(4));
  } else if (head.starts_with("text:")) {
    spec.kind = SpecKind::kText;
    r = take_path(head.substr(5));
  } else if (head.starts_with("tty:")) {
    spec.kind = SpecKind::kTty;
    r = take_path(head.substr(4));
  } else if (head.starts_with("/") || head.starts_with("./") || head.starts_with("../")) {
    spec.kind = SpecKind::kTty;
    r = take_path(head);
  } else {
    return fail(ErrorCode::kInvalidArgument,
                "unrecognised device spec '" + std::string(text) + "' (expected a path, usb:, hid: or text:)");
  }
  if (!r) return std::unexpected(r.error());
  return spec;
}

std::string format_device_spec(const DeviceSpec& spec) {
  std::string out;
  switch (spec.kind) {
    case SpecKind::kTty:
      out = spec.path.starts_with("/") || spec.path.starts_with(".") ? spec.path : "tty:" + spec.path;
      break;
    case SpecKind::kHid:
      out = "hid:" + spec.path;
      break;
    case SpecKind::kText:
      out = "text:" + spec.path;
      break;
    case SpecKind::kUsb: {
      char buf[16];
      std::snprintf(buf, sizeof buf, "%04x:%04x", spec.vendor_id, spec.product_id);
      out = std::string("usb:") + buf + (spec.usb_serial.empty() ? "" : ":" + spec.usb_serial);
      break;
    }
  }
  char sep = '?';
  for (const auto& [k, v] : spec.options) {
    out += sep + k + "=" + v;
    sep = '&';
  }
  return out;
}

}  // namespace calib::drivers
