// SPDX-License-Identifier: MIT
// Passive MAVLink probe: classifies a port from bytes it sends unasked (flight controllers
// send HEARTBEAT at 1 Hz). Problem: an unknown port may carry garbage, another protocol,
// or MAVLink from a ground station or a companion computer rather than an autopilot.
// Verdict on the first HEARTBEAT whose autopilot field names a flight stack (ground
// stations send MAV_AUTOPILOT_INVALID and are ignored); "not MAVLink" once a byte budget
// has passed without one valid frame. The time budget (≥ 2 heartbeat periods) is the caller's.
#pragma once

#include <cstdint>
#include <span>

#include "mavlink/frame.hpp"

namespace calib::drivers::mavlink {

enum class ProbeVerdict : std::uint8_t { kNeedMore, kArduPilot, kPx4, kOtherAutopilot, kNotMavlink };

struct ProbeResult {
  ProbeVerdict verdict = ProbeVerdict::kNeedMore;
  std::uint8_t sysid = 0;
  std::uint8_t compid = 0;
  std::uint8_t autopilot = 0;
  std::uint8_t vehicle_type = 0;
  int version = 0;  // MAVLink framing version the heartbeat came in
};

class Probe {
 public:
  explicit Probe(std::size_t garbage_budget_bytes = 2048) : budget_(garbage_budget_bytes) {}
  // Feeds received bytes; returns the verdict so far (final once not kNeedMore).
  ProbeResult feed(std::span<const std::uint8_t> bytes);
  const ProbeResult& result() const noexcept { return result_; }

 private:
  FrameParser parser_;
  std::size_t budget_;
  std::size_t seen_ = 0;
  ProbeResult result_;
};

}  // namespace calib::drivers::mavlink
