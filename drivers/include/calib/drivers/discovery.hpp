// SPDX-License-Identifier: MIT
// Automatic discovery and hotplug: which device nodes exist now, which appeared or went
// away, and which of them are the same physical device (by serial number).
//
// Layers, each testable alone:
//   enumerate_*            one-shot scans (serial ports from /dev/serial/by-id and
//                          /sys/class/tty, hidraw nodes, USB via libusb);
//   HotplugMonitor         watches (inotify on the watched directories, libusb hotplug when
//                          libusb_has_capability(LIBUSB_CAP_HAS_HOTPLUG), else a periodic USB
//                          scan) and turns them into arrival/departure events of *locations*;
//                          it subscribes before enumerating, so nothing slips between;
//   DeviceTracker          pure bookkeeping that de-duplicates probed devices by serial;
//   DeviceDiscovery        monitor + probe chain (probe_chain.hpp) + family open
//                          (registry) + tracker: events of *devices*, and of ports no
//                          family recognised.
// Event delivery for the daemon's event loop: poll fd() for POLLIN, then drain().
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "calib/drivers/device.hpp"
#include "calib/drivers/device_spec.hpp"
#include "calib/drivers/registry.hpp"

namespace calib::drivers {

// Where the system trees live (tests point these at temporary directories).
struct DiscoveryRoots {
  std::filesystem::path dev = "/dev";
  std::filesystem::path sys = "/sys";
};

struct PortCandidate {
  std::string spec;                 // what to open: a device path, "hid:PATH" or "usb:VID:PID[:SERIAL]"
  std::string location;             // canonical key of the node (resolved path, or usb bus-address)
  std::string serial_hint;          // serial seen before probing (by-id name, USB descriptor), may be empty
  std::uint16_t usb_vendor_id = 0;  // of the USB device behind the node, 0 when unknown
  std::uint16_t usb_product_id = 0;
  bool operator<(const PortCandidate& o) const { return location < o.location; }
};

// Serial ports: /dev/serial/by-id/* (preferred names) plus /dev/ttyACM* and /dev/ttyUSB*
// that have a /sys/class/tty/<name>/device link. On-board UARTs (ttyS*, ttyAMA*) are only
// used when named by a spec: they are often consoles or phantom ports.
std::vector<PortCandidate> enumerate_serial_ports(const DiscoveryRoots& roots = {});
// hidraw nodes /dev/hidraw*.
std::vector<PortCandidate> enumerate_hidraw(const DiscoveryRoots& roots = {});
// USB devices matching vid:pid (0 = any) via libusb; empty without a USB bus.
std::vector<PortCandidate> enumerate_usb_candidates(std::uint16_t vendor_id, std::uint16_t product_id);

// A directory to watch and which entries in it count as device nodes.
struct WatchDir {
  std::filesystem::path dir;
  std::string prefix;              // entry name prefix ("tty", "hidraw", "" = any)
  bool require_sysfs_tty = false;  // only names with /sys/class/tty/<name>/device
  std::string spec_prefix;         // prepended to the path in PortCandidate::spec ("hid:", "")
};

struct HotplugOptions {
  DiscoveryRoots roots;
  std::vector<WatchDir> dirs;  // empty: the defaults (by-id, /dev ttyACM*, ttyUSB*, hidraw*)
  bool usb = false;            // also watch USB (vid:pid below)
  std::uint16_t usb_vendor_id = 0;
  std::uint16_t usb_product_id = 0;
  int rescan_interval_ms = 1000;  // full rescan, also the USB poll when hotplug is missing
};

enum class LocationEventKind : std::uint8_t { kArrived, kDeparted };
struct LocationEvent {
  LocationEventKind kind = LocationEventKind::kArrived;
  PortCandidate port;
};

class HotplugMonitor {
 public:
  static Result<std::unique_ptr<HotplugMonitor>> create(HotplugOptions options);
  virtual ~HotplugMonitor() = default;
  // Readable (POLLIN) while events are pending.
  virtual int fd() const noexcept = 0;
  virtual std::vector<LocationEvent> drain() = 0;
  // Forgets a present location so the next scan reports it as arrived again (used after a
  // device at a still-present node reported itself gone).
  virtual void forget(const std::string& location) = 0;
  // Which USB mechanism is in use ("libusb-hotplug", "periodic-scan", "off").
  virtual std::string usb_mode() const = 0;
};

// De-duplication by serial number. Pure; the caller supplies locations and probed serials.
class DeviceTracker {
 public:
  enum class Verdict : std::uint8_t {
    kNew,          // first time this serial is seen
    kReconnected,  // serial seen before, it had departed, now back (possibly elsewhere)
    kDuplicate,    // serial already attached at another (or the same) location: ignore
  };
  Verdict attach(const std::string& location, const std::string& serial);
  // The serial that departed, if `location` held the active attachment. A departure
  // without arrival, or of a duplicate location, returns nullopt.
  std::optional<std::string> detach(const std::string& location);
  std::optional<std::string> location_of(const std::string& serial) const;
  std::size_t attached() const { return active_.size(); }

 private:
  std::map<std::string, std::string> active_;       // serial → location
  std::map<std::string, std::string> by_location_;  // location → serial (active or duplicate)
  std::set<std::string> seen_;                      // every serial ever attached
};

enum class DeviceEventKind : std::uint8_t {
  kAttached,
  kDetached,
  kProbeFailed,   // the port could not be opened (e.g. "port already in use"), or the
                  // identified family's open failed; `error` says why
  kUnidentified,  // the probe chain ran and no family recognised the port; `error` lists
                  // what each probe saw. The port is not opened as any family.
};
struct DeviceEvent {
  DeviceEventKind kind;
  std::string serial;              // empty for kProbeFailed, kUnidentified
  std::string spec;                // the spec it was opened from
  bool reconnected = false;        // kAttached: this serial was attached before
  std::shared_ptr<Device> device;  // kAttached only
  std::string error;               // kProbeFailed, kUnidentified
  std::string family;              // kAttached; kProbeFailed when a family was identified
};

// Monitor + probe chain + tracker. Arrivals are handled on the worker thread: a spec that
// names its family (via `spec_options`, e.g. family=calibd-wire) is opened as that family;
// otherwise the port is opened (exclusively), the probe chain identifies its family and that
// family opens it on the same transport (a `serial` option the family declares is given the
// port's serial hint when the spec has none). A device whose serial is already attached is
// closed again (duplicate). A location's departure, or the device reporting gone(), detaches it.
class DeviceDiscovery {
 public:
  static Result<std::unique_ptr<DeviceDiscovery>> create(HotplugOptions options,
                                                         std::map<std::string, std::string> spec_options = {},
                                                         FamilyList families = device_families());
  virtual ~DeviceDiscovery() = default;
  virtual int fd() const noexcept = 0;
  virtual std::vector<DeviceEvent> drain() = 0;
};

}  // namespace calib::drivers
