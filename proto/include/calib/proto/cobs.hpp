// SPDX-License-Identifier: MIT
// Consistent Overhead Byte Stuffing (Cheshire & Baker, 1999): turns any byte string into
// one without 0x00, so 0x00 can delimit frames and a receiver resynchronises on it.
// Overhead is at most one byte per 254 input bytes plus one. These are the pure functions
// the frame codec uses; they carry no delimiter (encode_frame appends it).
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "calib/result.hpp"

namespace calib::proto {

// Worst-case encoded size of n input bytes (without the 0x00 delimiter).
constexpr std::size_t cobs_max_encoded_size(std::size_t n) noexcept {
  return n + n / 254 + 1;
}

// Encodes `in` into `out`; the result contains no 0x00. Fails if `out` is too small.
Result<std::size_t> cobs_encode(std::span<const std::uint8_t> in, std::span<std::uint8_t> out);

// Decodes one COBS block sequence (no delimiter inside). Fails on a 0x00 byte, a code
// pointing past the end, or an `out` that is too small. `out` may alias `in` (in place).
Result<std::size_t> cobs_decode(std::span<const std::uint8_t> in, std::span<std::uint8_t> out);

}  // namespace calib::proto
