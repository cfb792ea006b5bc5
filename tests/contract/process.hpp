// SPDX-License-Identifier: MIT
// Helpers of the tests that run the real binaries: a child process with its output in a log
// file (SIGTERM, then SIGKILL, on stop), polling with a deadline, reading a file whole, and
// calibd on one device.
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace calib::contract {

inline std::string file_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

class Process {
 public:
  explicit Process(std::vector<std::string> argv, const std::string& log) {
    pid_ = ::fork();
    if (pid_ == 0) {
      const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      if (fd >= 0) {
        ::dup2(fd, 1);
        ::dup2(fd, 2);
      }
      std::vector<char*> args;
      for (auto& a : argv) args.push_back(a.data());
      args.push_back(nullptr);
      ::execv(args[0], args.data());
      _exit(127);
    }
  }
  ~Process() { stop(); }
  int stop() {
    if (pid_ <= 0) return status_;
    ::kill(pid_, SIGTERM);
    for (int i = 0; i < 500; ++i) {
      if (::waitpid(pid_, &status_, WNOHANG) == pid_) {
        pid_ = -1;
        return status_;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    ::kill(pid_, SIGKILL);
    ::waitpid(pid_, &status_, 0);
    pid_ = -1;
    return status_;
  }
  bool alive() const { return pid_ > 0 && ::waitpid(pid_, nullptr, WNOHANG) == 0; }

 private:
  pid_t pid_ = -1;
  int status_ = -1;
};

template <typename Pred>
bool wait_for(Pred pred, std::chrono::milliseconds limit) {
  const auto end = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < end) {
    if (pred()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return pred();
}

// Starts `bin_dir`/daemon/calibd on `socket` with `dir`/calibd.db and the one device
// `device` (no discovery, `log_level`, its log in `dir`/calibd.log) and waits up to 10 s
// for the socket to appear.
inline std::unique_ptr<Process> start_calibd_on_device(const std::string& bin_dir, const std::string& dir,
                                                       const std::string& socket, const std::string& device,
                                                       const std::string& log_level) {
  auto daemon = std::make_unique<Process>(
      std::vector<std::string>{bin_dir + "/daemon/calibd", "--socket", socket, "--db", dir + "/calibd.db", "--device",
                               device, "--no-discover", "--log-level", log_level},
      dir + "/calibd.log");
  wait_for([&] { return std::filesystem::exists(socket); }, std::chrono::seconds(10));
  return daemon;
}

}  // namespace calib::contract
