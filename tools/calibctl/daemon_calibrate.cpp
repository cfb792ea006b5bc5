// SPDX-License-Identifier: MIT
// `calibctl calibrate`: starts a session, follows its events, shows the operator what to
// do (or drives a rig with --rig), and prints the outcome (table, or one JSON object).
//
// Two connections: one streams Subscribe (varlink answers calls on one connection in
// order, so a stream occupies it), the other sends StartSession / Abort / GetResult.
// Ctrl-C asks the daemon to abort the session and waits for its end; a second Ctrl-C
// leaves at once (the session keeps running in the daemon: see `calibctl watch`).
#include <fmt/format.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <iostream>

#include "daemon_common.hpp"
#include "daemon_rig.hpp"
#include "ui_args.hpp"
#include "ui_events.hpp"
#include "ui_render.hpp"

namespace calib::calibctl {
namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

std::atomic<int> g_interrupts{0};
void on_sigint(int) {
  g_interrupts.fetch_add(1);
}

constexpr int kPollMs = 250;
constexpr double kRigMinMoveS = 0.2;
// Below this angle the rig is considered to be in the requested pose already.
constexpr double kRigNoMoveDeg = 0.5;

std::array<double, 3> vec3(const json& j) {
  std::array<double, 3> v{0, 0, 1};
  if (j.is_array() && j.size() == 3) {
    for (std::size_t i = 0; i < 3; ++i) v[i] = j[i].is_number() ? j[i].get<double>() : 0.0;
  }
  return v;
}

double angle_deg(const std::array<double, 3>& a, const std::array<double, 3>& b) {
  const double na = std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
  const double nb = std::sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2]);
  if (na == 0 || nb == 0) return 180.0;
  const double c = (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) / (na * nb);
  return std::acos(std::clamp(c, -1.0, 1.0)) * 180.0 / M_PI;
}

std::string ask_tty(const std::string& question) {
  std::fprintf(stderr, "%s", question.c_str());
  std::string line;
  std::getline(std::cin, line);
  return line;
}

// Drives the rig: one move per new target, re-sent after retries that mean "not there".
class RigDriver {
 public:
  RigDriver(RigClient rig, double speed_dps) : rig_(std::move(rig)), speed_dps_(speed_dps) {}

  // Learns where the rig is, so the first move is timed by its real angle (and skipped
  // when the fixture is already in the first requested pose).
  Result<void> query_position() {
    auto status = rig_.request({{"cmd", "status"}});
    if (!status) return std::unexpected(status.error());
    if (status->contains("gravity")) {
      current_ = vec3((*status)["gravity"]);
      have_target_ = true;
    }
    return {};
  }

  Result<void> on_event(const json& ev, bool verbose) {
    const std::string type = ev.value("type", "");
    if (type == "prompt") {
      target_ = vec3(ev.value("prompt", json::object()).value("target_gravity", json()));
      return move(verbose);
    }
    if (type == "retry" && have_target_) {
      const std::string reason = ev.value("retry", json::object()).value("reason", "");
      if (reason == "off_plan" || reason == "not_still_timeout" || reason == "already_done") {
        return move(verbose);
      }
    }
    return {};
  }
  double move_total_s() const { return move_total_s_; }
  double commanded_total_s() const { return commanded_total_s_; }
  int moves() const { return moves_; }

 private:
  Result<void> move(bool verbose) {
    const double angle = have_target_ ? angle_deg(current_, target_) : 180.0;
    if (angle < kRigNoMoveDeg) return {};  // already there (e.g. the first pose)
    const double duration = rig_move_duration_s(angle, speed_dps_, kRigMinMoveS);
    auto settled = rig_.move_and_settle(target_, duration);
    if (!settled) return std::unexpected(settled.error());
    ++moves_;
    move_total_s_ += *settled;
    commanded_total_s_ += duration;
    current_ = target_;
    have_target_ = true;
    if (verbose)
      std::fprintf(stdout, "  rig: moved to [%+.3f %+.3f %+.3f] in %.2f s\n", target_[0], target_[1], target_[2],
                   *settled);
    return {};
  }

  RigClient rig_;
  double speed_dps_;
  std::array<double, 3> target_{0, 0, 1};
  std::array<double, 3> current_{0, 0, 1};
  bool have_target_ = false;
  double move_total_s_ = 0.0;
  double commanded_total_s_ = 0.0;
  int moves_ = 0;
};

json start_parameters(const CalibrateArgs& a, const json& plan) {
  json p{{"devices", a.devices}, {"plan", plan.at("plan")}};
  if (plan.contains("poses")) p["poses"] = plan["poses"];
  if (!a.model.empty()) p["model"] = a.model;
  if (!a.method.empty()) p["method"] = a.method;
  if (a.g_mps2) p["g_mps2"] = *a.g_mps2;
  if (a.tolerance_mg) p["tolerance_mg"] = *a.tolerance_mg;
  if (a.collect_s) p["collect_s"] = *a.collect_s;
  if (a.pose_tolerance_deg) p["thresholds"] = {{"pose_tolerance_deg", *a.pose_tolerance_deg}};
  p["write"] = a.write;
  p["verify"] = !a.no_verify;
  return p;
}

}  // namespace

