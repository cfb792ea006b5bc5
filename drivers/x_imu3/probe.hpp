// SPDX-License-Identifier: MIT
// x-IMU3 probe classifier over received bytes. Problem: decide whether an unknown port is an
// x-IMU3 without trusting one line (text-stream devices also print "X,1,2,3"-like lines).
// Identified by a valid ping reply (the only proof of identity, it carries the serial), or
// passively by kMinDataMessages data messages whose ids and argument counts match the
// table with fewer rejected messages than accepted ones. "Not an x-IMU3" once the byte
// budget passed without that. The ping itself ({"ping":null}) is the caller's to send.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <utility>

#include "x_imu3/commands.hpp"
#include "x_imu3/framing.hpp"

namespace calib::drivers::ximu3 {

enum class ProbeVerdict : std::uint8_t { kNeedMore, kXImu3, kNotXImu3 };

struct ProbeResult {
  ProbeVerdict verdict = ProbeVerdict::kNeedMore;
  std::optional<PingReply> ping;  // set when identified by the ping reply
  std::uint64_t data_messages = 0;
  std::uint64_t rejected = 0;
};

inline constexpr std::uint64_t kMinDataMessages = 5;

class Probe {
 public:
  explicit Probe(std::size_t budget_bytes = 4096) : budget_(budget_bytes) {}
  ProbeResult feed(std::span<const std::uint8_t> bytes);
  const ProbeResult& result() const noexcept { return result_; }

 private:
  MessageSplitter splitter_;
  std::size_t budget_;
  std::size_t seen_ = 0;
  bool first_ = true;  // the first message may be torn: not counted against the port
  ProbeResult result_;
};

std::vector<std::uint8_t> ping_command();

}  // namespace calib::drivers::ximu3
