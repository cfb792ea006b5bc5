// SPDX-License-Identifier: MIT
// calibd: the calibration daemon. Parses options and the JSON config file, opens the store,
// wires the event loop, varlink server, worker thread, device pool and io.calibd service,
// restores unfinished sessions and runs until SIGTERM / SIGINT. SIGHUP re-reads the config
// file: the log level and the session defaults change for sessions started afterwards; the
// socket, store and device list need a restart. Under systemd (docs/install.md) it serves the
// socket passed by calibd.socket, reports READY/RELOADING/STOPPING and pings the watchdog.
//
// Threads: the event loop (this thread) owns all device and session state; the drivers'
// reader threads only fill ring buffers; one worker runs the solver and blocking device
// requests; the pool's opener thread opens and releases devices. Every thread entry point
// catches everything; an error at start-up is printed and exits with status 1.
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <sys/stat.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>

#include "calib/pool/device_pool.hpp"
#include "calib/runtime/event_loop.hpp"
#include "calib/runtime/executor.hpp"
#include "calib/session/options_codec.hpp"
#include "calib/socket_path.hpp"
#include "calib/store/store.hpp"
#include "calibd_service.hpp"
#include "service_manager.hpp"
#include "varlink_idl.hpp"
#include "varlink_server.hpp"

