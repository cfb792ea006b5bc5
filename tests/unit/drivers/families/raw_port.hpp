// SPDX-License-Identifier: MIT
// Test helper: a raw-mode pty client that moves bytes only (the family codecs under test
// do all the protocol work), plus the truth-file arithmetic the simulator tests share.
#pragma once

#include <fcntl.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <Eigen/Dense>
#include <cerrno>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <thread>
#include <vector>

namespace calib::drivers::test {

class RawPort {
 public:
  explicit RawPort(const std::string& path) {
    fd_ = ::open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
    if (fd_ < 0) return;
    termios tio{};
    ::tcgetattr(fd_, &tio);
    ::cfmakeraw(&tio);
    ::tcsetattr(fd_, TCSANOW, &tio);
  }
  ~RawPort() {
    if (fd_ >= 0) ::close(fd_);
  }
  RawPort(const RawPort&) = delete;
  RawPort& operator=(const RawPort&) = delete;
  bool ok() const { return fd_ >= 0; }

  void write(std::span<const std::uint8_t> bytes) {
    std::size_t done = 0;
    while (done < bytes.size()) {
      const ssize_t n = ::write(fd_, bytes.data() + done, bytes.size() - done);
      if (n > 0) {
        done += static_cast<std::size_t>(n);
      } else {
        pollfd p{fd_, POLLOUT, 0};
        ::poll(&p, 1, 50);
      }
    }
  }

  // Reads for up to `timeout`, handing each chunk to `sink`; stops early when sink returns true.
  bool read_until(std::chrono::milliseconds timeout, const std::function<bool(std::span<const std::uint8_t>)>& sink) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    std::uint8_t buf[4096];
    for (;;) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(end - std::chrono::steady_clock::now());
      if (left.count() <= 0) return false;
      pollfd p{fd_, POLLIN, 0};
      ::poll(&p, 1, static_cast<int>(std::min<long>(left.count(), 50)));
      const ssize_t n = ::read(fd_, buf, sizeof buf);
      if (n > 0 && sink(std::span<const std::uint8_t>(buf, static_cast<std::size_t>(n)))) return true;
    }
  }

  // True once the other side vanished (the pty master closed: POLLHUP, or read → 0 / EIO).
  bool wait_hangup(std::chrono::milliseconds timeout) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    std::uint8_t buf[4096];
    while (std::chrono::steady_clock::now() < end) {
      pollfd p{fd_, POLLIN, 0};
      ::poll(&p, 1, 50);
      if (p.revents & (POLLHUP | POLLERR)) return true;
      const ssize_t n = ::read(fd_, buf, sizeof buf);
      if (n == 0 || (n < 0 && errno == EIO)) return true;
    }
    return false;
  }

  // Discards whatever is buffered.
  void drain() {
    std::uint8_t buf[4096];
    while (::read(fd_, buf, sizeof buf) > 0) {
    }
  }

 private:
  int fd_ = -1;
};

// Opens `path` once it exists again (a re-enumerated USB device), within timeout.
inline std::unique_ptr<RawPort> reopen(const std::string& path, std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    auto p = std::make_unique<RawPort>(path);
    if (p->ok()) return p;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return nullptr;
}

// The raw value the truth predicts for a still device whose specific force is g·dir:
// u = K⁻¹·a + b, in counts.
inline Eigen::Vector3d expected_counts(const nlohmann::json& truth, const Eigen::Vector3d& dir) {
  Eigen::Matrix3d k;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) k(r, c) = truth["matrix"][r][c].get<double>();
  }
  Eigen::Vector3d b(truth["bias"][0].get<double>(), truth["bias"][1].get<double>(), truth["bias"][2].get<double>());
  return k.inverse() * (truth["g"].get<double>() * dir) + b;
}

}  // namespace calib::drivers::test
