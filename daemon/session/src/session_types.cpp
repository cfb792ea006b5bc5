// SPDX-License-Identifier: MIT
// State names of sessions (they cross the socket and the store).
#include "calib/session/session_types.hpp"

#include <array>
#include <utility>

namespace calib::session {
namespace {
constexpr std::array<std::pair<SessionState, std::string_view>, 10> kStates = {{
    {SessionState::kStarting, "starting"},
    {SessionState::kWaitingStill, "waiting_still"},
    {SessionState::kCollecting, "collecting"},
    {SessionState::kSolving, "solving"},
    {SessionState::kWriting, "writing"},
    {SessionState::kVerifying, "verifying"},
    {SessionState::kDone, "done"},
    {SessionState::kAborted, "aborted"},
    {SessionState::kPaused, "paused"},
    {SessionState::kFailed, "failed"},
}};
}  // namespace

std::string_view state_name(SessionState s) noexcept {
  for (const auto& [st, name] : kStates) {
    if (st == s) return name;
  }
  return "failed";
}

Result<SessionState> parse_state(std::string_view name) {
  for (const auto& [st, n] : kStates) {
    if (n == name) return st;
  }
  return fail(ErrorCode::kInvalidArgument, "unknown session state: " + std::string(name));
}

bool is_terminal(SessionState s) noexcept {
  return s == SessionState::kDone || s == SessionState::kAborted || s == SessionState::kFailed;
}

}  // namespace calib::session
