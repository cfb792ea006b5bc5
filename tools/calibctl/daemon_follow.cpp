// SPDX-License-Identifier: MIT
// Following a session: events, rig, signals and the final outcome (see daemon_follow.hpp).
#include "daemon_follow.hpp"

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>

#include "daemon_common.hpp"
#include "ui_args.hpp"
#include "ui_events.hpp"
#include "ui_render.hpp"

namespace calib::calibctl {
namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

std::atomic<int> g_signal{0};  // the first signal received
std::atomic<int> g_signals{0};
void on_signal(int sig) {
  int none = 0;
  g_signal.compare_exchange_strong(none, sig);
  g_signals.fetch_add(1);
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

int signal_status(int sig) {
  return 128 + sig;
}

}  // namespace

Result<void> RigDriver::query_position() {
  auto status = rig_.request({{"cmd", "status"}});
  if (!status) return std::unexpected(status.error());
  if (status->contains("gravity")) {
    current_ = vec3((*status)["gravity"]);
    have_target_ = true;
  }
  return {};
}

Result<void> RigDriver::on_event(const json& ev) {
  const std::string type = ev.value("type", "");
  if (type == "prompt") {
    const json prompt = ev.value("prompt", json::object());
    const json matched = prompt.value("matched_pose_index", json());
    // The daemon already collects this pose where the fixture rests (finding 4 of issue 12):
    // the fixture is there, so no move.
    if (matched.is_number() && matched == prompt.value("pose_index", json())) return {};
    target_ = vec3(prompt.value("target_gravity", json()));
    return move();
  }
  if (type == "retry" && have_target_) {
    const std::string reason = ev.value("retry", json::object()).value("reason", "");
    if (reason == "off_plan" || reason == "not_still_timeout" || reason == "already_done") return move();
  }
  return {};
}

Result<void> RigDriver::move() {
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
  return {};
}

RigSetup connect_rig(const std::string& spec, double speed_dps) {
  RigSetup out;
  if (spec.empty()) return out;
  auto path = parse_rig_spec(spec);
  if (!path) {
    std::fprintf(stderr, "calibctl: %s\n", path.error().message.c_str());
    out.exit_code = kExitUsage;
    return out;
  }
  auto client = RigClient::connect(*path);
  if (!client) {
    std::fprintf(stderr, "calibctl: %s\n", client.error().message.c_str());
    out.exit_code = kExitFailed;
    return out;
  }
  out.rig.emplace(std::move(*client), speed_dps);
  if (auto where = out.rig->query_position(); !where) {
    std::fprintf(stderr, "calibctl: rig: %s\n", where.error().message.c_str());
    out.rig.reset();
    out.exit_code = kExitFailed;
  }
  return out;
}

void install_follow_signals() {
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;  // no SA_RESTART: a blocking poll returns EINTR and the loop looks at the flag
  for (int sig : {SIGINT, SIGTERM, SIGHUP}) ::sigaction(sig, &sa, nullptr);
  std::signal(SIGPIPE, SIG_IGN);  // a closed terminal or pipe must not kill us before the abort
}

int print_session_outcome(VarlinkClient& client, const std::string& session, bool json_mode, double local_wall_s,
                          const RigDriver* rig) {
  auto result = call_daemon(client, "io.calibd.GetResult", {{"session", session}});
  if (!result) return kExitFailed;
  const json wall = result->value("wall_s", json());
  json out{{"session", session},
           {"state", result->value("state", "")},
           {"wall_s", wall.is_number() ? wall.get<double>() : local_wall_s},
           {"devices", json::array()}};
  if (result->contains("abort_reason")) out["abort_reason"] = (*result)["abort_reason"];
  if (rig != nullptr) {
    out["rig_move_s"] = rig->move_total_s();  // measured: move command → settled
    out["rig_commanded_move_s"] = rig->commanded_total_s();
    out["rig_moves"] = rig->moves();
  }
  int exit_code = kExitOk;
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
  if (json_mode) {
    std::printf("%s\n", out.dump(2).c_str());
  } else {
    const json reason = out.value("abort_reason", json());
    std::printf("\nsession %s %s%s in %.1f s\n", session.c_str(), out["state"].get<std::string>().c_str(),
                reason.is_string() ? (" (" + reason.get<std::string>() + ")").c_str() : "",
                out["wall_s"].get<double>());
    for (const auto& d : out["devices"]) std::printf("%s", render_outcome(d).c_str());
  }
  std::fflush(stdout);
  return exit_code;
}

int follow_session(VarlinkClient& commands, VarlinkClient& events, const FollowOptions& o) {
  const auto t0 = Clock::now();
  const bool human = !o.json;
  EventPrinter printer(stdout, human && ::isatty(STDOUT_FILENO) != 0);
  if (human && !o.header.empty()) std::printf("%s\n", o.header.c_str());
  bool abort_sent = false;
  std::optional<Clock::time_point> abort_deadline;
  int exit_code = kExitOk;
  const bool aborts_on_signal = o.owner && !o.detached;
  bool rig_needs_target = o.rig_follows_first_prompt;
  for (;;) {
    const int sig = g_signal.load();
    if (sig != 0 &&
        (!aborts_on_signal || g_signals.load() >= 2 || (abort_deadline && Clock::now() > *abort_deadline))) {
      printer.end_bar();
      if (aborts_on_signal) {
        std::fprintf(stderr, "calibctl: left session %s; calibd aborts it as its connection closes\n",
                     o.session.c_str());
      } else {
        std::fprintf(stderr, "calibctl: detached; session %s keeps running in calibd (calibctl attach %s)\n",
                     o.session.c_str(), o.session.c_str());
      }
      return signal_status(sig);
    }
    if (sig != 0 && !abort_sent) {
      abort_sent = true;
      abort_deadline =
          Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(kAbortWaitS));
      printer.end_bar();
      std::fprintf(stderr, "calibctl: %s: aborting session %s (again to leave at once)\n", strsignal(sig),
                   o.session.c_str());
      (void)call_daemon(commands, "io.calibd.Abort", {{"session", o.session}}, 10000);
    }
    auto msg = events.receive(kPollMs);
    if (!msg) {
      if (msg.error().code == ErrorCode::kTimeout) continue;
      printer.end_bar();
      std::fprintf(stderr, "calibctl: event stream: %s\n", msg.error().message.c_str());
      return sig != 0 ? signal_status(sig) : kExitFailed;
    }
    if (!msg->error.empty()) {
      printer.end_bar();
      std::fprintf(stderr, "calibctl: %s\n", describe_error(msg->error, msg->parameters).c_str());
      return kExitFailed;
    }
    const json& ev = msg->parameters.contains("event") ? msg->parameters["event"] : msg->parameters;
    if (human) printer.on_event(ev);
    if (o.rig != nullptr && !abort_sent) {
      json rig_event = ev;
      if (rig_needs_target && ev.contains("prompt") && ev["prompt"].is_object()) {
        rig_event = {{"type", "prompt"}, {"prompt", ev["prompt"]}};
        rig_needs_target = false;
      }
      if (auto moved = o.rig->on_event(rig_event); !moved) {
        printer.end_bar();
        std::fprintf(stderr, "calibctl: rig: %s; aborting\n", moved.error().message.c_str());
        (void)call_daemon(commands, "io.calibd.Abort", {{"session", o.session}}, 10000);
        abort_sent = true;
        exit_code = kExitFailed;
      }
    }
    if (!msg->continues) break;
  }
  printer.end_bar();
  const double local_wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
  const int outcome = print_session_outcome(commands, o.session, o.json, local_wall_s, o.rig);
  if (const int sig = g_signal.load(); sig != 0) return signal_status(sig);
  return exit_code != kExitOk ? exit_code : outcome;
}

}  // namespace calib::calibctl