namespace {

struct Options {
  std::string socket;
  std::string db;
  std::vector<std::string> devices;
  bool no_discover = false;
  std::string config;
  std::string log_level = "info";
  std::string cli_log_level;  // --log-level, which wins over the config file, also on reload
  std::string socket_group;
  std::string admin_group;
  std::vector<uid_t> admin_uids;
  calib::session::SessionOptions defaults;
};

// The rule calibctl shares (common/include/calib/socket_path.hpp).
std::string default_socket() {
  return calib::daemon_default_socket_path();
}

std::string default_db() {
  if (geteuid() == 0) return "/var/lib/calibd/calibd.db";
  if (const char* state = std::getenv("XDG_STATE_HOME"); state != nullptr && *state != '\0') {
    return std::string(state) + "/calibd/calibd.db";
  }
  if (const char* home = std::getenv("HOME"); home != nullptr && *home != '\0') {
    return std::string(home) + "/.local/state/calibd/calibd.db";
  }
  return "/tmp/calibd-" + std::to_string(geteuid()) + "/calibd.db";
}

// Applies the JSON config file; command-line options given explicitly win (the caller
// applies them afterwards).
bool apply_config(const std::string& path, Options& o) {
  std::ifstream in(path);
  if (!in) {
    std::fprintf(stderr, "calibd: cannot read config %s\n", path.c_str());
    return false;
  }
  try {
    const auto j = nlohmann::json::parse(in);
    o.socket = j.value("socket", o.socket);
    o.db = j.value("db", o.db);
    if (j.contains("devices")) o.devices = j["devices"].get<std::vector<std::string>>();
    if (j.contains("discover")) o.no_discover = !j["discover"].get<bool>();
    o.log_level = j.value("log_level", o.log_level);
    o.socket_group = j.value("socket_group", o.socket_group);
    o.admin_group = j.value("admin_group", o.admin_group);
    if (j.contains("admin_uids")) o.admin_uids = j["admin_uids"].get<std::vector<uid_t>>();
    if (j.contains("session")) {
      auto d = calib::session::decode_options(j["session"], o.defaults, calib::session::OptionsSource::kConfig);
      if (!d) {
        std::fprintf(stderr, "calibd: config %s: session.%s: %s\n", path.c_str(), d.error().parameter.c_str(),
                     d.error().reason.c_str());
        return false;
      }
      o.defaults = std::move(*d);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "calibd: config %s: %s\n", path.c_str(), e.what());
    return false;
  }
  return true;
}

int run(Options& o) {
  using namespace calib;
  spdlog::set_default_logger(spdlog::stderr_color_mt("calibd"));
  spdlog::set_level(spdlog::level::from_str(o.log_level));
  spdlog::set_pattern("%Y-%m-%dT%H:%M:%S.%e %^%l%$ %v");

  runtime::EventLoop loop;
  if (!loop.valid()) {
    std::fprintf(stderr, "calibd: event loop: %s\n", loop.error().message.c_str());
    return 1;
  }
  // Set by the SIGHUP handler once the service exists.
  std::function<void()> reload;
  // Before any other thread starts, so every thread has the signals blocked.
  if (auto ok = loop.watch_signals({SIGTERM, SIGINT, SIGHUP},
                                   [&loop, &reload](int signo) {
                                     if (signo == SIGHUP) {
                                       if (reload) reload();
                                       return;
                                     }
                                     spdlog::info("signal {}: shutting down", signo);
                                     service_manager::notify_stopping();
                                     loop.stop();
                                   });
      !ok) {
    std::fprintf(stderr, "calibd: signals: %s\n", ok.error().message.c_str());
    return 1;
  }
  std::signal(SIGPIPE, SIG_IGN);

  std::error_code ec;
  const auto db_dir = std::filesystem::path(o.db).parent_path();
  if (!db_dir.empty()) std::filesystem::create_directories(db_dir, ec);
  auto store = store::Store::open(o.db);
  if (!store) {
    std::fprintf(stderr, "calibd: store: %s\n", store.error().message.c_str());
    return 1;
  }

  auto passed = service_manager::take_listen_socket();
  if (!passed) {
    std::fprintf(stderr, "calibd: %s\n", passed.error().message.c_str());
    return 1;
  }
  control::ServerOptions so;
  so.socket_path = o.socket;
  if (*passed) so.inherited_listen_fd = **passed;
  so.socket_group = o.socket_group;
  so.admin_group = o.admin_group;
  so.admin_uids = o.admin_uids;
  // The user who runs a personal daemon administers it.
  if (geteuid() != 0) so.admin_uids.push_back(geteuid());
  control::VarlinkServer server(loop, so);
  server.add_interface(std::string(control::kCalibdInterfaceName), std::string(control::calibd_interface_idl()));

  auto worker = std::make_unique<runtime::WorkerThread>(loop);
  auto calibd = std::make_unique<service::CalibdService>(loop, server, **store, *worker, o.defaults);
  calibd->register_methods();

  pool::DevicePoolOptions po;
  po.specs = o.devices;
  po.discover = !o.no_discover;
  auto* svc = calibd.get();
  pool::DevicePool pool(
      loop, po,
      {[svc](const pool::PoolDevice& d) { svc->on_attached(d); },
       [svc](const std::string& serial) { svc->on_detached(serial); },
       [svc](const std::string& serial, std::span<const drivers::Sample> s) { svc->on_samples(serial, s); }});
  calibd->set_pool(&pool);

  if (auto restored = calibd->restore_sessions(); !restored) {
    spdlog::error("restoring sessions: {}", restored.error().message);
  } else if (*restored > 0) {
    spdlog::info("{} unfinished session(s) restored; they resume when their devices attach", *restored);
  }
  if (auto ok = server.start(); !ok) {
    std::fprintf(stderr, "calibd: socket %s: %s\n", o.socket.c_str(), ok.error().message.c_str());
    return 1;
  }
  if (auto ok = pool.start(); !ok) {
    std::fprintf(stderr, "calibd: devices: %s\n", ok.error().message.c_str());
    server.stop();
    return 1;
  }
  auto tick = loop.add_timer(
      std::chrono::milliseconds(100), [svc] { svc->tick(); }, true);
  if (!tick) {
    std::fprintf(stderr, "calibd: timer: %s\n", tick.error().message.c_str());
    return 1;
  }
  reload = [&o, svc] {
    service_manager::notify_reloading();
    if (o.config.empty()) {
      spdlog::info("SIGHUP: no config file to re-read");
    } else {
      Options fresh = o;
      if (apply_config(o.config, fresh)) {
        if (!o.cli_log_level.empty()) fresh.log_level = o.cli_log_level;
        spdlog::set_level(spdlog::level::from_str(fresh.log_level));
        svc->set_defaults(fresh.defaults);
        o.defaults = fresh.defaults;
        spdlog::info("SIGHUP: reloaded {} (log level, session defaults)", o.config);
      } else {
        spdlog::error("SIGHUP: {} not reloaded; the previous configuration stays", o.config);
      }
    }
    service_manager::notify_ready("serving");
  };
  if (auto interval = service_manager::watchdog_interval()) {
    auto dog = loop.add_timer(
        *interval, [] { service_manager::notify_watchdog(); }, true);
    if (!dog) {
      std::fprintf(stderr, "calibd: watchdog timer: %s\n", dog.error().message.c_str());
      return 1;
    }
  }
  const std::string where = *passed ? "the socket passed by the service manager" : o.socket;
  spdlog::info("calibd listening on {} (db {})", where, o.db);
  service_manager::notify_ready("serving on " + where);
  auto ran = loop.run();
  pool.stop();
  worker.reset();  // joins; queued jobs are dropped, continuations never run
  server.stop();
  calibd.reset();
  if (!ran) {
    std::fprintf(stderr, "calibd: event loop: %s\n", ran.error().message.c_str());
    return 1;
  }
  spdlog::info("calibd stopped");
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  CLI::App app{"calibd: calibration daemon for MEMS accelerometers"};
  std::string socket;
  std::string db;
  std::vector<std::string> devices;
  std::string level;
  bool no_discover = false;
  app.add_option("--socket", socket,
                 "varlink socket path (default: $XDG_RUNTIME_DIR/calibd/calibd.sock, "
                 "/run/calibd/calibd.sock as root)");
  app.add_option("--db", db,
                 "SQLite database (default: ~/.local/state/calibd/calibd.db, "
                 "/var/lib/calibd/calibd.db as root)");
  app.add_option("--device", devices,
                 "device spec, repeatable: /dev/ttyACM0, usb:VID:PID[:SERIAL], hid:PATH, "
                 "text:PATH?...");
  app.add_flag("--no-discover", no_discover, "only use the --device specs");
  app.add_option("--config", o.config, "JSON configuration file (docs/daemon.md)");
  app.add_option("--log-level", level, "trace, debug, info, warn, error, critical, off")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "critical", "off"}));
  CLI11_PARSE(app, argc, argv);
  try {
    if (!o.config.empty() && !apply_config(o.config, o)) return 1;
    if (!socket.empty()) o.socket = socket;
    if (!db.empty()) o.db = db;
    if (!devices.empty()) o.devices = devices;
    if (no_discover) o.no_discover = true;
    if (!level.empty()) o.log_level = o.cli_log_level = level;
    if (o.socket.empty()) o.socket = default_socket();
    if (o.db.empty()) o.db = default_db();
    return run(o);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "calibd: %s\n", e.what());
    return 1;
  }
}
