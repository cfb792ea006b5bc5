// SPDX-License-Identifier: MIT
// How the commit flow and the lost-record restore name a device's records and errors in
// outcomes and audit rows (one wording for both).
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "calib/drivers/calibration.hpp"
#include "calib/result.hpp"

namespace calib::flash::detail {

inline std::string error_text(const Error& e) {
  return std::string(error_code_name(e.code)) + ": " + e.message;
}

inline std::string generation_text(std::optional<std::uint32_t> g) {
  return g ? "generation " + std::to_string(*g) : std::string("the empty state (no calibration)");
}

inline std::optional<std::uint32_t> active_of(const drivers::CalibrationState& st) {
  return st.has_calibration ? std::optional<std::uint32_t>(st.generation) : std::nullopt;
}

}  // namespace calib::flash::detail