int run_calibrate(const CalibrateArgs& args) {
  auto plan = parse_plan_argument(args.plan);
  if (!plan) {
    std::fprintf(stderr, "calibctl: %s\n", plan.error().message.c_str());
    return kExitUsage;
  }
  std::optional<RigDriver> rig;
  if (!args.rig.empty()) {
    auto path = parse_rig_spec(args.rig);
    if (!path) {
      std::fprintf(stderr, "calibctl: %s\n", path.error().message.c_str());
      return kExitUsage;
    }
    auto client = RigClient::connect(*path);
    if (!client) {
      std::fprintf(stderr, "calibctl: %s\n", client.error().message.c_str());
      return kExitFailed;
    }
    rig.emplace(std::move(*client), args.rig_speed_dps);
    if (auto where = rig->query_position(); !where) {
      std::fprintf(stderr, "calibctl: rig: %s\n", where.error().message.c_str());
      return kExitFailed;
    }
  }
  if (args.write) {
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

  auto commands = connect_daemon(args.socket);
  if (!commands) return kExitFailed;
  auto events = connect_daemon(args.socket);
  if (!events) return kExitFailed;

  const auto t0 = Clock::now();
  auto started = call_daemon(*commands, "io.calibd.StartSession", start_parameters(args, *plan));
  if (!started) return kExitFailed;
  const std::string session = started->value("session", "");
  const bool human = !args.json;
  const bool tty = human && ::isatty(STDOUT_FILENO) != 0;
  if (human) {
    std::printf("session %s: %d poses on %zu device(s)%s\n", session.c_str(), started->value("pose_count", 0),
                args.devices.size(), rig ? " (automated rig)" : "");
  }
  if (auto sent = events->send("io.calibd.Subscribe", {{"session", session}}, /*more=*/true); !sent) {
    std::fprintf(stderr, "calibctl: %s\n", sent.error().message.c_str());
    return kExitFailed;
  }

  std::signal(SIGINT, on_sigint);
  EventPrinter printer(stdout, tty);
  bool abort_sent = false;
  int exit_code = kExitOk;
  for (;;) {
    if (g_interrupts.load() >= 2) {
      std::fprintf(stderr, "\ncalibctl: left session %s running in calibd\n", session.c_str());
      return kExitFailed;
    }
    if (g_interrupts.load() == 1 && !abort_sent) {
      abort_sent = true;
      printer.end_bar();
      std::fprintf(stderr, "calibctl: aborting session %s (Ctrl-C again to leave it running)\n", session.c_str());
      (void)call_daemon(*commands, "io.calibd.Abort", {{"session", session}}, 10000);
    }
    auto msg = events->receive(kPollMs);
    if (!msg) {
      if (msg.error().code == ErrorCode::kTimeout) continue;
      printer.end_bar();
      std::fprintf(stderr, "calibctl: event stream: %s\n", msg.error().message.c_str());
      return kExitFailed;
    }
    if (!msg->error.empty()) {
      printer.end_bar();
      std::fprintf(stderr, "calibctl: %s\n", describe_error(msg->error, msg->parameters).c_str());
      return kExitFailed;
    }
    const json& ev = msg->parameters.contains("event") ? msg->parameters["event"] : msg->parameters;
    if (human) printer.on_event(ev);
    if (rig && !abort_sent) {
      if (auto moved = rig->on_event(ev, false); !moved) {
        printer.end_bar();
        std::fprintf(stderr, "calibctl: rig: %s; aborting\n", moved.error().message.c_str());
        (void)call_daemon(*commands, "io.calibd.Abort", {{"session", session}}, 10000);
        abort_sent = true;
        exit_code = kExitFailed;
      }
    }
    if (!msg->continues) break;
  }
  printer.end_bar();
  const double local_wall_s = std::chrono::duration<double>(Clock::now() - t0).count();

  auto result = call_daemon(*commands, "io.calibd.GetResult", {{"session", session}});
  if (!result) return kExitFailed;
  const json wall = result->value("wall_s", json());
  json out{{"session", session},
           {"state", result->value("state", "")},
           {"wall_s", wall.is_number() ? wall.get<double>() : local_wall_s},
           {"devices", json::array()}};
  if (rig) {
    out["rig_move_s"] = rig->move_total_s();  // measured: move command → settled
    out["rig_commanded_move_s"] = rig->commanded_total_s();
    out["rig_moves"] = rig->moves();
  }
  for (const auto& d : result->value("devices", json::array())) {
    json entry{{"id", d.value("id", "")},
               {"serial", d.value("serial", "")},
               {"result", d.value("result", json())},
               {"written", d.value("written", false)},
               {"verified", d.value("verified", false)},
               {"generation", d.value("generation", json())},
               {"error", d.value("error", json())}};
    for (const auto& [k, v] : d.items()) {
      if (!entry.contains(k)) entry[k] = v;
    }
    if (!entry["error"].is_null()) exit_code = kExitFailed;
    if (!entry["result"].is_object() || !entry["result"].value("accepted", false)) exit_code = kExitFailed;
    out["devices"].push_back(std::move(entry));
  }
  if (out["state"] != "done") exit_code = kExitFailed;
  if (args.json) {
    std::printf("%s\n", out.dump(2).c_str());
  } else {
    std::printf("\nsession %s %s in %.1f s\n", session.c_str(), out["state"].get<std::string>().c_str(),
                out["wall_s"].get<double>());
    for (const auto& d : out["devices"]) std::printf("%s", render_outcome(d).c_str());
  }
  return exit_code;
}

}  // namespace calib::calibctl
