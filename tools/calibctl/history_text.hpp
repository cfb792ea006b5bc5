// SPDX-License-Identifier: MIT
// The human form of `calibctl history DEVICE`: the DeviceHistory reply as two tables, the
// device's sessions (oldest first, with the device's verdict and the generation it ended on)
// and its flash writes. Pure; device-supplied strings are made terminal-safe.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

namespace calib::calibctl {

std::string format_history(const nlohmann::json& history);

}  // namespace calib::calibctl
