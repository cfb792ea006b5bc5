// SPDX-License-Identifier: MIT
// Test helper: realistic random frames (mostly sample batches as a streaming device sends,
// plus the other message types) together with the decoded content they must yield.
#pragma once

#include <cstdint>
#include <random>
#include <vector>

#include "calib/proto/wire.hpp"

namespace calib::proto::testing {

struct GenFrame {
  MsgType type{};
  std::uint16_t seq = 0;
  std::vector<std::uint8_t> payload;  // decoded payload
  std::vector<std::uint8_t> encoded;  // COBS bytes including the 0x00 delimiter
};

// A sample batch frame: `count` accel samples (gyro/temp per flags) of a device near 1 g.
GenFrame make_samples_frame(std::mt19937_64& rng, std::uint16_t seq, std::uint32_t first_seq, std::uint8_t flags,
                            std::size_t count);

// A random frame of any type: 80 % sample batches of random size, the rest INFO, CAL_INFO,
// ACK, NAK and empty requests.
GenFrame make_random_frame(std::mt19937_64& rng, std::uint16_t seq);

}  // namespace calib::proto::testing
