// SPDX-License-Identifier: MIT
// Little-endian byte writer/reader over fixed buffers, used by the payload codecs.
// The reader never reads past its span: an overrun sets a sticky failure flag and yields
// zeros, so a parser checks ok() once at the end instead of after every field.
#pragma once

#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>

namespace calib::proto::detail {

class ByteWriter {
 public:
  explicit ByteWriter(std::span<std::uint8_t> out) noexcept : out_(out) {}

  void put_u8(std::uint8_t v) noexcept { put_le(v, 1); }
  void put_u16(std::uint16_t v) noexcept { put_le(v, 2); }
  void put_u32(std::uint32_t v) noexcept { put_le(v, 4); }
  void put_u64(std::uint64_t v) noexcept { put_le(v, 8); }
  void put_i16(std::int16_t v) noexcept { put_le(static_cast<std::uint16_t>(v), 2); }
  void put_i32(std::int32_t v) noexcept { put_le(static_cast<std::uint32_t>(v), 4); }
  void put_f32(float v) noexcept { put_le(std::bit_cast<std::uint32_t>(v), 4); }
  void put_bytes(std::span<const std::uint8_t> bytes) noexcept {
    if (bytes.size() > out_.size() - pos_) {
      ok_ = false;
      return;
    }
    std::memcpy(out_.data() + pos_, bytes.data(), bytes.size());
    pos_ += bytes.size();
  }
  std::size_t size() const noexcept { return pos_; }
  bool ok() const noexcept { return ok_; }

 private:
  void put_le(std::uint64_t v, std::size_t n) noexcept {
    if (n > out_.size() - pos_) {
      ok_ = false;
      return;
    }
    for (std::size_t i = 0; i < n; ++i) {
      out_[pos_ + i] = static_cast<std::uint8_t>(v >> (8 * i));
    }
    pos_ += n;
  }

  std::span<std::uint8_t> out_;
  std::size_t pos_ = 0;
  bool ok_ = true;
};

class ByteReader {
 public:
  explicit ByteReader(std::span<const std::uint8_t> in) noexcept : in_(in) {}

  std::uint8_t u8() noexcept { return static_cast<std::uint8_t>(get_le(1)); }
  std::uint16_t u16() noexcept { return static_cast<std::uint16_t>(get_le(2)); }
  std::uint32_t u32() noexcept { return static_cast<std::uint32_t>(get_le(4)); }
  std::uint64_t u64() noexcept { return get_le(8); }
  std::int16_t i16() noexcept { return static_cast<std::int16_t>(u16()); }
  std::int32_t i32() noexcept { return static_cast<std::int32_t>(u32()); }
  float f32() noexcept { return std::bit_cast<float>(u32()); }
  // Returns the next n bytes, or an empty span (and failure) when fewer remain.
  std::span<const std::uint8_t> bytes(std::size_t n) noexcept {
    if (n > remaining()) {
      ok_ = false;
      pos_ = in_.size();
      return {};
    }
    auto s = in_.subspan(pos_, n);
    pos_ += n;
    return s;
  }
  std::size_t remaining() const noexcept { return in_.size() - pos_; }
  bool ok() const noexcept { return ok_; }

 private:
  std::uint64_t get_le(std::size_t n) noexcept {
    if (n > remaining()) {
      ok_ = false;
      pos_ = in_.size();
      return 0;
    }
    std::uint64_t v = 0;
    for (std::size_t i = 0; i < n; ++i) {
      v |= static_cast<std::uint64_t>(in_[pos_ + i]) << (8 * i);
    }
    pos_ += n;
    return v;
  }

  std::span<const std::uint8_t> in_;
  std::size_t pos_ = 0;
  bool ok_ = true;
};

}  // namespace calib::proto::detail
