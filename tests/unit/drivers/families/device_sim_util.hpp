// SPDX-License-Identifier: MIT
// Test helper for the family device tests: open a device on a simulator's pty through the
// probe chain (no family named) and collect N samples from its ring.
#pragma once

#include <chrono>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "calib/drivers/registry.hpp"

namespace calib::drivers::test {

// family=auto: the probe chain decides (a tty spec without family= means calibd-wire).
inline Result<std::unique_ptr<Device>> open_unnamed(const std::string& pty, const std::string& opts = "") {
  auto spec = parse_device_spec("tty:" + pty + "?family=auto" + (opts.empty() ? "" : "&" + opts));
  if (!spec) return std::unexpected(spec.error());
  return open_device(*spec);
}

// Streams until `n` samples arrived (or `timeout`), then stops the stream.
inline std::vector<Sample> collect(Device& dev, std::size_t n, std::chrono::milliseconds timeout) {
  SampleRing ring(8192);
  std::vector<Sample> got;
  if (!dev.start_stream(ring)) return got;
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (got.size() < n && std::chrono::steady_clock::now() < end) {
    Sample s;
    while (ring.try_pop(s)) got.push_back(s);
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  (void)dev.stop_stream();
  return got;
}

}  // namespace calib::drivers::test
