// SPDX-License-Identifier: MIT
// `calibctl watch [SESSION]`: follows a session's event stream (the newest running
// session when none is given) until it finishes; human lines ending with the result table,
// or one JSON event per line.
#include <unistd.h>

#include <cstdio>

#include "daemon_common.hpp"
#include "daemon_follow.hpp"
#include "ui_events.hpp"

namespace calib::calibctl {

int run_watch(const std::string& socket, const std::string& session_arg, bool json_mode) {
  using nlohmann::json;
  auto client = connect_daemon(socket);
  if (!client) return kExitFailed;
  std::string session = session_arg;
  if (session.empty()) {
    auto list = call_daemon(*client, "io.calibd.ListSessions", {{"limit", 100}});
    if (!list) return kExitFailed;
    for (const auto& s : list->value("sessions", json::array())) {
      const std::string state = s.value("state", "");
      if (state != "done" && state != "aborted" && state != "failed") {
        session = s.value("session", "");
        break;
      }
    }
    if (session.empty()) {
      std::fprintf(stderr, "calibctl: no running session (give a SESSION to replay a finished one)\n");
      return kExitFailed;
    }
  }
  if (auto sent = client->send("io.calibd.Subscribe", {{"session", session}}, /*more=*/true); !sent) {
    std::fprintf(stderr, "calibctl: %s\n", sent.error().message.c_str());
    return kExitFailed;
  }
  EventPrinter printer(stdout, !json_mode && ::isatty(STDOUT_FILENO) != 0);
  if (!json_mode) std::printf("watching session %s\n", session.c_str());
  for (;;) {
    auto msg = client->receive(-1);
    if (!msg) {
      printer.end_bar();
      std::fprintf(stderr, "calibctl: %s\n", msg.error().message.c_str());
      return kExitFailed;
    }
    if (!msg->error.empty()) {
      printer.end_bar();
      std::fprintf(stderr, "calibctl: %s\n", describe_error(msg->error, msg->parameters).c_str());
      return kExitFailed;
    }
    const json ev = msg->parameters.value("event", msg->parameters);
    if (json_mode) {
      std::printf("%s\n", ev.dump().c_str());
      std::fflush(stdout);
    } else {
      printer.on_event(ev);
    }
    if (!msg->continues) break;
  }
  printer.end_bar();
  // The stream has ended, so the connection is free for the outcome; watch only observes,
  // so the session's verdict does not change its exit status.
  if (!json_mode) (void)print_session_outcome(*client, session, false, 0.0, nullptr);
  return kExitOk;
}

}  // namespace calib::calibctl
