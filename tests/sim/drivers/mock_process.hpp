// SPDX-License-Identifier: MIT
// Starts the real mock_device binary as a child process for sim tests: a temp dir for its
// pty links and files, waits for its "ready" line, and kills and reaps it on destruction.
#pragma once

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

extern char** environ;

namespace calib::drivers::testing {

class MockProcess {
 public:
  // `extra` are appended to: --pty DIR/imu --seed 1 --stats-out DIR/stats.json
  explicit MockProcess(std::vector<std::string> extra) {
    std::string tmpl = (std::filesystem::temp_directory_path() / "calib-sim-drv-XXXXXX").string();
    dir_ = ::mkdtemp(tmpl.data());
    std::vector<std::string> args = {CALIB_MOCK_DEVICE,
                                     "--pty",
                                     (dir_ / "imu").string(),
                                     "--seed",
                                     "1",
                                     "--stats-out",
                                     (dir_ / "stats.json").string()};
    args.insert(args.end(), extra.begin(), extra.end());
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    int out[2];
    if (::pipe2(out, O_CLOEXEC) != 0) return;
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_adddup2(&fa, out[1], 1);
    const int rc = ::posix_spawn(&pid_, CALIB_MOCK_DEVICE, &fa, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&fa);
    ::close(out[1]);
    if (rc != 0) {
      pid_ = -1;
      ::close(out[0]);
      return;
    }
    // Wait for "ready" (the links exist by then).
    std::string seen;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    while (seen.find("ready") == std::string::npos && std::chrono::steady_clock::now() < deadline) {
      pollfd pfd{out[0], POLLIN, 0};
      if (::poll(&pfd, 1, 100) <= 0) continue;
      char buf[256];
      const ssize_t n = ::read(out[0], buf, sizeof buf);
      if (n <= 0) break;
      seen.append(buf, static_cast<std::size_t>(n));
    }
    ready_ = seen.find("ready") != std::string::npos;
    stdout_fd_ = out[0];
  }

  ~MockProcess() {
    kill(SIGKILL);
    if (stdout_fd_ >= 0) ::close(stdout_fd_);
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }

  bool ready() const { return ready_; }
  std::string pty(int index = -1) const {
    return (dir_ / ("imu" + (index < 0 ? std::string() : std::to_string(index)))).string();
  }
  const std::filesystem::path& dir() const { return dir_; }
  // The mock's --stats-out JSON as text (for failure messages); it rewrites it periodically.
  std::string stats_text() const {
    std::ifstream in(dir_ / "stats.json");
    return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }

  void kill(int sig) {
    if (pid_ <= 0) return;
    ::kill(pid_, sig);
    int st = 0;
    ::waitpid(pid_, &st, 0);
    pid_ = -1;
  }

  MockProcess(const MockProcess&) = delete;
  MockProcess& operator=(const MockProcess&) = delete;

 private:
  std::filesystem::path dir_;
  pid_t pid_ = -1;
  int stdout_fd_ = -1;
  bool ready_ = false;
};

}  // namespace calib::drivers::testing
