// SPDX-License-Identifier: MIT
// `calibctl calibrate`: starts a session, follows its events, shows the operator what to
// do (or drives a rig with --rig), and prints the outcome (table, or one JSON object).
//
// Two connections: one streams Subscribe (varlink answers calls on one connection in
// order, so a stream occupies it), the other sends StartSession / Abort / GetResult and
// owns the session: calibd aborts the session when it closes, unless --detach. Signals:
// daemon_follow.hpp.
#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <iostream>

#include "daemon_common.hpp"
#include "daemon_follow.hpp"
#include "ui_args.hpp"

namespace calib::calibctl {
namespace {

using nlohmann::json;

std::string ask_tty(const std::string& question) {
  std::fprintf(stderr, "%s", question.c_str());
  std::string line;
  std::getline(std::cin, line);
  return line;
}

json start_parameters(const CalibrateArgs& a, const json& plan) {
  json p{{"devices", a.devices}, {"plan", plan.at("plan")}};
  if (plan.contains("poses")) p["poses"] = plan["poses"];
  if (!a.model.empty()) p["model"] = a.model;
  if (!a.method.empty()) p["method"] = a.method;
  if (a.g_mps2) p["g_mps2"] = *a.g_mps2;
  if (a.latitude_deg) p["latitude_deg"] = *a.latitude_deg;
  if (a.height_m) p["height_m"] = *a.height_m;
  if (a.tolerance_mg) p["tolerance_mg"] = *a.tolerance_mg;
  if (a.collect_s) p["collect_s"] = *a.collect_s;
  if (a.idle_timeout_s) p["idle_timeout_s"] = *a.idle_timeout_s;
  if (a.pose_tolerance_deg) p["thresholds"] = {{"pose_tolerance_deg", *a.pose_tolerance_deg}};
  p["write"] = a.write;
  p["verify"] = !a.no_verify;
  if (a.detach) p["detach"] = true;
  return p;
}

// CheckSession (an older calibd without it: nothing to check, StartSession checks); false
// when the daemon refuses the request, with the reason printed.
bool check_start(VarlinkClient& commands, const json& parameters) {
  auto reply = commands.call("io.calibd.CheckSession", parameters, 10000);
  if (!reply) {
    std::fprintf(stderr, "calibctl: io.calibd.CheckSession: %s\n", reply.error().message.c_str());
    return false;
  }
  if (reply->error == "org.varlink.service.MethodNotFound") return true;
  if (!reply->error.empty()) {
    std::fprintf(stderr, "calibctl: %s\n", describe_error(reply->error, reply->parameters).c_str());
    return false;
  }
  return true;
}

}  // namespace

int run_calibrate(const CalibrateArgs& args) {
  auto plan = parse_plan_argument(args.plan);
  if (!plan) {
    std::fprintf(stderr, "calibctl: %s\n", plan.error().message.c_str());
    return kExitUsage;
  }
  auto rig = connect_rig(args.rig, args.rig_speed_dps);
  if (rig.exit_code != kExitOk) return rig.exit_code;
  auto commands = connect_daemon(args.socket);
  if (!commands) return kExitFailed;
  if (args.write) {
    // The daemon's checks first: no question about a write that would be refused anyway.
    if (!check_start(*commands, start_parameters(args, *plan))) return kExitFailed;
    const auto consent = confirm_write(
        args.yes, ::isatty(STDIN_FILENO) != 0,
        fmt::format("Write the accepted calibration to the flash of {} device(s)?", args.devices.size()), ask_tty);
    if (consent == WriteConsent::kNoTty) {
      std::fprintf(stderr, "calibctl: --write needs confirmation: pass --yes when not on a terminal\n");
      return kExitUsage;
    }
    if (consent == WriteConsent::kDeclined) {
      std::fprintf(stderr, "calibctl: not started\n");
      return kExitFailed;
    }
  }

  auto events = connect_daemon(args.socket);
  if (!events) return kExitFailed;

  // Before the session exists, so no signal can leave it without its abort.
  install_follow_signals();
  auto started = call_daemon(*commands, "io.calibd.StartSession", start_parameters(args, *plan));
  if (!started) return kExitFailed;
  if (!args.json) {
    for (const auto& w : started->value("warnings", json::array())) {
      if (w.is_string()) std::fprintf(stderr, "calibctl: warning: %s\n", w.get<std::string>().c_str());
    }
  }
  FollowOptions follow;
  follow.session = started->value("session", "");
  follow.json = args.json;
  follow.owner = true;
  follow.detached = args.detach;
  follow.rig = rig.rig ? &*rig.rig : nullptr;
  follow.header = fmt::format("session {}: {} poses on {} device(s){}{}", follow.session,
                              started->value("pose_count", 0), args.devices.size(), rig.rig ? " (automated rig)" : "",
                              args.detach ? " (detached: calibctl attach " + follow.session + ")" : "");
  if (auto sent = events->send("io.calibd.Subscribe", {{"session", follow.session}}, /*more=*/true); !sent) {
    std::fprintf(stderr, "calibctl: %s\n", sent.error().message.c_str());
    return kExitFailed;
  }
  return follow_session(*commands, *events, follow);
}

int run_attach(const AttachArgs& args) {
  auto rig = connect_rig(args.rig, args.rig_speed_dps);
  if (rig.exit_code != kExitOk) return rig.exit_code;
  auto commands = connect_daemon(args.socket);
  if (!commands) return kExitFailed;
  auto events = connect_daemon(args.socket);
  if (!events) return kExitFailed;
  install_follow_signals();
  auto found = call_daemon(*commands, "io.calibd.GetResult", {{"session", args.session}});
  if (!found) return kExitFailed;
  FollowOptions follow;
  follow.session = args.session;
  follow.json = args.json;
  follow.rig = rig.rig ? &*rig.rig : nullptr;
  follow.header = fmt::format("attached to session {} ({})", args.session, found->value("state", "?"));
  follow.rig_follows_first_prompt = true;
  // From the latest event on: what is on screen now, not the session's history.
  std::int64_t from_seq = 0;
  if (auto latest = commands->call("io.calibd.Subscribe", {{"session", args.session}}, 10000);
      latest && latest->error.empty()) {
    from_seq = std::max<std::int64_t>(0, latest->parameters.value("event", json::object()).value("seq", 0) - 1);
  }
  if (auto sent = events->send("io.calibd.Subscribe", {{"session", args.session}, {"from_seq", from_seq}},
                               /*more=*/true);
      !sent) {
    std::fprintf(stderr, "calibctl: %s\n", sent.error().message.c_str());
    return kExitFailed;
  }
  return follow_session(*commands, *events, follow);
}

}  // namespace calib::calibctl
