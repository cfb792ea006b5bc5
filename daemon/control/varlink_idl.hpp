// SPDX-License-Identifier: MIT
// The text of proto/control/io.calibd.varlink, compiled into the binary at build time so
// that org.varlink.service.GetInterfaceDescription serves exactly the interface file.
#pragma once

#include <string_view>

namespace calib::control {

inline constexpr std::string_view kCalibdInterfaceName = "io.calibd";
std::string_view calibd_interface_idl() noexcept;

}  // namespace calib::control
