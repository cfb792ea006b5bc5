// SPDX-License-Identifier: MIT
// Internal helpers shared by the scans and the hotplug monitor (see port_scan.cpp).
#pragma once

#include <string>
#include <vector>

#include "calib/drivers/discovery.hpp"

namespace calib::drivers::detail {

// Serial number embedded in a /dev/serial/by-id name, or "" when there is none.
std::string serial_from_by_id(const std::string& name);
std::vector<PortCandidate> scan_watch_dir(const WatchDir& w, const DiscoveryRoots& roots);
std::vector<WatchDir> default_watch_dirs(const DiscoveryRoots& roots);
// Concatenates, keeping the first candidate for each location.
std::vector<PortCandidate> merge_by_location(const std::vector<std::vector<PortCandidate>>& lists);

}  // namespace calib::drivers::detail
