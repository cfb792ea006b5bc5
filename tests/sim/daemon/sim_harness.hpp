// SPDX-License-Identifier: MIT
// Sim-test harness for calibd: a temp dir, child processes (the real mock_device, calibd and
// calibctl binaries) with their output in files, a blocking varlink client and a rig client
// over the Unix sockets the test creates. Everything is killed, reaped and removed on
// destruction.
#pragma once

#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

extern char** environ;

namespace calib::simtest {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

inline std::string read_file(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

inline bool wait_for(const std::function<bool()>& cond, double timeout_s) {
  const auto deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
  while (Clock::now() < deadline) {
    if (cond()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return cond();
}

struct TempDir {
  std::filesystem::path path;
  TempDir() {
    std::string tmpl = (std::filesystem::temp_directory_path() / "calibd-sim-XXXXXX").string();
    path = ::mkdtemp(tmpl.data());
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
  std::string operator/(const std::string& name) const { return (path / name).string(); }
};

// A child process; stdout and stderr go to files.
class Process {
 public:
  Process(std::vector<std::string> args, const std::string& out_file) : out_file_(out_file) {
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, out_file.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    posix_spawn_file_actions_adddup2(&fa, 1, 2);
    if (::posix_spawn(&pid_, args[0].c_str(), &fa, nullptr, argv.data(), environ) != 0) pid_ = -1;
    posix_spawn_file_actions_destroy(&fa);
  }
  ~Process() { kill(SIGKILL); }
  Process(const Process&) = delete;
  Process& operator=(const Process&) = delete;

  bool running() const { return pid_ > 0 && ::waitpid(pid_, nullptr, WNOHANG) == 0; }
  pid_t pid() const { return pid_; }
  // Sends `sig` without waiting for the exit.
  void signal(int sig) const {
    if (pid_ > 0) ::kill(pid_, sig);
  }
  void kill(int sig) {
    if (pid_ <= 0) return;
    ::kill(pid_, sig);
    ::waitpid(pid_, &status_, 0);
    pid_ = -1;
  }
  // Waits for exit; the exit status (128 + n after signal n), or -1 on timeout (then killed).
  int wait(double timeout_s) {
    const auto deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
    while (Clock::now() < deadline) {
      if (::waitpid(pid_, &status_, WNOHANG) == pid_) {
        pid_ = -1;
        return WIFEXITED(status_) ? WEXITSTATUS(status_) : 128 + WTERMSIG(status_);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    kill(SIGKILL);
    return -1;
  }
  std::string output() const { return read_file(out_file_); }

 protected:
  // For a subclass that starts the child itself and sets pid_.
  explicit Process(std::string out_file) : out_file_(std::move(out_file)) {}
  pid_t pid_ = -1;

 private:
  std::string out_file_;
  int status_ = 0;
};

inline int connect_unix(const std::string& path) {
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::strncpy(addr.sun_path, path.c_str(), sizeof addr.sun_path - 1);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

// Reads one message ending in `delim`; nullopt on timeout or EOF.
inline std::optional<std::string> read_until(int fd, std::string& buf, char delim, double timeout_s) {
  const auto deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
  for (;;) {
    auto pos = buf.find(delim);
    if (pos != std::string::npos) {
      std::string msg = buf.substr(0, pos);
      buf.erase(0, pos + 1);
      return msg;
    }
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
    if (left <= 0) return std::nullopt;
    pollfd pfd{fd, POLLIN, 0};
    if (::poll(&pfd, 1, static_cast<int>(left)) <= 0) continue;
    char tmp[65536];
    const ssize_t n = ::read(fd, tmp, sizeof tmp);
    if (n <= 0) return std::nullopt;
    buf.append(tmp, static_cast<std::size_t>(n));
  }
}

// Minimal varlink client (NUL-terminated JSON).
class Varlink {
 public:
  explicit Varlink(const std::string& socket) : fd_(connect_unix(socket)) {}
  ~Varlink() {
    if (fd_ >= 0) ::close(fd_);
  }
  Varlink(const Varlink&) = delete;
  Varlink& operator=(const Varlink&) = delete;
  bool ok() const { return fd_ >= 0; }

  bool send(const std::string& method, const json& params, bool more = false) {
    json msg = {{"method", method}, {"parameters", params}};
    if (more) msg["more"] = true;
    std::string text = msg.dump();
    text.push_back('\0');
    return ::send(fd_, text.data(), text.size(), MSG_NOSIGNAL) == static_cast<ssize_t>(text.size());
  }
  std::optional<json> receive(double timeout_s) {
    auto msg = read_until(fd_, buf_, '\0', timeout_s);
    if (!msg) return std::nullopt;
    return json::parse(*msg, nullptr, false);
  }
  // One call, one reply: {"parameters": ...} or {"error": ...}.
  json call(const std::string& method, const json& params, double timeout_s = 10.0) {
    if (!send(method, params)) return {{"error", "send failed"}};
    auto r = receive(timeout_s);
    return r ? *r : json{{"error", "no reply"}};
  }

 private:
  int fd_;
  std::string buf_;
};

// Rig protocol client (newline-delimited JSON, proto/rig/README.md).
class Rig {
 public:
  explicit Rig(const std::string& socket) : fd_(connect_unix(socket)) {}
  ~Rig() {
    if (fd_ >= 0) ::close(fd_);
  }
  Rig(const Rig&) = delete;
  Rig& operator=(const Rig&) = delete;
  bool ok() const { return fd_ >= 0; }
  json request(const json& req) {
    std::string line = req.dump() + "\n";
    if (::send(fd_, line.data(), line.size(), MSG_NOSIGNAL) != static_cast<ssize_t>(line.size()))
      return {{"ok", false}};
    auto reply = read_until(fd_, buf_, '\n', 5.0);
    return reply ? json::parse(*reply, nullptr, false) : json{{"ok", false}};
  }
  json move(const json& gravity, double duration_s) {
    return request({{"cmd", "move"}, {"gravity", gravity}, {"duration_s", duration_s}});
  }

 private:
  int fd_;
  std::string buf_;
};

struct Binaries {
  std::string mock = CALIB_MOCK_DEVICE;
  std::string calibd = CALIB_CALIBD;
  std::string calibctl = CALIB_CALIBCTL;
};

// Runs calibctl to completion; returns {exit status, output}.
inline std::pair<int, std::string> run_calibctl(const TempDir& dir, std::vector<std::string> args, double timeout_s,
                                                const std::string& out_name) {
  args.insert(args.begin(), Binaries{}.calibctl);
  Process p(args, dir / out_name);
  const int rc = p.wait(timeout_s);
  return {rc, p.output()};
}

// A finished `calibctl calibrate`: its exit status, output and JSON result (an empty object
// when the output holds none).
struct CalibrateRun {
  int rc = -1;
  std::string out;
  json result = json::object();
};

// `calibctl calibrate SERIAL --plan 12 --collect-s 0.5 --rig unix:DIR/rig.sock --json` with
// `extra` (e.g. --write --yes), output in dir/calibrate.out.
inline CalibrateRun run_rig_calibration(const TempDir& dir, const std::string& serial,
                                        const std::vector<std::string>& extra = {}) {
  std::vector<std::string> args = {
      "calibrate", "--socket", dir / "calibd.sock",          serial,  "--plan", "12", "--collect-s",
      "0.5",       "--rig",    "unix:" + (dir / "rig.sock"), "--json"};
  args.insert(args.end(), extra.begin(), extra.end());
  CalibrateRun run;
  std::tie(run.rc, run.out) = run_calibctl(dir, std::move(args), 180, "calibrate.out");
  const auto brace = run.out.find('{');
  if (brace != std::string::npos) {
    const json j = json::parse(run.out.substr(brace), nullptr, false);
    if (j.is_object()) run.result = j;
  }
  return run;
}

// Starts mock_device on dir/imu (rig dir/rig.sock, flash dir/`flash`, seed 7) and waits
// until it is ready.
inline std::unique_ptr<Process> start_mock_device_on_flash(const TempDir& dir, const std::string& flash,
                                                           std::vector<std::string> extra, const std::string& log) {
  std::vector<std::string> args = {Binaries{}.mock,   "--pty", dir / "imu", "--rig",     dir / "rig.sock",
                                   "--seed",          "7",     "--flash",   dir / flash, "--truth-out",
                                   dir / "truth.json"};
  args.insert(args.end(), extra.begin(), extra.end());
  auto p = std::make_unique<Process>(args, dir / log);
  wait_for([&] { return p->output().find("ready") != std::string::npos; }, 10.0);
  return p;
}

// The same on dir/flash.bin.
inline std::unique_ptr<Process> start_mock_device(const TempDir& dir, std::vector<std::string> extra,
                                                  const std::string& log) {
  return start_mock_device_on_flash(dir, "flash.bin", std::move(extra), log);
}

// Starts `binary` with `args` (its arguments) and waits until dir/calibd.sock answers.
inline std::unique_ptr<Process> start_calibd_args(const TempDir& dir, std::vector<std::string> args,
                                                  const std::string& log_name,
                                                  const std::string& binary = Binaries{}.calibd) {
  args.insert(args.begin(), binary);
  auto p = std::make_unique<Process>(args, dir / log_name);
  wait_for([&] { return Varlink(dir / "calibd.sock").ok(); }, 10.0);
  return p;
}

// Starts calibd on dir/calibd.sock with dir/calibd.db and waits until its socket answers.
inline std::unique_ptr<Process> start_calibd(const TempDir& dir, const std::vector<std::string>& device_specs,
                                             const std::string& log_name = "calibd.log") {
  std::vector<std::string> args = {"--socket",      dir / "calibd.sock", "--db", dir / "calibd.db",
                                   "--no-discover", "--log-level",       "info"};
  for (const auto& s : device_specs) {
    args.push_back("--device");
    args.push_back(s);
  }
  return start_calibd_args(dir, std::move(args), log_name);
}

// Waits until ListDevices shows `count` devices streaming; returns their serials.
inline std::vector<std::string> wait_devices(const TempDir& dir, std::size_t count, double timeout_s = 15.0) {
  std::vector<std::string> serials;
  wait_for(
      [&] {
        Varlink v(dir / "calibd.sock");
        if (!v.ok()) return false;
        auto r = v.call("io.calibd.ListDevices", json::object());
        serials.clear();
        for (const auto& d : r["parameters"]["devices"]) {
          if (d["state"] != "gone") serials.push_back(d["serial"].get<std::string>());
        }
        return serials.size() >= count;
      },
      timeout_s);
  std::sort(serials.begin(), serials.end());
  return serials;
}

// A mock_device and the calibd on it, and the serials of the devices that stream.
struct SimStation {
  std::unique_ptr<Process> mock;
  std::unique_ptr<Process> calibd;
  std::vector<std::string> serials;
};

// start_mock_device (log mock.log) and start_calibd on dir/imu, once its device streams
// (serials empty if it does not).
inline SimStation start_one_device_station(const TempDir& dir) {
  SimStation st;
  st.mock = start_mock_device(dir, {}, "mock.log");
  st.calibd = start_calibd(dir, {dir / "imu"});
  st.serials = wait_devices(dir, 1);
  return st;
}

// Starts a detached 12-pose m9 session on `serials` (with `extra` parameters): the calling
// connection closes on return, and the test drives the session from others.
inline json start_detached_session(const TempDir& dir, const std::vector<std::string>& serials,
                                   const json& extra = json::object()) {
  Varlink ctl(dir / "calibd.sock");
  json params = {{"devices", serials}, {"plan", "12"}, {"model", "m9"}, {"collect_s", 0.5}, {"detach", true}};
  params.update(extra);
  return ctl.call("io.calibd.StartSession", params);
}

// The device's active calibration as `calibctl device-info --json` shows it (null when it
// has none, "unreadable" when the output is not JSON); `tag` names the output file.
// `calibctl device-info SERIAL --json` (its output kept as device-info-TAG.out); {} on failure.
inline json device_info_json(const TempDir& dir, const std::string& serial, const std::string& tag) {
  auto [rc, out] = run_calibctl(dir, {"device-info", "--socket", dir / "calibd.sock", serial, "--json"}, 20,
                                "device-info-" + tag + ".out");
  EXPECT_EQ(rc, 0) << out;
  const json j = json::parse(out, nullptr, false);
  return j.is_object() ? j : json::object();
}

inline json device_calibration(const TempDir& dir, const std::string& serial, const std::string& tag) {
  auto [rc, out] = run_calibctl(dir, {"device-info", "--socket", dir / "calibd.sock", serial, "--json"}, 20,
                                "device-info-" + tag + ".out");
  EXPECT_EQ(rc, 0) << out;
  const json j = json::parse(out, nullptr, false);
  return j.is_object() ? j["calibration"] : json("unreadable");
}

}  // namespace calib::simtest
