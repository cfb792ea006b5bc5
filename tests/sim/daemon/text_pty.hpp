// SPDX-License-Identifier: MIT
// A pty that prints one line over and over, for the sim tests of text-stream and discovery.
#pragma once

#include <fcntl.h>
#include <pty.h>
#include <termios.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <string>
#include <thread>

namespace calib::simtest {

// A pty whose master side prints `line` every 20 ms until destruction.
class TextPty {
 public:
  explicit TextPty(std::string line) : line_(std::move(line)) {
    char name[256];
    int slave = -1;
    if (::openpty(&master_, &slave, name, nullptr, nullptr) != 0) return;
    termios tio{};
    ::tcgetattr(slave, &tio);
    ::cfmakeraw(&tio);
    ::tcsetattr(slave, TCSANOW, &tio);
    slave_ = slave;  // kept open: the master never sees the last slave close
    path_ = name;
    ::fcntl(master_, F_SETFL, ::fcntl(master_, F_GETFL) | O_NONBLOCK);
    writer_ = std::thread([this] {
      while (!stop_) {
        (void)!::write(master_, line_.data(), line_.size());
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
    });
  }
  ~TextPty() {
    stop_ = true;
    if (writer_.joinable()) writer_.join();
    if (master_ >= 0) ::close(master_);
    if (slave_ >= 0) ::close(slave_);
  }
  TextPty(const TextPty&) = delete;
  TextPty& operator=(const TextPty&) = delete;
  const std::string& path() const { return path_; }

 private:
  std::string line_;
  int master_ = -1;
  int slave_ = -1;
  std::string path_;
  std::atomic<bool> stop_{false};
  std::thread writer_;
};

}  // namespace calib::simtest
