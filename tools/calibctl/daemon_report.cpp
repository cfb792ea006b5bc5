// SPDX-License-Identifier: MIT
// calibctl's report commands, built on what calibd returns:
//   report SESSION --html FILE   one self-contained HTML page (report_html.hpp)
//   history DEVICE [--json]      every session and flash write of a device (DeviceHistory)
//   resolve SESSION --model M --method X [--device D] [--format text|json]
//                                re-fits the stored pose windows offline (resolve.hpp); prints
//                                what `calibctl solve` prints; exit 0 accepted, 1 not, 2 usage
#include <fmt/format.h>
#include <pwd.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <memory>

#include "calib/solver/solve.hpp"
#include "commands.hpp"
#include "daemon_common.hpp"
#include "history_text.hpp"
#include "offline_common.hpp"
#include "report_html.hpp"
#include "resolve.hpp"

namespace calib::calibctl {
namespace {

using nlohmann::json;

// The session's Export document (format json), or nullopt (the reason printed).
std::optional<json> export_document(VarlinkClient& client, const std::string& session) {
  auto reply = call_daemon(client, "io.calibd.Export", {{"session", session}, {"format", "json"}});
  if (!reply) return std::nullopt;
  json doc = json::parse(reply->value("content", ""), nullptr, false);
  if (!doc.is_object()) {
    std::fprintf(stderr, "calibctl: the export of session %s is not a JSON object\n", session.c_str());
    return std::nullopt;
  }
  return doc;
}

std::string user_name(std::uint32_t uid) {
  passwd pw{};
  passwd* found = nullptr;
  char buf[4096];
  if (::getpwuid_r(uid, &pw, buf, sizeof buf, &found) != 0 || found == nullptr) return "";
  return found->pw_name;
}

bool write_text(const std::string& file, const std::string& text) {
  if (file == "-") {
    std::fwrite(text.data(), 1, text.size(), stdout);
    return true;
  }
  std::ofstream out(file, std::ios::binary);
  out << text;
  out.close();
  if (!out) {
    std::fprintf(stderr, "calibctl: cannot write %s\n", file.c_str());
    return false;
  }
  return true;
}

int cmd_report(const std::string& socket, const std::string& session, const std::string& file) {
  auto client = connect_daemon(socket);
  if (!client) return kExitFailed;
  auto doc = export_document(*client, session);
  if (!doc) return kExitFailed;
  json histories = json::object();
  for (const auto& o : doc->value("results", json::array())) {
    const std::string serial = o.value("serial", "");
    auto h = client->call("io.calibd.DeviceHistory", {{"device", serial}});
    if (h && h->error.empty()) {
      histories[serial] = h->parameters;
    } else {
      std::fprintf(stderr, "calibctl: no history of %s (%s): the page shows no drift\n", serial.c_str(),
                   h ? h->error.c_str() : h.error().message.c_str());
    }
  }
  json software = {{"calibctl", CALIBCTL_VERSION}, {"calibd", nullptr}};
  if (auto info = client->call("org.varlink.service.GetInfo", json::object()); info && info->error.empty()) {
    software["calibd"] = info->parameters.value("version", json());
  }
  const std::uint32_t uid = doc->value("options", json::object()).value("uid", 0U);
  const std::string user = user_name(uid);
  const json input = {
      {"export", *doc},
      {"histories", histories},
      {"software", software},
      {"operator", {{"uid", uid}, {"user", user.empty() ? json(nullptr) : json(user)}}},
      {"generated_s", std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count()}};
  if (!write_text(file, report::build_report_html(input))) return kExitFailed;
  if (file != "-") std::fprintf(stderr, "report of session %s written to %s\n", session.c_str(), file.c_str());
  return kExitOk;
}

int cmd_history(const std::string& socket, const std::string& device, int limit, bool as_json) {
  auto client = connect_daemon(socket);
  if (!client) return kExitFailed;
  auto reply = call_daemon(*client, "io.calibd.DeviceHistory", {{"device", device}, {"limit", limit}});
  if (!reply) return kExitFailed;
  if (as_json) {
    std::printf("%s\n", reply->dump(2).c_str());
  } else {
    std::printf("%s", format_history(*reply).c_str());
  }
  return kExitOk;
}

struct ResolveArgs {
  std::string socket;
  std::string session;
  std::string device;
  std::string model;
  std::string method;
  std::string format = "text";
};

int cmd_resolve(const ResolveArgs& a) {
  auto client = connect_daemon(a.socket);
  if (!client) return kExitFailed;
  auto doc = export_document(*client, a.session);
  if (!doc) return kExitFailed;
  auto in = resolve_input(*doc, a.device, a.model, a.method);
  if (!in) {
    std::fprintf(stderr, "calibctl: %s\n", in.error().message.c_str());
    return in.error().code == ErrorCode::kInvalidArgument ? kExitUsage : kExitFailed;
  }
  auto r = solver::solve(in->poses, in->options);
  if (!r) {
    std::fprintf(stderr, "calibctl: %s: %s\n", std::string(error_code_name(r.error().code)).c_str(),
                 r.error().message.c_str());
    return kExitFailed;
  }
  if (a.format == "json") {
    std::printf("%s\n", resolve_json(*r, *in, a.session).dump(2).c_str());
  } else {
    std::printf("session %s, device %s: %zu stored pose windows re-fitted offline\n", a.session.c_str(),
                in->serial.c_str(), in->poses.size());
    std::printf("model %s%s  method %s  g = %.6f m/s² (%s)\n", std::string(solver::model_name(r->model)).c_str(),
                r->has_temperature ? "+t" : "", std::string(solver::method_name(r->method)).c_str(), r->g_mps2,
                r->g_source.c_str());
    std::printf("%s", format_result_table(*r, "input units", in->poses).c_str());
    std::printf("time: solve %.4f s\n", r->solve_time_s);
  }
  return r->accepted ? kExitOk : kExitFailed;
}

}  // namespace

void add_report_commands(CLI::App& app, int& exit_code) {
  struct State {
    std::string socket;
    std::string session;
    std::string device;
    std::string html;
    bool json = false;
    int limit = 1000;
    ResolveArgs resolve;
  };
  auto st = std::make_shared<State>();
  const auto socket_option = [](CLI::App* cmd, std::string& socket) {
    cmd->add_option("--socket", socket,
                    "calibd socket (default $XDG_RUNTIME_DIR/calibd/calibd.sock, else /run/calibd/calibd.sock)");
  };
  // --socket given before the sub-command (calibctl --socket S report ...)
  const auto socket_of = [&app](const std::string& own) {
    if (!own.empty()) return own;
    const auto* global = app.get_option_no_throw("--socket");
    return global != nullptr && global->count() > 0 ? global->as<std::string>() : std::string();
  };

  auto* report = app.add_subcommand("report", "Write a session's report: one self-contained HTML page");
  socket_option(report, st->socket);
  report->add_option("SESSION", st->session, "session id (see sessions)")->required();
  report->add_option("--html", st->html, "the page to write (- for stdout)")->required();
  report->callback(
      [st, socket_of, &exit_code] { exit_code = cmd_report(socket_of(st->socket), st->session, st->html); });

  auto* history = app.add_subcommand("history", "Every session and flash write of a device");
  socket_option(history, st->socket);
  history->add_option("DEVICE", st->device, "device id or serial (also one no longer connected)")->required();
  history->add_option("--limit", st->limit, "at most this many (newest) sessions")
      ->check(CLI::Range(1, 10000))
      ->capture_default_str();
  history->add_flag("--json", st->json, "the DeviceHistory reply");
  history->callback(
      [st, socket_of, &exit_code] { exit_code = cmd_history(socket_of(st->socket), st->device, st->limit, st->json); });

  auto* resolve = app.add_subcommand("resolve", "Re-fit a stored session offline with another model or method");
  ResolveArgs& ra = st->resolve;
  socket_option(resolve, ra.socket);
  resolve->add_option("SESSION", ra.session, "session id (see sessions)")->required();
  resolve->add_option("--model", ra.model, "m6, m9, m12, m9q, m12q (+t); default the session's");
  resolve->add_option("--method", ra.method, "six-position, known, ellipsoid, autocal, mle; default the session's");
  resolve->add_option("--device", ra.device, "device id or serial of the session (default its first)");
  resolve->add_option("--format", ra.format, "output: text or json (the calibctl solve shapes)")
      ->check(CLI::IsMember({"text", "json"}))
      ->capture_default_str();
  resolve->callback([st, socket_of, &exit_code] {
    st->resolve.socket = socket_of(st->resolve.socket);
    exit_code = cmd_resolve(st->resolve);
  });
}

}  // namespace calib::calibctl
