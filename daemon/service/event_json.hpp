// SPDX-License-Identifier: MIT
// The single serializer of session values into io.calibd JSON (proto/control/io.calibd.varlink):
// Event, Prompt, Retry and DeviceOutcome. Pure functions.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "calib/session/session_events.hpp"

namespace calib::service {

nlohmann::json outcome_json(const session::DeviceOutcome& o);
nlohmann::json event_json(const std::string& session_id, const session::SessionEvent& e);

}  // namespace calib::service
