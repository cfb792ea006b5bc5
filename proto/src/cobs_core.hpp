// SPDX-License-Identifier: MIT
// Allocation-free, exception-free COBS core shared by cobs.cpp (Result API) and the
// streaming frame decoder, which must not allocate or throw per frame.
#pragma once

#include <cstddef>
#include <cstdint>
#include <limits>

namespace calib::proto::detail {

inline constexpr std::size_t kCobsFailed = std::numeric_limits<std::size_t>::max();

// Returns the encoded size, or kCobsFailed when `out_cap` is too small.
std::size_t cobs_encode_core(const std::uint8_t* in, std::size_t n, std::uint8_t* out, std::size_t out_cap) noexcept;

// Returns the decoded size, or kCobsFailed on malformed input / small output.
// `out` may equal `in`: every write lands at or before the byte just read.
std::size_t cobs_decode_core(const std::uint8_t* in, std::size_t n, std::uint8_t* out, std::size_t out_cap) noexcept;

// Decodes `buf[0..n)` in place into `buf` (the stream decoder's path); same result as
// cobs_decode_core(buf, n, buf, out_cap), but the usual frame needs only a walk over its
// code bytes and one memmove instead of a copy per block.
std::size_t cobs_decode_in_place(std::uint8_t* buf, std::size_t n, std::size_t out_cap) noexcept;

}  // namespace calib::proto::detail
