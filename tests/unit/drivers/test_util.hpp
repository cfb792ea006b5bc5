// SPDX-License-Identifier: MIT
// Helpers shared by the driver unit tests: pty pairs, temp dirs, fd counting.
#pragma once

#include <dirent.h>
#include <fcntl.h>
#include <pty.h>
#include <termios.h>
#include <unistd.h>

#include <filesystem>
#include <string>

namespace calib::drivers::testing {

// Counts open fds of this process via /proc/self/fd.
inline int count_open_fds() {
  int n = 0;
  DIR* d = ::opendir("/proc/self/fd");
  if (d == nullptr) return -1;
  while (::readdir(d) != nullptr) ++n;
  ::closedir(d);
  return n;
}

// A pty pair: master fd kept by the test, slave path for the transport under test.
struct Pty {
  int master = -1;
  int keepalive = -1;
  std::string slave_path;
  Pty() {
    int slave = -1;
    char name[256];
    if (::openpty(&master, &slave, name, nullptr, nullptr) == 0) {
      termios tio{};
      ::tcgetattr(slave, &tio);
      ::cfmakeraw(&tio);
      ::tcsetattr(slave, TCSANOW, &tio);
      keepalive = slave;  // like the mock: the master never sees the last slave close
      slave_path = name;
      ::fcntl(master, F_SETFL, ::fcntl(master, F_GETFL) | O_NONBLOCK);
    }
  }
  ~Pty() {
    close_master();
    if (keepalive >= 0) ::close(keepalive);
  }
  void close_master() {
    if (master >= 0) ::close(master);
    master = -1;
  }
  Pty(const Pty&) = delete;
  Pty& operator=(const Pty&) = delete;
};

struct TempDir {
  std::filesystem::path path;
  TempDir() {
    std::string tmpl = (std::filesystem::temp_directory_path() / "calib-drv-XXXXXX").string();
    path = ::mkdtemp(tmpl.data());
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
};

}  // namespace calib::drivers::testing
