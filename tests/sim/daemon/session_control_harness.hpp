// SPDX-License-Identifier: MIT
// Helpers of the session-control sim tests (on top of sim_harness.hpp): calibd with extra
// arguments on the mock device and its rig, child processes run as another uid (fork, setgid,
// setuid, exec: the tests run as root and need a second and third user on the socket), and
// small queries of the daemon's session list.
#pragma once

#include <grp.h>
#include <sys/stat.h>

#include <algorithm>
#include <csignal>

#include "sim_harness.hpp"

namespace calib::simtest {

// calibd on dir/calibd.sock and dir/calibd.db with one mock device and `extra` arguments.
inline std::unique_ptr<Process> start_calibd_with(const TempDir& dir, std::vector<std::string> extra,
                                                  const std::string& log = "calibd.log") {
  std::vector<std::string> args = {"--socket",      dir / "calibd.sock", "--db",     dir / "calibd.db",
                                   "--no-discover", "--device",          dir / "imu"};
  args.insert(args.end(), extra.begin(), extra.end());
  return start_calibd_args(dir, std::move(args), log);
}

// The same as start_one_device_station, calibd started by start_calibd_with(`calibd_extra`).
inline SimStation start_one_device_station_with(const TempDir& dir, std::vector<std::string> calibd_extra) {
  SimStation st;
  st.mock = start_mock_device(dir, {}, "mock.log");
  st.calibd = start_calibd_with(dir, std::move(calibd_extra));
  st.serials = wait_devices(dir, 1);
  return st;
}

// Who a child process runs as: a bare uid (gid = uid, no supplementary groups), or a real
// user's uid, primary gid and groups.
struct Credentials {
  uid_t uid = 0;
  gid_t gid = 0;
  std::vector<gid_t> groups;
};

// A child process run with `who`'s credentials (fork, setgroups, setgid, setuid, exec) and a
// minimal environment; stdout and stderr go to `out_file`.
class UidProcess : public Process {
 public:
  UidProcess(uid_t uid, std::vector<std::string> args, const std::string& out_file,
             std::vector<std::string> env = {"PATH=/usr/bin:/bin"})
      : UidProcess(Credentials{uid, uid, {}}, std::move(args), out_file, std::move(env)) {}
  UidProcess(const Credentials& who, std::vector<std::string> args, const std::string& out_file,
             std::vector<std::string> env = {"PATH=/usr/bin:/bin"})
      : Process(out_file) {
    pid_ = ::fork();
    if (pid_ == 0) {
      const int fd = ::open(out_file.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0666);
      if (fd >= 0) {
        ::dup2(fd, 1);
        ::dup2(fd, 2);
      }
      if (::setgroups(who.groups.size(), who.groups.data()) != 0 || ::setgid(who.gid) != 0 || ::setuid(who.uid) != 0) {
        _exit(126);
      }
      std::vector<char*> argv;
      for (auto& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      std::vector<char*> envp;
      for (auto& e : env) envp.push_back(e.data());
      envp.push_back(nullptr);
      ::execve(argv[0], argv.data(), envp.data());
      _exit(127);
    }
  }
};

// Runs calibctl as `who` to completion: {exit status, output}.
inline std::pair<int, std::string> run_calibctl_as(const Credentials& who, const TempDir& dir,
                                                   std::vector<std::string> args, const std::string& out_name,
                                                   double timeout_s = 20.0) {
  args.insert(args.begin(), Binaries{}.calibctl);
  UidProcess p(who, args, dir / out_name);
  const int rc = p.wait(timeout_s);
  return {rc, p.output()};
}

inline std::pair<int, std::string> run_calibctl_as(uid_t uid, const TempDir& dir, std::vector<std::string> args,
                                                   const std::string& out_name, double timeout_s = 20.0) {
  return run_calibctl_as(Credentials{uid, uid, {}}, dir, std::move(args), out_name, timeout_s);
}

// One varlink call made as `uid` from a forked child; its reply ({"parameters"} or
// {"error"}), or {"error": "no reply"} when the call failed.
inline json varlink_call_as(uid_t uid, const std::string& socket, const std::string& method, const json& params) {
  int fds[2];
  if (::pipe(fds) != 0) return {{"error", "pipe failed"}};
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::close(fds[0]);
    json r = {{"error", "setuid failed"}};
    if (::setgroups(0, nullptr) == 0 && ::setgid(uid) == 0 && ::setuid(uid) == 0) {
      Varlink v(socket);
      r = v.ok() ? v.call(method, params) : json{{"error", "no reply"}};
    }
    const std::string text = r.dump();
    (void)!::write(fds[1], text.data(), text.size());
    _exit(0);
  }
  ::close(fds[1]);
  std::string out;
  char buf[4096];
  for (ssize_t n; (n = ::read(fds[0], buf, sizeof buf)) > 0;) out.append(buf, static_cast<std::size_t>(n));
  ::close(fds[0]);
  ::waitpid(pid, nullptr, 0);
  const json r = json::parse(out, nullptr, false);
  return r.is_object() ? r : json{{"error", "no reply"}};
}

// Lets every uid reach the daemon's socket (the daemon makes it 0660 in a 0750 directory).
inline void open_socket_to_everyone(const TempDir& dir) {
  ::chmod(dir.path.c_str(), 0755);
  ::chmod((dir / "calibd.sock").c_str(), 0666);
}

inline json session_summary(const TempDir& dir, const std::string& id) {
  Varlink v(dir / "calibd.sock");
  auto r = v.call("io.calibd.ListSessions", json::object());
  for (const auto& s : r["parameters"]["sessions"]) {
    if (s["session"] == id) return s;
  }
  return json();
}

// The newest session's id, once there is one (empty on timeout).
inline std::string wait_newest_session(const TempDir& dir, double timeout_s = 10.0) {
  std::string id;
  wait_for(
      [&] {
        Varlink v(dir / "calibd.sock");
        auto r = v.call("io.calibd.ListSessions", json::object());
        if (!r.contains("parameters") || r["parameters"]["sessions"].empty()) return false;
        id = r["parameters"]["sessions"][0]["session"].get<std::string>();
        return true;
      },
      timeout_s);
  return id;
}

inline bool is_terminal_state(const json& state) {
  return state == "done" || state == "aborted" || state == "failed";
}

inline json device_entry(const TempDir& dir) {
  Varlink v(dir / "calibd.sock");
  auto r = v.call("io.calibd.ListDevices", json::object());
  return r["parameters"]["devices"].empty() ? json() : r["parameters"]["devices"][0];
}

}  // namespace calib::simtest
