// SPDX-License-Identifier: MIT
// What StartSession (and CheckSession) must refuse before a session exists, so an operator
// learns at once — not after collecting every pose — that a request cannot succeed: a plan
// with fewer poses than the model and method need (InsufficientPlan), a write to a device
// without flash calibration, a +t model on a device without temperature (Unsupported); and
// what will work with less than asked (a write that cannot be verified: a warning).
#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "calib/drivers/device.hpp"
#include "calib/session/session_types.hpp"

namespace calib::service {

// A refusal: the IDL error name and its parameters.
struct StartRefusal {
  std::string error;
  nlohmann::json parameters;
};

// The plan against the model and method: InsufficientPlan when it has too few poses.
std::optional<StartRefusal> check_plan(const session::SessionOptions& o);

// One device against the request: Unsupported when it lacks what the request needs; a
// warning (appended to `warnings`) when the request will run with less than asked.
std::optional<StartRefusal> check_device(const session::SessionOptions& o, const std::string& id,
                                         const drivers::Capabilities& caps, std::vector<std::string>& warnings);

}  // namespace calib::service
