// SPDX-License-Identifier: MIT
// Runs the built calibctl with arguments and returns its stdout and exit status (replay tests).
#pragma once

#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <string>

#include "test_paths.hpp"

namespace calib::test {

struct CalibctlRun {
  std::string out;
  int status = -1;
};

inline CalibctlRun run_calibctl(const std::string& args) {
  const std::string cmd = binary_dir() + "/tools/calibctl " + args + " 2>/dev/null";
  CalibctlRun r;
  FILE* pipe = popen(cmd.c_str(), "r");
  if (pipe == nullptr) return r;
  std::array<char, 4096> buf{};
  while (std::size_t n = std::fread(buf.data(), 1, buf.size(), pipe)) r.out.append(buf.data(), n);
  const int st = pclose(pipe);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

}  // namespace calib::test
