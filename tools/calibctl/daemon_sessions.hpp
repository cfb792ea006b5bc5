// SPDX-License-Identifier: MIT
// calibctl's session commands: `sessions` (ListSessions as a table or JSON) and the control
// of a running session — `abort`, `skip`, `redo`, `confirm` — through io.calibd's Abort,
// SkipPose, RedoPose and ConfirmPose. POSE arguments are 1-based, as calibctl prints poses
// ("Pose 3 of 12"); the wire's pose_index is 0-based.
#pragma once

#include <optional>
#include <string>

namespace calib::calibctl {

struct SessionsArgs {
  std::string socket;
  std::string state;  // empty: every state
  int limit = 20;
  bool json = false;
};
int cmd_sessions(const SessionsArgs& args);

enum class SessionAction { kAbort, kSkip, kRedo, kConfirm };
// pose: 1-based, or none (skip: the prompted pose; redo: the pose collected last; confirm:
// whichever pending pose the fixture is in).
int cmd_session_action(const std::string& socket, SessionAction action, const std::string& session,
                       std::optional<int> pose, bool json);

}  // namespace calib::calibctl
