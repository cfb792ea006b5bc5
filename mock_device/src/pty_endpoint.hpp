// SPDX-License-Identifier: MIT
// Serial endpoint of a simulated device: a pseudo-terminal in raw mode whose slave path
// is published as a symlink (--pty PATH), removed again on destruction.
//
// Survives the host hanging up and reopening: the mock keeps its own descriptor of the
// slave open, so the master never sees EIO/POLLHUP when the last host closes; output
// written while no host listens stays in (or overflows) the pty buffer, and a write that
// would block is reported as such so the caller can drop instead of stalling.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>

#include "calib/result.hpp"

namespace calib::mock {

class PtyEndpoint {
 public:
  static Result<std::unique_ptr<PtyEndpoint>> create(const std::filesystem::path& link);
  ~PtyEndpoint();
  PtyEndpoint(const PtyEndpoint&) = delete;
  PtyEndpoint& operator=(const PtyEndpoint&) = delete;

  int fd() const noexcept { return master_; }
  const std::string& slave_path() const noexcept { return slave_path_; }
  // Reads what the host wrote; 0 when nothing is available.
  std::size_t read_some(std::span<std::uint8_t> buf) noexcept;
  // Writes as much as the pty accepts without blocking; returns the bytes written.
  std::size_t write_some(std::span<const std::uint8_t> bytes) noexcept;

 private:
  PtyEndpoint() = default;
  int master_ = -1;
  int slave_keepalive_ = -1;
  std::string slave_path_;
  std::filesystem::path link_;
};

}  // namespace calib::mock
