// SPDX-License-Identifier: MIT
// COBS encoder and decoder (see calib/proto/cobs.hpp).
//
// Decoding survives any input: a 0x00 inside the block sequence, a code byte that points
// past the end (a torn frame) and an output that would overflow are all reported, never
// read or written out of bounds. Block rule: code c (1..255) is followed by c−1 data
// bytes; a zero is implied after the block unless c == 0xFF or the block ends the input.
#include "calib/proto/cobs.hpp"

#include <cstring>

#include "cobs_core.hpp"

namespace calib::proto {
namespace detail {

std::size_t cobs_encode_core(const std::uint8_t* in, std::size_t n, std::uint8_t* out, std::size_t out_cap) noexcept {
  if (out_cap < cobs_max_encoded_size(n)) {
    return kCobsFailed;
  }
  std::size_t code_pos = 0;
  std::size_t w = 1;
  std::uint8_t code = 1;
  for (std::size_t i = 0; i < n; ++i) {
    if (in[i] == 0) {
      out[code_pos] = code;
      code_pos = w++;
      code = 1;
      continue;
    }
    out[w++] = in[i];
    if (++code == 0xFF) {
      out[code_pos] = code;
      code_pos = w++;
      code = 1;
    }
  }
  out[code_pos] = code;
  return w;
}

std::size_t cobs_decode_core(const std::uint8_t* in, std::size_t n, std::uint8_t* out, std::size_t out_cap) noexcept {
  // One vectorised scan for 0x00 up front (the stream decoder never passes any, since it
  // splits on them), so the block loop below is a plain copy.
  if (n != 0 && std::memchr(in, 0, n) != nullptr) {
    return kCobsFailed;
  }
  std::size_t r = 0;
  std::size_t w = 0;
  while (r < n) {
    const std::uint8_t code = in[r++];
    const std::size_t len = code - 1U;
    if (len > n - r || len > out_cap - w) {
      return kCobsFailed;
    }
    // Blocks are short in sample data (every small int32 holds zero bytes), so a forward
    // loop beats a memmove call; forward copying is safe in place because w < r.
    for (std::size_t i = 0; i < len; ++i) {
      out[w + i] = in[r + i];
    }
    w += len;
    r += len;
    if (code != 0xFF && r < n) {
      if (w >= out_cap) {
        return kCobsFailed;
      }
      out[w++] = 0;
    }
  }
  return w;
}

std::size_t cobs_decode_in_place(std::uint8_t* buf, std::size_t n, std::size_t out_cap) noexcept {
  if (n == 0) {
    return 0;
  }
  if (std::memchr(buf, 0, n) != nullptr) {
    return kCobsFailed;
  }
  // The decoded frame is the encoded bytes after the first code byte, with every later code
  // byte replaced by the zero it stands for: one walk over the code bytes, one memmove.
  std::size_t p = 0;
  std::size_t code = buf[0];
  while (p + code < n) {
    if (code == 0xFF) {
      // Rare: a 254-byte run followed by another block stands for no zero, so the bytes
      // shift. buf[1..p] is the decoded prefix (buf[p] already zeroed); decode the rest by copy.
      if (p > out_cap) {
        return kCobsFailed;
      }
      if (p > 0) {
        std::memmove(buf, buf + 1, p);
        buf[p] = 0xFF;
      }
      const std::size_t tail = cobs_decode_core(buf + p, n - p, buf + p, out_cap - p);
      return tail == kCobsFailed ? kCobsFailed : p + tail;
    }
    p += code;
    code = buf[p];  // read the next block's length before overwriting its code byte
    buf[p] = 0;
  }
  if (p + code != n || n - 1 > out_cap) {
    return kCobsFailed;  // the last block runs past the end (torn), or the frame is too long
  }
  std::memmove(buf, buf + 1, n - 1);
  return n - 1;
}

}  // namespace detail

Result<std::size_t> cobs_encode(std::span<const std::uint8_t> in, std::span<std::uint8_t> out) {
  const std::size_t n = detail::cobs_encode_core(in.data(), in.size(), out.data(), out.size());
  if (n == detail::kCobsFailed) {
    return fail(ErrorCode::kInvalidArgument, "cobs_encode: output buffer too small");
  }
  return n;
}

Result<std::size_t> cobs_decode(std::span<const std::uint8_t> in, std::span<std::uint8_t> out) {
  const std::size_t n = detail::cobs_decode_core(in.data(), in.size(), out.data(), out.size());
  if (n == detail::kCobsFailed) {
    return fail(ErrorCode::kProtocol, "cobs_decode: malformed block sequence or output too small");
  }
  return n;
}

}  // namespace calib::proto
