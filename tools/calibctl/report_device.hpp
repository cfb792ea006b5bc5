// SPDX-License-Identifier: MIT
// One device's part of the report page (report_html.hpp): verdict with reasons and warnings,
// parameters ± 1σ beside the Cramér–Rao bound, the pose plots, the flash generations and the
// drift of each parameter over the device's sessions.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

namespace calib::calibctl::report {

// outcome: the device's DeviceOutcome; history: its DeviceHistory reply (null: unknown);
// export_doc: the session's Export document.
std::string device_section(const nlohmann::json& outcome, const nlohmann::json& history,
                           const nlohmann::json& export_doc);

// Value with 8 significant digits, 1σ/bounds with 3; "—" for null / non-finite.
std::string value_text(const nlohmann::json& v);
std::string sigma_text(const nlohmann::json& v);
// A field of an object as text: strings as they are, other values as JSON, "" when absent or null.
std::string field_text(const nlohmann::json& j, const char* key);

}  // namespace calib::calibctl::report
