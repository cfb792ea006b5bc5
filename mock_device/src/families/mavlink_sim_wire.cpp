// SPDX-License-Identifier: MIT
// Device-side MAVLink wire code of the flight-controller simulators (see mavlink_sim_wire.hpp).
#include "families/mavlink_sim_wire.hpp"

#include <array>
#include <bit>
#include <cstring>
#include <string>

namespace calib::mock::families::mav {
namespace {

struct Spec {
  std::uint32_t id;
  std::uint8_t extra;
  std::uint8_t len;
};
// From device-protocols §3.1 (full lengths include the extension fields).
constexpr std::array<Spec, 13> kSpecs{{{0, 50, 9},
                                       {20, 214, 20},
                                       {21, 159, 2},
                                       {22, 220, 25},
                                       {23, 168, 23},
                                       {26, 170, 24},
                                       {27, 144, 29},
                                       {76, 152, 33},
                                       {77, 143, 10},
                                       {105, 93, 63},
                                       {116, 76, 24},
                                       {129, 46, 24},
                                       {253, 83, 54}}};

std::array<std::uint16_t, 256> make_table() {
  std::array<std::uint16_t, 256> t{};
  for (unsigned i = 0; i < 256; ++i) {
    std::uint16_t c = static_cast<std::uint16_t>(i);
    for (int k = 0; k < 8; ++k)
      c = (c & 1) ? static_cast<std::uint16_t>((c >> 1) ^ 0x8408) : static_cast<std::uint16_t>(c >> 1);
    t[i] = c;
  }
  return t;
}

const std::array<std::uint16_t, 256>& table() {
  static const auto t = make_table();
  return t;
}

}  // namespace

bool message_spec(std::uint32_t msgid, std::uint8_t& crc_extra, std::uint8_t& full_len) {
  for (const auto& s : kSpecs) {
    if (s.id == msgid) {
      crc_extra = s.extra;
      full_len = s.len;
      return true;
    }
  }
  return false;
}

std::uint16_t crc16(std::span<const std::uint8_t> bytes, std::uint16_t crc) {
  for (std::uint8_t b : bytes) crc = static_cast<std::uint16_t>((crc >> 8) ^ table()[(crc ^ b) & 0xFF]);
  return crc;
}

std::vector<std::uint8_t> write_v2(std::uint8_t seq, std::uint8_t sysid, std::uint8_t compid, std::uint32_t msgid,
                                   std::vector<std::uint8_t> payload) {
  std::uint8_t extra = 0, len = 0;
  if (!message_spec(msgid, extra, len)) return {};
  payload.resize(len, 0);
  while (payload.size() > 1 && payload.back() == 0) payload.pop_back();
  std::vector<std::uint8_t> f{0xFD,
                              static_cast<std::uint8_t>(payload.size()),
                              0,
                              0,
                              seq,
                              sysid,
                              compid,
                              static_cast<std::uint8_t>(msgid & 0xFF),
                              static_cast<std::uint8_t>((msgid >> 8) & 0xFF),
                              static_cast<std::uint8_t>((msgid >> 16) & 0xFF)};
  f.insert(f.end(), payload.begin(), payload.end());
  std::uint16_t crc = crc16(std::span(f).subspan(1), 0xFFFF);
  crc = crc16(std::span(&extra, 1), crc);
  f.push_back(static_cast<std::uint8_t>(crc & 0xFF));
  f.push_back(static_cast<std::uint8_t>(crc >> 8));
  return f;
}

void Receiver::feed(std::span<const std::uint8_t> bytes, const std::function<void(const Packet&)>& sink) {
  for (std::uint8_t b : bytes) {
    if (frame_.empty()) {
      if (b == 0xFE || b == 0xFD) frame_.push_back(b);
      continue;
    }
    frame_.push_back(b);
    const bool v2 = frame_[0] == 0xFD;
    const std::size_t header = v2 ? 10 : 6;
    if (frame_.size() == header) {
      const std::size_t sig = (v2 && (frame_[2] & 0x01)) ? 13 : 0;
      need_ = header + frame_[1] + 2 + sig;
    }
    if (frame_.size() < header || frame_.size() < need_) continue;
    Packet p;
    p.version = v2 ? 2 : 1;
    const std::size_t len = frame_[1];
    p.sysid = v2 ? frame_[5] : frame_[3];
    p.compid = v2 ? frame_[6] : frame_[4];
    p.msgid = v2 ? (frame_[7] | (frame_[8] << 8) | (static_cast<std::uint32_t>(frame_[9]) << 16)) : frame_[5];
    std::uint8_t extra = 0, full = 0;
    if (message_spec(p.msgid, extra, full)) {
      std::uint16_t crc = crc16(std::span(frame_).subspan(1, header - 1 + len), 0xFFFF);
      crc = crc16(std::span(&extra, 1), crc);
      if ((crc & 0xFF) == frame_[header + len] && (crc >> 8) == frame_[header + len + 1]) {
        p.payload.assign(frame_.begin() + static_cast<std::ptrdiff_t>(header),
                         frame_.begin() + static_cast<std::ptrdiff_t>(header + std::min<std::size_t>(len, full)));
        p.payload.resize(full, 0);
        sink(p);
      } else {
        ++crc_errors_;
      }
    }
    frame_.clear();
    need_ = 0;
  }
}

Writer& Writer::f32(float v) {
  return u32(std::bit_cast<std::uint32_t>(v));
}

Writer& Writer::chars(std::string_view s, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) u8(i < s.size() ? static_cast<std::uint8_t>(s[i]) : 0);
  return *this;
}

std::uint16_t rd_u16(std::span<const std::uint8_t> p, std::size_t at) {
  return static_cast<std::uint16_t>(p[at] + 256 * p[at + 1]);
}

float rd_f32(std::span<const std::uint8_t> p, std::size_t at) {
  std::uint32_t v = 0;
  std::memcpy(&v, p.data() + at, 4);  // LE host assumed by the simulator (x86/ARM Linux)
  return std::bit_cast<float>(v);
}

std::string rd_chars(std::span<const std::uint8_t> p, std::size_t at, std::size_t n) {
  std::string s;
  for (std::size_t i = 0; i < n && p[at + i] != 0; ++i) s.push_back(static_cast<char>(p[at + i]));
  return s;
}

}  // namespace calib::mock::families::mav
