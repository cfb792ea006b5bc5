// SPDX-License-Identifier: MIT
// WitMotion probe classifier over received bytes. Problem: random bytes contain 0x55 and
// pass the 8-bit checksum one time in 256, so one packet proves nothing. Identified by a
// 0x5F reply to the version read (read_register(kRegVersion), the caller sends it), or
// passively by kMinPackets valid packets of known output types outnumbering checksum
// failures; "not WitMotion" once the byte budget passed without that.
#pragma once

#include <cstdint>
#include <optional>
#include <span>

#include "witmotion/packets.hpp"

namespace calib::drivers::witmotion {

enum class ProbeVerdict : std::uint8_t { kNeedMore, kWitMotion, kNotWitMotion };

struct ProbeResult {
  ProbeVerdict verdict = ProbeVerdict::kNeedMore;
  std::optional<std::uint16_t> version;  // register 0x2E when the 0x5F reply was seen
  std::uint64_t packets = 0;
};

inline constexpr std::uint64_t kMinPackets = 4;

class Probe {
 public:
  explicit Probe(std::size_t budget_bytes = 1024) : budget_(budget_bytes) {}
  ProbeResult feed(std::span<const std::uint8_t> bytes);

 private:
  PacketParser parser_;
  std::size_t budget_;
  std::size_t seen_ = 0;
  ProbeResult result_;
};

}  // namespace calib::drivers::witmotion
