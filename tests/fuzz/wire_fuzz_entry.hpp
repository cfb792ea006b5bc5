// SPDX-License-Identifier: MIT
// One fuzz input through the host-side wire codec: the entry function shared by the
// libFuzzer target (fuzz_wire) and the deterministic fuzz-smoke gtest.
#pragma once

#include <cstddef>
#include <cstdint>

namespace calib::proto::fuzz {

struct FuzzOutcome {
  std::size_t frames = 0;      // frames the decoder accepted
  std::size_t parsed = 0;      // payloads a parser accepted
  std::size_t violations = 0;  // property failures (must stay 0)
};

// Input layout: byte 0 selects the mode, the rest is the data.
//   mode 0: a byte stream for FrameDecoder (fed in two chunks split at byte 1);
//   mode 1: a sequence of 64-byte HID reports for hid_feed_report;
//   mode 2: byte 1 selects a payload parser, the rest is its payload.
// Properties checked: no crash or UB (under sanitizers); a payload a parser accepts
// re-encodes to the same bytes; an accepted frame re-encodes and decodes to itself.
FuzzOutcome run_one(const std::uint8_t* data, std::size_t size);

}  // namespace calib::proto::fuzz
