// SPDX-License-Identifier: MIT
// Texts and generations of device records, shared by the commit flow and the lost-record
// restore (one definition: both sources share a unity batch).
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "calib/flash/commit_target.hpp"

namespace calib::flash {

inline std::string error_text(const Error& e) {
  return std::string(error_code_name(e.code)) + ": " + e.message;
}

// "generation N", or the empty state when there is no record.
inline std::string generation_text(std::optional<std::uint32_t> g) {
  return g ? "generation " + std::to_string(*g) : std::string("the empty state (no calibration)");
}

// The generation a device applies, if it has a record.
inline std::optional<std::uint32_t> active_of(const drivers::CalibrationState& st) {
  return st.has_calibration ? std::optional<std::uint32_t>(st.generation) : std::nullopt;
}

}  // namespace calib::flash
