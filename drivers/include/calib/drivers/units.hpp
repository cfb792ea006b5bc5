// SPDX-License-Identifier: MIT
// Physical constants the driver families share when they convert a device's units.
#pragma once

namespace calib::drivers {

inline constexpr double kStandardGravityMps2 = 9.80665;  // 1 g as devices define it (CGPM 1901)

}  // namespace calib::drivers
