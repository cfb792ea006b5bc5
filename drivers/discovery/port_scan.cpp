// SPDX-License-Identifier: MIT
// One-shot scans of device nodes. Problem: the same serial port shows up under several
// names (/dev/serial/by-id/..., /dev/ttyACM0), /dev holds dozens of virtual ttys that are
// not devices, and nodes can vanish between readdir and stat. Every candidate is keyed by
// its resolved path so aliases collapse to one (the by-id name wins, it is stable);
// /dev/tty* entries count only with a /sys/class/tty/<name>/device link; a dangling
// symlink or a racing removal is simply not a candidate. Only USB serial nodes (ttyACM*,
// ttyUSB*) are discovered automatically: on-board UARTs (ttyS*, ttyAMA*) are often consoles
// or phantom 8250 ports, and probing them would write into them; name them with a spec.
// No USB bus: an empty list.
#include "discovery/port_scan.hpp"

#include <algorithm>
#include <fstream>
#include <system_error>
#include <tuple>

#include "calib/drivers/discovery.hpp"
#include "calib/drivers/usb_transport.hpp"

namespace calib::drivers {

namespace fs = std::filesystem;

namespace detail {

std::string serial_from_by_id(const std::string& name) {
  // usb-<Vendor>_<Product>_<Serial>-if00[-port0]
  std::string s = name;
  if (s.starts_with("usb-")) s = s.substr(4);
  if (const std::size_t pos = s.rfind("-if"); pos != std::string::npos) s = s.substr(0, pos);
  const std::size_t us = s.rfind('_');
  return us == std::string::npos ? std::string() : s.substr(us + 1);
}

// The USB vendor/product ids of the device behind tty `name`: /sys/class/tty/<name>/device
// is the USB interface (ttyACM) or a child of it (ttyUSB); idVendor/idProduct sit on the USB
// device a level or two up. {0, 0} when there is none (not USB, test roots).
std::pair<std::uint16_t, std::uint16_t> usb_ids_of_tty(const std::string& name, const DiscoveryRoots& roots) {
  std::error_code ec;
  fs::path dir = fs::canonical(roots.sys / "class" / "tty" / name / "device", ec);
  if (ec) return {0, 0};
  for (int up = 0; up < 3 && !dir.empty(); ++up, dir = dir.parent_path()) {
    std::ifstream vid(dir / "idVendor");
    std::ifstream pid(dir / "idProduct");
    unsigned v = 0;
    unsigned p = 0;
    if (vid >> std::hex >> v && pid >> std::hex >> p) {
      return {static_cast<std::uint16_t>(v), static_cast<std::uint16_t>(p)};
    }
  }
  return {0, 0};
}

std::vector<PortCandidate> scan_watch_dir(const WatchDir& w, const DiscoveryRoots& roots) {
  std::vector<PortCandidate> out;
  std::error_code ec;
  fs::directory_iterator it(w.dir, ec);
  if (ec) return out;
  const bool by_id = w.dir.filename() == "by-id";
  for (const auto& entry : it) {
    const std::string name = entry.path().filename().string();
    if (!name.starts_with(w.prefix)) continue;
    if (w.require_sysfs_tty && !fs::exists(roots.sys / "class" / "tty" / name / "device", ec)) continue;
    const fs::path resolved = fs::canonical(entry.path(), ec);
    if (ec) continue;  // dangling symlink or removed meanwhile
    PortCandidate c{w.spec_prefix + entry.path().string(), resolved.string(), by_id ? serial_from_by_id(name) : ""};
    if (w.spec_prefix.empty())
      std::tie(c.usb_vendor_id, c.usb_product_id) = usb_ids_of_tty(resolved.filename().string(), roots);
    out.push_back(std::move(c));
  }
  std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.spec < b.spec; });
  return out;
}

std::vector<WatchDir> default_watch_dirs(const DiscoveryRoots& roots) {
  return {
      {roots.dev / "serial" / "by-id", "", false, ""},
      {roots.dev, "ttyACM", true, ""},
      {roots.dev, "ttyUSB", true, ""},
      {roots.dev, "hidraw", false, "hid:"},
  };
}

std::vector<PortCandidate> merge_by_location(const std::vector<std::vector<PortCandidate>>& lists) {
  std::vector<PortCandidate> out;
  for (const auto& list : lists) {
    for (const auto& c : list) {
      const bool known = std::any_of(out.begin(), out.end(), [&](const auto& o) { return o.location == c.location; });
      if (!known) out.push_back(c);
    }
  }
  return out;
}

}  // namespace detail

std::vector<PortCandidate> enumerate_serial_ports(const DiscoveryRoots& roots) {
  const auto dirs = detail::default_watch_dirs(roots);
  return detail::merge_by_location({detail::scan_watch_dir(dirs[0], roots), detail::scan_watch_dir(dirs[1], roots),
                                    detail::scan_watch_dir(dirs[2], roots)});
}

std::vector<PortCandidate> enumerate_hidraw(const DiscoveryRoots& roots) {
  return detail::scan_watch_dir(detail::default_watch_dirs(roots)[3], roots);
}

std::vector<PortCandidate> enumerate_usb_candidates(std::uint16_t vendor_id, std::uint16_t product_id) {
  std::vector<PortCandidate> out;
  auto list = enumerate_usb(vendor_id, product_id);
  if (!list) return out;
  for (const auto& d : *list) {
    DeviceSpec spec;
    spec.kind = SpecKind::kUsb;
    spec.vendor_id = d.vendor_id;
    spec.product_id = d.product_id;
    spec.usb_serial = d.serial;
    out.push_back({format_device_spec(spec), "usb-bus" + std::to_string(d.bus) + "-addr" + std::to_string(d.address),
                   d.serial, d.vendor_id, d.product_id});
  }
  return out;
}

}  // namespace calib::drivers
