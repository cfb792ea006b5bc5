// SPDX-License-Identifier: MIT
// The simulated flight controller's own MAVLink wire code, written from the protocol facts
// (device-protocols §3.1) independently of the driver's codec: a table-driven CRC-16/MCRF4XX,
// a byte-at-a-time receive state machine in the style of the reference C library (a frame
// with a bad CRC is dropped whole, an unknown message id is skipped by its length), and a
// v2 frame writer that trims trailing zero payload bytes.
#pragma once

#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace calib::mock::families::mav {

struct Packet {
  int version = 2;
  std::uint8_t sysid = 0;
  std::uint8_t compid = 0;
  std::uint32_t msgid = 0;
  std::vector<std::uint8_t> payload;  // zero-filled to the message's full length
};

// CRC_EXTRA and full payload length of the messages the simulator speaks; false if unknown.
bool message_spec(std::uint32_t msgid, std::uint8_t& crc_extra, std::uint8_t& full_len);

std::uint16_t crc16(std::span<const std::uint8_t> bytes, std::uint16_t crc);

std::vector<std::uint8_t> write_v2(std::uint8_t seq, std::uint8_t sysid, std::uint8_t compid, std::uint32_t msgid,
                                   std::vector<std::uint8_t> payload);

class Receiver {
 public:
  void feed(std::span<const std::uint8_t> bytes, const std::function<void(const Packet&)>& sink);
  std::uint64_t crc_errors() const noexcept { return crc_errors_; }

 private:
  std::vector<std::uint8_t> frame_;  // bytes of the frame being received
  std::size_t need_ = 0;             // total bytes of that frame once its header is known
  std::uint64_t crc_errors_ = 0;
};

// Little-endian packing.
class Writer {
 public:
  Writer& u8(std::uint8_t v) {
    b_.push_back(v);
    return *this;
  }
  Writer& u16(std::uint16_t v) { return u8(static_cast<std::uint8_t>(v)).u8(static_cast<std::uint8_t>(v >> 8)); }
  Writer& i16(std::int16_t v) { return u16(static_cast<std::uint16_t>(v)); }
  Writer& u32(std::uint32_t v) { return u16(static_cast<std::uint16_t>(v)).u16(static_cast<std::uint16_t>(v >> 16)); }
  Writer& u64(std::uint64_t v) { return u32(static_cast<std::uint32_t>(v)).u32(static_cast<std::uint32_t>(v >> 32)); }
  Writer& f32(float v);
  Writer& chars(std::string_view s, std::size_t n);
  std::vector<std::uint8_t> take() { return std::move(b_); }

 private:
  std::vector<std::uint8_t> b_;
};

std::uint16_t rd_u16(std::span<const std::uint8_t> p, std::size_t at);
float rd_f32(std::span<const std::uint8_t> p, std::size_t at);
std::string rd_chars(std::span<const std::uint8_t> p, std::size_t at, std::size_t n);

}  // namespace calib::mock::families::mav
