// SPDX-License-Identifier: MIT
// calibd: the calibration daemon. Parses options and the JSON config file, opens the store,
// wires the event loop, varlink server, worker thread, device pool and io.calibd service,
// restores unfinished sessions and runs until SIGTERM / SIGINT. SIGHUP re-reads the config
// file: the log level and the session defaults change for sessions started afterwards; the
// socket, store and device list need a restart. Under systemd (docs/install.md) it serves the
// socket passed by calibd.socket, reports READY/RELOADING/STOPPING and pings the watchdog.
//
// Storage and shutdown (docs/operations.md): before anything is read or written calibd takes
// the database's lock (one daemon per database; a second one exits 1 before it touches the
// database, the socket or a device), creates the state directory 0750 and opens the
// database 0640 after `PRAGMA integrity_check` (a damaged file: exit 1, nothing changed).
// Once a second it checks that the database file is still the one it opened; a deleted or
// replaced file, or a flash write the store could not record, stops the daemon with exit
// status 1. SIGTERM / SIGINT (and such a halt) stop gracefully: new flash writes are
// refused, running verifications are cancelled so the previous record comes back, and the
// loop runs on (at most kStopWait) until every flash flow has finished its step, recorded
// its outcome and put its device back on raw output. Progress events of sessions finished
// more than event_retention_days ago are pruned at start and daily.
//
// Threads: the event loop (this thread) owns all device and session state; the drivers'
// reader threads only fill ring buffers; one worker runs the solver; one lane thread per
// device runs that device's blocking requests (runtime::Lanes), so a silent device delays
// only itself; the pool's opener thread opens and releases devices. Every thread entry point
// catches everything; an error at start-up is printed and exits with status 1.
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <sys/stat.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <charconv>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>

#include "calib/flash/commit_flow.hpp"
#include "calib/pool/device_pool.hpp"
#include "calib/runtime/clock.hpp"
#include "calib/runtime/event_loop.hpp"
#include "calib/runtime/executor.hpp"
#include "calib/runtime/lanes.hpp"
#include "calib/session/options_codec.hpp"
#include "calib/socket_path.hpp"
#include "calib/store/store.hpp"
#include "calib/store/store_lock.hpp"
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
  std::vector<std::string> discover_dirs;  // empty: the default device directories
  std::string config;
  std::string log_level = "info";
  std::string cli_log_level;  // --log-level, which wins over the config file, also on reload
  std::string socket_group;
  mode_t socket_mode = 0660;
  // The two roles of docs/access.md; an empty operator_group lets everyone who can open the
  // socket operate (the socket's mode and group are then the only gate).
  std::string admin_group = "calibd-admins";
  std::string operator_group = "calibd-operators";
  std::vector<uid_t> admin_uids;
  calib::session::SessionOptions defaults;
  double event_retention_days = 30.0;       // 0: keep progress events forever
  double stored_progress_interval_s = 1.0;  // at most one stored progress event per session per interval
  calib::service::ServiceLimits limits;     // device request deadline and queue cap, lost-device wait
};

