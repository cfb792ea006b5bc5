// SPDX-License-Identifier: MIT
// The parameters of io.calibd.DeviceBusy (docs/access.md "Busy devices"). Any operator may
// hold a device with a session of its own; a caller who finds the device held — an admin
// too — is told which session holds it, whose it is and how it is freed (the owner ends it,
// the idle timeout, or an admin's Abort), as a sentence clients print as it is.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "calib/session/session.hpp"

namespace calib::service {

nlohmann::json device_busy(const std::string& device_id, const session::Session& holder);
nlohmann::json device_being_written(const std::string& device_id);  // a direct WriteCalibration runs

}  // namespace calib::service
