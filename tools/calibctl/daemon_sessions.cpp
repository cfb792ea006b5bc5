// SPDX-License-Identifier: MIT
// calibctl sessions / abort / skip / redo / confirm (see daemon_sessions.hpp).
#include "daemon_sessions.hpp"

#include <fmt/format.h>

#include <cstdio>

#include "daemon_common.hpp"
#include "report_html.hpp"

namespace calib::calibctl {
namespace {

using nlohmann::json;

std::string text_of(const json& j) {
  if (j.is_null()) return "-";
  return j.is_string() ? j.get<std::string>() : j.dump();
}

}  // namespace

int cmd_sessions(const SessionsArgs& a) {
  auto client = connect_daemon(a.socket);
  if (!client) return kExitFailed;
  json params{{"limit", a.limit}};
  if (!a.state.empty()) params["state"] = a.state;
  auto reply = call_daemon(*client, "io.calibd.ListSessions", params);
  if (!reply) return kExitFailed;
  const json sessions = reply->value("sessions", json::array());
  if (a.json) {
    std::printf("%s\n", sessions.dump(2).c_str());
    return kExitOk;
  }
  std::printf("%-22s %-13s %-7s %-6s %-9s %-21s %-20s %s\n", "SESSION", "STATE", "POSES", "OWNER", "DETACHED",
              "CREATED", "REASON", "DEVICES");
  for (const auto& s : sessions) {
    std::string devices;
    for (const auto& d : s.value("devices", json::array())) devices += (devices.empty() ? "" : ",") + text_of(d);
    const std::string poses = fmt::format("{}/{}", s.value("poses_done", 0), s.value("pose_count", 0));
    std::printf("%-22s %-13s %-7s %-6s %-9s %-21s %-20s %s\n", s.value("session", "").c_str(),
                s.value("state", "").c_str(), poses.c_str(), text_of(s.value("owner_uid", json())).c_str(),
                s.value("detach", false) ? "yes" : "no", report::utc_time(s.value("created_s", 0.0)).c_str(),
                text_of(s.value("abort_reason", json())).c_str(), devices.c_str());
  }
  return kExitOk;
}

int cmd_session_action(const std::string& socket, SessionAction action, const std::string& session,
                       std::optional<int> pose, bool as_json) {
  auto client = connect_daemon(socket);
  if (!client) return kExitFailed;
  json params{{"session", session}};
  if (pose) params["pose_index"] = *pose - 1;
  const char* method = action == SessionAction::kAbort  ? "io.calibd.Abort"
                       : action == SessionAction::kSkip ? "io.calibd.SkipPose"
                       : action == SessionAction::kRedo ? "io.calibd.RedoPose"
                                                        : "io.calibd.ConfirmPose";
  auto reply = call_daemon(*client, method, params);
  if (!reply) return kExitFailed;
  if (as_json) {
    json out = *reply;
    out["session"] = session;
    std::printf("%s\n", out.dump(2).c_str());
    return kExitOk;
  }
  const json index = reply->value("pose_index", json());
  const std::string which = index.is_number_integer() ? fmt::format("pose {}", index.get<int>() + 1)
                            : pose                    ? fmt::format("pose {}", *pose)
                                                      : std::string("the pose");
  switch (action) {
    case SessionAction::kAbort:
      std::printf("session %s aborted\n", session.c_str());
      break;
    case SessionAction::kSkip:
      std::printf("session %s: %s skipped\n", session.c_str(), which.c_str());
      break;
    case SessionAction::kRedo:
      std::printf("session %s: %s will be collected again\n", session.c_str(), which.c_str());
      break;
    case SessionAction::kConfirm:
      std::printf("session %s: collecting %s\n", session.c_str(), pose ? which.c_str() : "the pose the fixture is in");
      break;
  }
  return kExitOk;
}

}  // namespace calib::calibctl
