// SPDX-License-Identifier: MIT
// calibctl's daemon commands: registration of devices, calibrate, attach, device-info,
// write, watch, result, export, sessions, abort, skip, redo, confirm, and the short
// request/reply ones. calibrate/attach, watch and the session commands live in
// daemon_calibrate.cpp, daemon_watch.cpp and daemon_sessions.cpp.
#include <fmt/format.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>

#include "commands.hpp"
#include "daemon_common.hpp"
#include "daemon_sessions.hpp"
#include "ui_args.hpp"
#include "ui_render.hpp"

namespace calib::calibctl {
namespace {

using nlohmann::json;

void print_json(const json& j) {
  std::printf("%s\n", j.dump(2).c_str());
}

int cmd_devices(const std::string& socket, bool as_json) {
  auto client = connect_daemon(socket);
  if (!client) return kExitFailed;
  auto reply = call_daemon(*client, "io.calibd.ListDevices", json::object());
  if (!reply) return kExitFailed;
  const json devices = reply->value("devices", json::array());
  if (as_json) {
    print_json(devices);
    return kExitOk;
  }
  std::printf("%-28s %-14s %-12s %-10s %10s %6s %6s %6s\n", "ID", "SERIAL", "FAMILY", "STATE", "SAMPLES", "GAPS",
              "OVERRUN", "REJECT");
  for (const auto& d : devices) {
    const json st = d.value("stats", json::object());
    std::printf("%-28s %-14s %-12s %-10s %10llu %6llu %6llu %6llu\n", terminal_safe(d.value("id", "")).c_str(),
                terminal_safe(d.value("serial", "")).c_str(), terminal_safe(d.value("family", "")).c_str(),
                terminal_safe(d.value("state", "")).c_str(), st.value("samples_received", 0ull),
                st.value("sequence_gaps", 0ull), st.value("ring_overruns", 0ull), st.value("frames_rejected", 0ull));
    for (const auto& w : d.value("warnings", json::array())) {
      if (w.is_string()) std::printf("  warning: %s\n", terminal_safe(w.get<std::string>()).c_str());
    }
    // What of a fit goes on the device and what calibd keeps (absent for a paused device).
    if (d.value("stores", json()).is_string()) {
      const std::string host = d.value("host_side", std::string());
      std::printf("  stores on the device: %s; host-side: %s\n", terminal_safe(d["stores"].get<std::string>()).c_str(),
                  host.empty() ? "nothing" : terminal_safe(host).c_str());
    }
  }
  // Configured specs the daemon refused (they can never open as written; not retried).
  for (const auto& r : reply->value("refused", json::array())) {
    std::printf("refused %s: %s\n", terminal_safe(r.value("spec", "")).c_str(),
                terminal_safe(r.value("reason", "")).c_str());
  }
  // Configured specs not open (yet): missing, silent, or not a device calibd recognises.
  for (const auto& r : reply->value("unrecognised", json::array())) {
    std::printf("unrecognised %s: %s\n", terminal_safe(r.value("spec", "")).c_str(),
                terminal_safe(r.value("reason", "")).c_str());
  }
  return kExitOk;
}

int cmd_device_info(const std::string& socket, const std::string& device, bool as_json) {
  auto client = connect_daemon(socket);
  if (!client) return kExitFailed;
  auto reply = call_daemon(*client, "io.calibd.DescribeDevice", {{"id", device}});
  if (!reply) return kExitFailed;
  const json dev = reply->value("device", json::object());
  json cal = reply->contains("calibration") ? (*reply)["calibration"] : json();
  json host = reply->contains("host_calibration") ? (*reply)["host_calibration"] : json();
  json out{{"id", dev.value("id", device)},
           {"serial", dev.value("serial", "")},
           {"calibration", cal},
           {"host_calibration", host}};
  // Everything else the daemon reports about the device is passed through.
  for (const auto& [k, v] : dev.items()) {
    if (!out.contains(k)) out[k] = v;
  }
  if (as_json) {
    print_json(out);
    return kExitOk;
  }
  auto text = [](const json& j, const char* key, const char* fallback) {
    return terminal_safe(j.contains(key) && j[key].is_string() ? j[key].get<std::string>() : std::string(fallback));
  };
  std::printf("device %s  serial %s  family %s  state %s\n", text(out, "id", "?").c_str(),
              text(out, "serial", "?").c_str(), text(dev, "family", "?").c_str(), text(dev, "state", "?").c_str());
  std::printf("  vendor %s  model %s  firmware %s  transport %s\n", text(dev, "vendor", "?").c_str(),
              text(dev, "model", "?").c_str(), text(dev, "firmware", "?").c_str(), text(dev, "transport", "?").c_str());
  for (const auto& w : dev.value("warnings", json::array())) {
    if (w.is_string()) std::printf("  warning: %s\n", terminal_safe(w.get<std::string>()).c_str());
  }
  if (cal.is_object()) {
    std::printf("  calibration: generation %s, model %s\n", cal.value("generation", json()).dump().c_str(),
                text(cal, "model", "?").c_str());
    const json k = cal.value("matrix", json::array());
    for (const auto& row : k) std::printf("    K %s\n", row.dump().c_str());
    std::printf("    b %s\n", cal.value("bias", json::array()).dump().c_str());
  } else {
    std::printf("  calibration: none (factory state)\n");
  }
  if (host.is_object()) {
    // What the device cannot hold: calibd applies it to the device's output.
    const json session = host.value("session", json());
    std::printf("  host-side since %s (unix s), session %s: %s\n", host.value("since_unix_s", json()).dump().c_str(),
                session.is_string() ? terminal_safe(session.get<std::string>()).c_str() : "none",
                text(host, "host_side", "?").c_str());
    const json rem = host.value("remainder", json::object());
    for (const auto& row : rem.value("matrix", json::array())) std::printf("    K_host %s\n", row.dump().c_str());
    std::printf("    b_host %s\n", rem.value("bias", json::array()).dump().c_str());
    const json board = host.value("board_fit", json());
    if (board.is_object()) {
      std::printf("  board fit %s: predicted error %.3f mg on the board alone, %.3f mg with the host-side part\n",
                  text(board, "model", "?").c_str(), board.value("board_only_predicted_error_mg", 0.0),
                  board.value("with_host_predicted_error_mg", 0.0));
    }
  }
  return kExitOk;
}

std::string read_line_from_tty(const std::string& question) {
  std::fprintf(stderr, "%s", question.c_str());
  std::string line;
  std::getline(std::cin, line);
  return line;
}

int cmd_write(const std::string& socket, const std::string& device, const std::string& file, bool yes, bool no_verify,
              bool as_json) {
  std::ifstream in(file);
  if (!in) {
    std::fprintf(stderr, "calibctl: cannot read %s\n", file.c_str());
    return kExitUsage;
  }
  std::stringstream ss;
  ss << in.rdbuf();
  json cal = json::parse(ss.str(), nullptr, false);
  // Accept the solve JSON itself, or a calibrate/result device entry holding it.
  if (cal.is_object() && cal.contains("result") && cal["result"].is_object()) cal = cal["result"];
  if (!cal.is_object() || !cal.contains("matrix") || !cal.contains("bias")) {
    std::fprintf(stderr, "calibctl: %s is not a solve result (needs \"matrix\" and \"bias\")\n", file.c_str());
    return kExitUsage;
  }
  const auto consent =
      confirm_write(yes, ::isatty(STDIN_FILENO) != 0,
                    fmt::format("Write this {} calibration to the flash of {}?", cal.value("model", "?"), device),
                    read_line_from_tty);
  if (consent == WriteConsent::kNoTty) {
    std::fprintf(stderr, "calibctl: refusing to write flash without confirmation: pass --yes\n");
    return kExitUsage;
  }
  if (consent == WriteConsent::kDeclined) {
    std::fprintf(stderr, "calibctl: not written\n");
    return kExitFailed;
  }
  auto client = connect_daemon(socket);
  if (!client) return kExitFailed;
  auto reply = call_daemon(*client, "io.calibd.WriteCalibration",
                           {{"device", device}, {"calibration", cal}, {"verify", !no_verify}}, 120000);
  if (!reply) return kExitFailed;
  if (as_json) {
    json out = *reply;
    out["device"] = device;
    print_json(out);
  } else {
    std::printf("written to %s: generation %s (previous %s), verified: %s\n", device.c_str(),
                reply->value("generation", json()).dump().c_str(),
                reply->value("previous_generation", json()).dump().c_str(),
                reply->value("verified", false) ? "yes" : "no");
  }
  return kExitOk;
}

int cmd_result(const std::string& socket, const std::string& session, bool as_json) {
  auto client = connect_daemon(socket);
  if (!client) return kExitFailed;
  auto reply = call_daemon(*client, "io.calibd.GetResult", {{"session", session}});
  if (!reply) return kExitFailed;
  if (as_json) {
    print_json(*reply);
    return kExitOk;
  }
  const json wall = reply->value("wall_s", json());
  std::printf("session %s: %s%s\n", session.c_str(), reply->value("state", "?").c_str(),
              wall.is_number() ? fmt::format(", {:.1f} s", wall.get<double>()).c_str() : "");
  for (const auto& d : reply->value("devices", json::array())) std::printf("%s", render_outcome(d).c_str());
  return kExitOk;
}

int cmd_export(const std::string& socket, const std::string& session, const std::string& format,
               const std::string& output) {
  auto client = connect_daemon(socket);
  if (!client) return kExitFailed;
  auto reply = call_daemon(*client, "io.calibd.Export", {{"session", session}, {"format", format}});
  if (!reply) return kExitFailed;
  const std::string content = reply->value("content", "");
  if (output.empty() || output == "-") {
    std::fwrite(content.data(), 1, content.size(), stdout);
    if (!content.empty() && content.back() != '\n') std::fputc('\n', stdout);
    return kExitOk;
  }
  std::ofstream out(output, std::ios::binary);
  out << content;
  if (!out) {
    std::fprintf(stderr, "calibctl: cannot write %s\n", output.c_str());
    return kExitFailed;
  }
  return kExitOk;
}

void add_socket_option(CLI::App* cmd, std::string& socket) {
  cmd->add_option("--socket", socket,
                  "calibd socket (default $XDG_RUNTIME_DIR/calibd/calibd.sock, else /run/calibd/calibd.sock)");
}

}  // namespace

void add_daemon_commands(CLI::App& app, int& exit_code) {
  // Options live as long as the parsed app (callbacks run during app.parse).
  struct State {
    std::string socket;
    bool json = false;
    std::string device;
    std::string session;
    std::string file;
    std::string format = "json";
    std::string output;
    bool yes = false;
    bool no_verify = false;
    CalibrateArgs calibrate;
    AttachArgs attach;
    SessionsArgs sessions;
    std::string sessions_format = "table";
    std::optional<int> pose;    // 1-based
    std::string global_socket;  // --socket given before the sub-command
    const std::string& socket_path() {
      if (socket.empty()) socket = global_socket;
      return socket;
    }
  };
  auto st = std::make_shared<State>();
  add_socket_option(&app, st->global_socket);

  auto* devices = app.add_subcommand("devices", "List the devices calibd knows");
  add_socket_option(devices, st->socket);
  devices->add_flag("--json", st->json, "JSON array of {id, serial, family, state, stats, ...}");
  devices->callback([st, &exit_code] { exit_code = cmd_devices(st->socket_path(), st->json); });

  auto* info = app.add_subcommand("device-info", "Identity and active flash calibration of a device");
  add_socket_option(info, st->socket);
  info->add_option("DEVICE", st->device, "device id (see devices)")->required();
  info->add_flag("--json", st->json, "JSON {id, serial, calibration}");
  info->callback([st, &exit_code] { exit_code = cmd_device_info(st->socket_path(), st->device, st->json); });

  auto* cal = app.add_subcommand("calibrate", "Run a guided-pose calibration session");
  CalibrateArgs& ca = st->calibrate;
  add_socket_option(cal, ca.socket);
  cal->add_option("DEVICE", ca.devices, "device ids on one fixture")->required();
  cal->add_option("--plan", ca.plan, "6, 12, 18, 26 or FILE with poses")->capture_default_str();
  cal->add_option("--model", ca.model, "m6, m9, m12, m9q, m12q (+t); daemon default m9");
  cal->add_option("--method", ca.method, "six-position, known, ellipsoid, autocal, mle; daemon default autocal");
  auto* g_opt = cal->add_option("--g", ca.g_mps2, "local gravity, m/s²");
  auto* lat_opt = cal->add_option("--latitude", ca.latitude_deg, "latitude, degrees: g from WGS-84 normal gravity")
                      ->check(CLI::Range(-90.0, 90.0))
                      ->excludes(g_opt);
  cal->add_option("--height,--altitude", ca.height_m, "height above the ellipsoid in m (with --latitude)")
      ->check(CLI::Range(-1000.0, 20000.0))
      ->needs(lat_opt);
  cal->add_option("--tolerance-mg", ca.tolerance_mg, "reject a result whose predicted output error exceeds this, mg")
      ->check(CLI::Range(0.001, 1000.0));
  cal->add_option("--collect-s", ca.collect_s, "seconds of still data per pose");
  cal->add_option("--pose-tolerance-deg", ca.pose_tolerance_deg, "accept a pose within this angle");
  cal->add_flag("--write", ca.write, "write accepted results to flash (admin)");
  cal->add_flag("--yes", ca.yes, "do not ask before writing flash");
  cal->add_flag("--no-verify", ca.no_verify, "skip the verification pose after a write");
  cal->add_option("--rig", ca.rig, "drive an automated rig: unix:PATH");
  cal->add_option("--rig-speed-dps", ca.rig_speed_dps, "rig rotation speed used for move durations, deg/s")
      ->capture_default_str();
  cal->add_flag("--json", ca.json, "print one JSON object at the end (no pictures)");
  cal->add_flag("--detach", ca.detach,
                "the session survives calibctl (its exit, a signal, a closed terminal): see attach");
  cal->add_option("--idle-timeout-s", ca.idle_timeout_s,
                  "abort when no pose is done for this long, s (daemon default 600)")
      ->check(CLI::Range(0.001, 604800.0));
  cal->callback([st, &exit_code] {
    if (st->calibrate.socket.empty()) st->calibrate.socket = st->global_socket;
    exit_code = run_calibrate(st->calibrate);
  });

  auto* attach = app.add_subcommand("attach", "Follow a running (e.g. detached) session like calibrate does");
  AttachArgs& aa = st->attach;
  add_socket_option(attach, aa.socket);
  attach->add_option("SESSION", aa.session, "session id (see sessions)")->required();
  attach->add_option("--rig", aa.rig, "drive an automated rig: unix:PATH");
  attach->add_option("--rig-speed-dps", aa.rig_speed_dps, "rig rotation speed used for move durations, deg/s")
      ->capture_default_str();
  attach->add_flag("--json", aa.json, "print one JSON object at the end (no pictures)");
  attach->callback([st, &exit_code] {
    if (st->attach.socket.empty()) st->attach.socket = st->global_socket;
    exit_code = run_attach(st->attach);
  });

  auto* sessions = app.add_subcommand("sessions", "List sessions, newest first");
  add_socket_option(sessions, st->socket);
  sessions->add_option("--state", st->sessions.state, "only this state (waiting_still, paused, done, aborted, ...)");
  sessions->add_option("--limit", st->sessions.limit, "at most this many")
      ->check(CLI::Range(1, 10000))
      ->capture_default_str();
  sessions->add_option("--format", st->sessions_format, "table or json")
      ->check(CLI::IsMember({"table", "json"}))
      ->capture_default_str();
  sessions->add_flag("--json", st->json, "same as --format json");
  sessions->callback([st, &exit_code] {
    st->sessions.socket = st->socket_path();
    st->sessions.json = st->json || st->sessions_format == "json";
    exit_code = cmd_sessions(st->sessions);
  });

  struct Control {
    const char* name;
    const char* help;
    SessionAction action;
    const char* pose_help;  // null: no POSE argument
  };
  for (const Control& c :
       {Control{"abort", "Abort a session (its owner or an admin)", SessionAction::kAbort, nullptr},
        Control{"skip", "Skip a pending pose (default: the prompted one)", SessionAction::kSkip,
                "pose number, 1-based as shown (default: the prompted pose)"},
        Control{"redo", "Collect a completed pose again (default: the last one)", SessionAction::kRedo,
                "pose number, 1-based as shown (default: the pose collected last)"},
        Control{"confirm", "Collect the pose the fixture is in now, without waiting", SessionAction::kConfirm,
                "pose number, 1-based as shown (default: whichever pending pose matches)"}}) {
    auto* cmd = app.add_subcommand(c.name, c.help);
    add_socket_option(cmd, st->socket);
    cmd->add_option("SESSION", st->session, "session id (see sessions)")->required();
    if (c.pose_help != nullptr) cmd->add_option("POSE", st->pose, c.pose_help)->check(CLI::Range(1, 100000));
    cmd->add_flag("--json", st->json, "JSON reply");
    const SessionAction action = c.action;
    cmd->callback([st, &exit_code, action] {
      exit_code = cmd_session_action(st->socket_path(), action, st->session, st->pose, st->json);
    });
  }

  auto* write = app.add_subcommand("write", "Write a calibration (solve JSON) to a device's flash (admin)");
  add_socket_option(write, st->socket);
  write->add_option("DEVICE", st->device, "device id")->required();
  write->add_option("--from", st->file, "calibration in the calibctl solve JSON shape")->required();
  write->add_flag("--yes", st->yes, "do not ask for confirmation");
  write->add_flag("--no-verify", st->no_verify, "skip the verification read-back in calibrated output");
  write->add_flag("--json", st->json, "JSON reply");
  write->callback([st, &exit_code] {
    exit_code = cmd_write(st->socket_path(), st->device, st->file, st->yes, st->no_verify, st->json);
  });

  auto* watch = app.add_subcommand("watch", "Follow a session's events (default: the newest running one)");
  add_socket_option(watch, st->socket);
  watch->add_option("SESSION", st->session, "session id");
  watch->add_flag("--json", st->json, "one JSON event per line");
  watch->callback([st, &exit_code] { exit_code = run_watch(st->socket_path(), st->session, st->json); });

  auto* result = app.add_subcommand("result", "Outcome of a session");
  add_socket_option(result, st->socket);
  result->add_option("SESSION", st->session, "session id")->required();
  result->add_flag("--json", st->json, "JSON {session, state, wall_s, devices}");
  result->callback([st, &exit_code] { exit_code = cmd_result(st->socket_path(), st->session, st->json); });

  auto* exp = app.add_subcommand("export", "Export a session's poses, results and events");
  add_socket_option(exp, st->socket);
  exp->add_option("SESSION", st->session, "session id")->required();
  exp->add_option("--format", st->format,
                  "json, yaml (no progress events), csv (with K and b), kalibr (imu.yaml) or samples (raw, CSV)")
      ->check(CLI::IsMember({"json", "yaml", "csv", "kalibr", "samples"}))
      ->capture_default_str();
  exp->add_option("-o,--output", st->output, "file (default stdout)");
  exp->callback([st, &exit_code] { exit_code = cmd_export(st->socket_path(), st->session, st->format, st->output); });
}

}  // namespace calib::calibctl
