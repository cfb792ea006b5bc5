// SPDX-License-Identifier: MIT
// De-duplication of probed devices by serial number (see discovery.hpp). Problem: one
// device can arrive twice (two names for one node, a re-announced hotplug event, the same
// serial on two ports after a replug race), and departures can arrive for locations never
// attached (probe failed, duplicate ignored, event before subscription). The tracker keeps
// at most one active location per serial and ignores whatever does not change that.
#include "calib/drivers/discovery.hpp"

namespace calib::drivers {

DeviceTracker::Verdict DeviceTracker::attach(const std::string& location, const std::string& serial) {
  if (active_.contains(serial)) {
    if (active_[serial] != location) by_location_[location] = serial;  // remembered as duplicate
    return Verdict::kDuplicate;
  }
  active_[serial] = location;
  by_location_[location] = serial;
  return seen_.insert(serial).second ? Verdict::kNew : Verdict::kReconnected;
}

std::optional<std::string> DeviceTracker::detach(const std::string& location) {
  auto it = by_location_.find(location);
  if (it == by_location_.end()) return std::nullopt;
  const std::string serial = it->second;
  by_location_.erase(it);
  auto a = active_.find(serial);
  if (a == active_.end() || a->second != location) return std::nullopt;
  active_.erase(a);
  return serial;
}

std::optional<std::string> DeviceTracker::location_of(const std::string& serial) const {
  auto it = active_.find(serial);
  if (it == active_.end()) return std::nullopt;
  return it->second;
}

}  // namespace calib::drivers
