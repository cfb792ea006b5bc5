// SPDX-License-Identifier: MIT
// The default socket rule of calibd and its clients (see socket_path.hpp).
#include "calib/socket_path.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>

namespace calib {

std::string daemon_default_socket_path() {
  if (::geteuid() == 0) return kSystemSocketPath;
  if (const char* xdg = std::getenv("XDG_RUNTIME_DIR"); xdg != nullptr && *xdg != '\0') {
    return std::string(xdg) + "/calibd/calibd.sock";
  }
  return "/tmp/calibd-" + std::to_string(::geteuid()) + "/calibd.sock";
}

std::vector<std::string> client_socket_candidates() {
  std::vector<std::string> out{daemon_default_socket_path()};
  if (out.front() != kSystemSocketPath) out.emplace_back(kSystemSocketPath);
  return out;
}

std::string client_default_socket_path() {
  const auto candidates = client_socket_candidates();
  for (const auto& path : candidates) {
    struct stat st {};
    if (::stat(path.c_str(), &st) == 0 && S_ISSOCK(st.st_mode)) return path;
  }
  return candidates.front();
}

}  // namespace calib