// How long a stop waits for running flash flows (write step, restore, raw output).
constexpr double kStopWait_s = 15.0;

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
    if (j.contains("discover_dirs")) o.discover_dirs = j["discover_dirs"].get<std::vector<std::string>>();
    o.log_level = j.value("log_level", o.log_level);
    o.socket_group = j.value("socket_group", o.socket_group);
    o.admin_group = j.value("admin_group", o.admin_group);
    o.operator_group = j.value("operator_group", o.operator_group);
    if (j.contains("socket_mode")) {
      // An octal string, "0660" or "0666" (JSON has no octal numbers).
      const auto text = j["socket_mode"].get<std::string>();
      unsigned mode = 0;
      const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), mode, 8);
      if (text.empty() || ec != std::errc() || end != text.data() + text.size() || mode > 0777 ||
          (mode & 0600) != 0600) {
        std::fprintf(stderr, "calibd: config %s: socket_mode: an octal mode like \"0660\" with rw for the owner\n",
                     path.c_str());
        return false;
      }
      o.socket_mode = static_cast<mode_t>(mode);
    }
    if (j.contains("admin_uids")) o.admin_uids = j["admin_uids"].get<std::vector<uid_t>>();
    o.event_retention_days = j.value("event_retention_days", o.event_retention_days);
    o.stored_progress_interval_s = j.value("stored_progress_interval_s", o.stored_progress_interval_s);
    if (j.contains("device_request_deadline_s")) {
      const double s = j["device_request_deadline_s"].get<double>();
      if (!(s > 0 && s <= 3600)) {
        std::fprintf(stderr, "calibd: config %s: device_request_deadline_s is in (0, 3600]\n", path.c_str());
        return false;
      }
      o.limits.device_request_deadline = std::chrono::milliseconds(static_cast<long long>(s * 1000.0));
    }
    o.limits.max_queued_requests_per_uid = j.value("max_queued_requests_per_uid", o.limits.max_queued_requests_per_uid);
    o.limits.device_return_wait_s = j.value("device_return_wait_s", o.limits.device_return_wait_s);
    if (o.limits.max_queued_requests_per_uid < 1 || !(o.limits.device_return_wait_s >= 0)) {
      std::fprintf(stderr, "calibd: config %s: max_queued_requests_per_uid is >= 1, device_return_wait_s >= 0\n",
                   path.c_str());
      return false;
    }
    if (o.event_retention_days < 0 || o.stored_progress_interval_s < 0) {
      std::fprintf(stderr, "calibd: config %s: event_retention_days and stored_progress_interval_s are >= 0\n",
                   path.c_str());
      return false;
    }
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
  // The graceful stop (see the top of this file); exit_status is what run() returns.
  int exit_status = 0;
  bool stopping = false;
  double stop_deadline_s = 0.0;
  std::function<void()> poll_stop;
  auto begin_stop = [&](int status, const std::string& why) {
    exit_status = std::max(exit_status, status);
    if (stopping) return;
    stopping = true;
    service_manager::notify_stopping();
    flash::CommitFlow::begin_shutdown("calibd is stopping (" + why + ")");
    stop_deadline_s = runtime::mono_s() + kStopWait_s;
    if (flash::CommitFlow::running() > 0) {
      spdlog::info("waiting up to {:.0f} s for {} flash write(s) to finish their step", kStopWait_s,
                   flash::CommitFlow::running());
    }
    auto poll = loop.add_timer(
        std::chrono::milliseconds(50), [&] { poll_stop(); }, true);
    if (!poll) loop.stop();
  };
  poll_stop = [&] {
    const int running = flash::CommitFlow::running();
    if (running == 0) {
      loop.stop();
    } else if (runtime::mono_s() > stop_deadline_s) {
      spdlog::error("{} flash write(s) still running after {:.0f} s; stopping without their outcome", running,
                    kStopWait_s);
      exit_status = 1;
      loop.stop();
    }
  };
  // Before any other thread starts, so every thread has the signals blocked.
  if (auto ok = loop.watch_signals({SIGTERM, SIGINT, SIGHUP},
                                   [&reload, &begin_stop](int signo) {
                                     if (signo == SIGHUP) {
                                       if (reload) reload();
                                       return;
                                     }
                                     spdlog::info("signal {}: shutting down", signo);
                                     begin_stop(0, "signal " + std::to_string(signo));
                                   });
      !ok) {
    std::fprintf(stderr, "calibd: signals: %s\n", ok.error().message.c_str());
    return 1;
  }
  std::signal(SIGPIPE, SIG_IGN);

  if (auto ok = store::prepare_directory(o.db); !ok) {
    std::fprintf(stderr, "calibd: store: %s\n", ok.error().message.c_str());
    return 1;
  }
  auto lock = store::StoreLock::acquire(o.db);
  if (!lock) {
    std::fprintf(stderr, "calibd: %s\n", lock.error().message.c_str());
    return 1;
  }
  store::StoreOptions store_options;
  store_options.progress_interval_s = o.stored_progress_interval_s;
  auto store = store::Store::open(o.db, store_options);
  if (!store) {
    std::fprintf(stderr, "calibd: %s\n", store.error().message.c_str());
    return 1;
  }
  if (auto settled = (*store)->settle_interrupted_flash_writes(); !settled) {
    std::fprintf(stderr, "calibd: store: %s\n", settled.error().message.c_str());
    return 1;
  } else if (*settled > 0) {
    spdlog::warn(
        "{} flash write(s) of an earlier run were interrupted and their outcome is not recorded; "
        "the audit trail marks them (calibctl device-info shows what the devices hold)",
        *settled);
  }
  auto prune = [&o, st = store->get()] {
    if (o.event_retention_days <= 0) return;
    auto pruned = st->prune_progress_events(runtime::wall_s() - o.event_retention_days * 86400.0);
    if (!pruned) {
      spdlog::error("store: pruning old progress events: {}", pruned.error().message);
    } else if (*pruned > 0) {
      spdlog::info("store: pruned {} progress event(s) of sessions finished more than {} day(s) ago", *pruned,
                   o.event_retention_days);
    }
  };
  prune();

  auto passed = service_manager::take_listen_socket();
  if (!passed) {
    std::fprintf(stderr, "calibd: %s\n", passed.error().message.c_str());
    return 1;
  }
  control::ServerOptions so;
  so.socket_path = o.socket;
  if (*passed) so.inherited_listen_fd = **passed;
  so.socket_group = o.socket_group;
  so.socket_mode = o.socket_mode;
  so.admin_group = o.admin_group;
  so.operator_group = o.operator_group;
  so.admin_uids = o.admin_uids;
  // The daemon's own user administers it (a personal daemon's user, the service's calibd).
  so.admin_uids.push_back(geteuid());
  for (const auto* group : {&o.admin_group, &o.operator_group}) {
    if (!group->empty() && !control::group_id(*group)) {
      spdlog::warn("access: group {} does not exist; nobody has its role until it is created (docs/access.md)", *group);
    }
  }
  control::VarlinkServer server(loop, so);
  server.add_interface(std::string(control::kCalibdInterfaceName), std::string(control::calibd_interface_idl()));

  auto worker = std::make_unique<runtime::WorkerThread>(loop);  // the solver
  auto lanes = std::make_unique<runtime::Lanes>(loop);          // every blocking device request
  auto calibd = std::make_unique<service::CalibdService>(loop, server, **store, *worker, *lanes, o.defaults, o.limits);
  calibd->register_methods();

  pool::DevicePoolOptions po;
  po.specs = o.devices;
  po.discover = !o.no_discover;
  for (const auto& dir : o.discover_dirs) po.discover_dirs.push_back({dir, "", false, ""});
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
  auto* st = store->get();
  auto health = loop.add_timer(
      std::chrono::seconds(1),
      [st, &begin_stop, &stopping] {
        (void)st->check_file();  // a failure sets halt_reason()
        if (const auto& why = st->halt_reason(); why && !stopping) {
          spdlog::critical("store: {}; calibd stops (docs/operations.md)", *why);
          begin_stop(1, "store failure");
        }
      },
      true);
  auto daily = loop.add_timer(std::chrono::hours(24), prune, true);
  if (!tick || !health || !daily) {
    std::fprintf(stderr, "calibd: timer: cannot create\n");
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
  lanes.reset();  // joins; queued jobs are dropped, continuations never run
  worker.reset();
  server.stop();
  calibd.reset();
  if (!ran) {
    std::fprintf(stderr, "calibd: event loop: %s\n", ran.error().message.c_str());
    return 1;
  }
  spdlog::info("calibd stopped");
  return exit_status;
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
  std::vector<std::string> discover_dirs;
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
  app.add_option("--discover-dir", discover_dirs,
                 "repeatable: watch this directory's entries instead of the default device directories "
                 "(/dev/serial/by-id, /dev/ttyACM*, /dev/ttyUSB*, /dev/hidraw*)");
  app.add_option("--config", o.config, "JSON configuration file (docs/daemon.md)");
  std::optional<double> retention_days;
  app.add_option("--event-retention-days", retention_days,
                 "prune progress events of sessions finished more than this many days ago (0: never; default 30)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--log-level", level, "trace, debug, info, warn, error, critical, off")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "critical", "off"}));
  CLI11_PARSE(app, argc, argv);
  try {
    if (!o.config.empty() && !apply_config(o.config, o)) return 1;
    if (!socket.empty()) o.socket = socket;
    if (!db.empty()) o.db = db;
    if (!devices.empty()) o.devices = devices;
    if (no_discover) o.no_discover = true;
    if (!discover_dirs.empty()) o.discover_dirs = discover_dirs;
    if (retention_days) o.event_retention_days = *retention_days;
    if (!level.empty()) o.log_level = o.cli_log_level = level;
    if (o.socket.empty()) o.socket = default_socket();
    if (o.db.empty()) o.db = default_db();
    return run(o);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "calibd: %s\n", e.what());
    return 1;
  }
}
