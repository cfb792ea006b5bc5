// SPDX-License-Identifier: MIT
// WitMotion probe classifier (see probe.hpp).
#include "witmotion/probe.hpp"

namespace calib::drivers::witmotion {

ProbeResult Probe::feed(std::span<const std::uint8_t> bytes) {
  if (result_.verdict != ProbeVerdict::kNeedMore) return result_;
  seen_ += bytes.size();
  parser_.feed(bytes, [&](const Packet& p) {
    if (p.type == kRegisterRead) {
      result_.version = static_cast<std::uint16_t>(p.words[0]);
      result_.verdict = ProbeVerdict::kWitMotion;
    } else if (p.type >= kTime && p.type <= 0x5A) {
      ++result_.packets;
    }
  });
  if (result_.verdict == ProbeVerdict::kNeedMore && result_.packets >= kMinPackets &&
      result_.packets > parser_.stats().checksum_errors) {
    result_.verdict = ProbeVerdict::kWitMotion;
  }
  if (result_.verdict == ProbeVerdict::kNeedMore && seen_ >= budget_) result_.verdict = ProbeVerdict::kNotWitMotion;
  return result_;
}

}  // namespace calib::drivers::witmotion
