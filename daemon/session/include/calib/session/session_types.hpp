// SPDX-License-Identifier: MIT
// Session vocabulary shared by the FSM, the store and the io.calibd service: states (their
// names cross the socket and the store, so they are append-only), options and outcomes.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "calib/flash/board_fit.hpp"
#include "calib/result.hpp"
#include "calib/session/pose_plan.hpp"
#include "calib/solver/types.hpp"

namespace calib::session {

enum class SessionState {
  kStarting,
  kWaitingStill,
  kCollecting,
  kSolving,
  kWriting,
  kVerifying,
  kDone,
  kAborted,
  kPaused,
  kFailed,
};

std::string_view state_name(SessionState s) noexcept;  // "waiting_still", ...
Result<SessionState> parse_state(std::string_view name);
bool is_terminal(SessionState s) noexcept;  // done, aborted, failed

struct Thresholds {
  double still_factor = 3.0;           // k in "block σ ≤ k·σ̂"
  double still_threshold_mps2 = 0.05;  // ceiling on the block σ (per axis), m/s²
  // how far the ceiling may rise for a resting device whose measured noise is above it
  // (still_factor · σ ≤ this, m/s²); above it the device is too_noisy
  double still_threshold_max_mps2 = 0.4;
  double still_s = 0.5;  // a pose is accepted after this much still time
  double pose_tolerance_deg = 15.0;
  double pose_timeout_s = 0.0;  // 0: no not_still_timeout retries
};

struct SessionOptions {
  std::string plan_name = "12";  // "6", "12", "18", "26", "custom"
  PosePlan plan;
  std::string model_text = "m9";  // as requested, e.g. "m9+t"
  std::string method_text = "autocal";
  solver::SolveOptions solve;  // model, method, g, +t
  Thresholds thresholds;
  double collect_s = 2.0;
  bool write = false;
  bool verify = true;
  double verify_s = 1.0;           // still calibrated output averaged for verification
  double verify_timeout_s = 20.0;  // to get that window
  double block_s = 0.1;            // still-detector block
  double drift_k = 6.0;            // a block whose mean moved > k·σ restarts the collection
  std::uint32_t uid = 0;           // who started it: the owner (rights, flash audit trail)
  bool detach = false;             // survives the close of the connection that started it
  double idle_timeout_s = 600.0;   // no progress for this long while collecting → aborted
};

// JSON form and validation: options_codec.hpp.

struct DeviceOutcome {
  std::string id;
  std::string serial;
  std::optional<solver::CalibrationResult> result;
  bool written = false;
  bool verified = false;
  std::optional<std::uint32_t> generation;
  std::optional<std::uint32_t> previous_generation;
  std::optional<std::string> error;
  bool final = false;
  double verify_error_mps2 = 0.0;
  double verify_tolerance_mps2 = 0.0;
  std::optional<flash::BoardFitReport> board_fit;  // the board's own fit was written (board_fit.hpp)
};

}  // namespace calib::session
