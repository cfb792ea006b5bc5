// SPDX-License-Identifier: MIT
// Recorded device traffic (both directions, timestamped), format v1
// (docs/mock-device.md "Traffic log format"):
//   # calibd-traffic v1
//   # device: <model> serial=<serial>
//   # firmware: <firmware version>
//   # scenario: <free text>
//   <t_us> h2d|d2h <hex bytes>
// t_us counts from the start of the recording; lines are in time order; a chunk is what
// one read()/write() moved. The reader survives comments, blank lines and CRLF, and
// reports the first malformed line instead of guessing.
#pragma once

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "calib/result.hpp"

namespace calib::mock {

enum class Direction { kHostToDevice, kDeviceToHost };

struct TrafficChunk {
  std::uint64_t t_us = 0;
  Direction dir = Direction::kDeviceToHost;
  std::vector<std::uint8_t> bytes;
};

struct TrafficLog {
  std::string device;
  std::string firmware;
  std::string scenario;
  std::vector<TrafficChunk> chunks;
};

Result<TrafficLog> read_traffic_log(const std::filesystem::path& path);

class TrafficRecorder {
 public:
  static Result<std::unique_ptr<TrafficRecorder>> open(const std::filesystem::path& path, const std::string& device,
                                                       const std::string& firmware, const std::string& scenario);
  void add(std::uint64_t t_us, Direction dir, const std::uint8_t* data, std::size_t len);

 private:
  std::ofstream out_;
};

}  // namespace calib::mock
