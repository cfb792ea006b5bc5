// SPDX-License-Identifier: MIT
// x-IMU3 ASCII and binary data message codec (see data_messages.hpp).
#include "x_imu3/data_messages.hpp"

#include <bit>
#include <charconv>
#include <cmath>
#include <cstdio>

#include "x_imu3/framing.hpp"

namespace calib::drivers::ximu3 {
namespace {

constexpr std::size_t kBinaryHeader = 9;  // id + u64 timestamp

bool counts_allow(char id, std::size_t n) {
  const auto allowed = allowed_arg_counts(id);
  if (!allowed) return true;
  for (std::size_t a : *allowed) {
    if (a == n) return true;
  }
  return false;
}

std::vector<std::string_view> split_commas(std::string_view s, std::size_t max_fields) {
  std::vector<std::string_view> out;
  while (out.size() + 1 < max_fields) {
    const auto c = s.find(',');
    if (c == std::string_view::npos) break;
    out.push_back(s.substr(0, c));
    s.remove_prefix(c + 1);
  }
  out.push_back(s);
  return out;
}

}  // namespace

std::optional<std::vector<std::size_t>> allowed_arg_counts(char id) noexcept {
  switch (id) {
    case 'I':
      return std::vector<std::size_t>{6};
    case 'T':
    case 'Y':
    case 'O':
      return std::vector<std::size_t>{1};
    case 'H':
    case 'M':
    case 'A':
      return std::vector<std::size_t>{3};
    case 'Q':
    case 'U':
      return std::vector<std::size_t>{4};
    case 'R':
      return std::vector<std::size_t>{9};
    case 'L':
    case 'E':
      return std::vector<std::size_t>{7, 3};  // manual/2024 logs: 7; API 2026: 3
    case 'B':
      return std::vector<std::size_t>{3, 4};
    case 'W':
      return std::vector<std::size_t>{2};
    default:
      return std::nullopt;
  }
}

bool is_string_message(char id) noexcept {
  return id == 'N' || id == 'F' || id == 'S' || id == 'C';
}

Result<DataMessage> parse_ascii_data(std::span<const std::uint8_t> message) {
  const std::string_view s = as_text(message);
  if (s.size() < 3 || s[0] < 'A' || s[0] > 'Z' || s[1] != ',') {
    return fail(ErrorCode::kProtocol, "x-imu3: not an ASCII data message");
  }
  DataMessage m;
  m.id = s[0];
  const auto fields = split_commas(s.substr(2), is_string_message(m.id) ? 2 : 64);
  const std::string_view ts = fields[0];
  auto [p, ec] = std::from_chars(ts.data(), ts.data() + ts.size(), m.timestamp_us);
  if (ts.empty() || ec != std::errc() || p != ts.data() + ts.size()) {
    return fail(ErrorCode::kProtocol, "x-imu3: bad timestamp");
  }
  if (is_string_message(m.id)) {
    if (fields.size() == 2) m.text = std::string(fields[1]);
    return m;
  }
  for (std::size_t i = 1; i < fields.size(); ++i) {
    const std::string_view f = fields[i];
    double v = 0.0;
    auto [q, e] = std::from_chars(f.data(), f.data() + f.size(), v);
    if (f.empty() || e != std::errc() || q != f.data() + f.size() || !std::isfinite(v)) {
      return fail(ErrorCode::kProtocol, "x-imu3: argument " + std::to_string(i) + " is not a number");
    }
    m.args.push_back(v);
  }
  if (!counts_allow(m.id, m.args.size())) {
    return fail(ErrorCode::kProtocol, std::string("x-imu3: wrong argument count for '") + m.id + "'");
  }
  return m;
}

Result<DataMessage> parse_binary_data(std::span<const std::uint8_t> message) {
  auto body = unstuff(message);
  if (!body) return std::unexpected(body.error());
  const auto& b = *body;
  if (b.size() < kBinaryHeader || b[0] < 0x80 + 'A' || b[0] > 0x80 + 'Z') {
    return fail(ErrorCode::kProtocol, "x-imu3: not a binary data message");
  }
  DataMessage m;
  m.id = static_cast<char>(b[0] - 0x80);
  for (int i = 8; i >= 1; --i) m.timestamp_us = (m.timestamp_us << 8) | b[static_cast<std::size_t>(i)];
  if (is_string_message(m.id)) {
    for (std::size_t i = kBinaryHeader; i < b.size() && b[i] != 0; ++i) m.text.push_back(static_cast<char>(b[i]));
    return m;
  }
  if ((b.size() - kBinaryHeader) % 4 != 0) return fail(ErrorCode::kProtocol, "x-imu3: binary length not 9 + 4n");
  for (std::size_t at = kBinaryHeader; at < b.size(); at += 4) {
    const std::uint32_t bits =
        b[at] | (b[at + 1] << 8) | (b[at + 2] << 16) | (static_cast<std::uint32_t>(b[at + 3]) << 24);
    const float v = std::bit_cast<float>(bits);
    if (!std::isfinite(v)) return fail(ErrorCode::kProtocol, "x-imu3: non-finite argument");
    m.args.push_back(static_cast<double>(v));
  }
  if (!counts_allow(m.id, m.args.size())) {
    return fail(ErrorCode::kProtocol, std::string("x-imu3: wrong binary length for '") + m.id + "'");
  }
  return m;
}

Result<DataMessage> parse_data(std::span<const std::uint8_t> message) {
  switch (message_kind(message)) {
    case MessageKind::kAscii:
      return parse_ascii_data(message);
    case MessageKind::kBinary:
      return parse_binary_data(message);
    default:
      return fail(ErrorCode::kProtocol, "x-imu3: not a data message");
  }
}

std::vector<std::uint8_t> encode_ascii_data(const DataMessage& m) {
  std::string s(1, m.id);
  s += ',' + std::to_string(m.timestamp_us);
  if (is_string_message(m.id)) {
    s += ',' + m.text;
  } else {
    char buf[48];
    for (double v : m.args) {
      std::snprintf(buf, sizeof buf, ",%.4f", v);
      s += buf;
    }
  }
  std::vector<std::uint8_t> out(s.begin(), s.end());
  out.push_back(kEnd);
  return out;
}

std::vector<std::uint8_t> encode_binary_data(const DataMessage& m) {
  std::vector<std::uint8_t> body;
  body.push_back(static_cast<std::uint8_t>(0x80 + m.id));
  for (int i = 0; i < 8; ++i) body.push_back(static_cast<std::uint8_t>(m.timestamp_us >> (8 * i)));
  if (is_string_message(m.id)) {
    body.insert(body.end(), m.text.begin(), m.text.end());
  } else {
    for (double v : m.args) {
      const auto bits = std::bit_cast<std::uint32_t>(static_cast<float>(v));
      for (int i = 0; i < 4; ++i) body.push_back(static_cast<std::uint8_t>(bits >> (8 * i)));
    }
  }
  return stuff(body);
}

Result<InertialSample> to_inertial(const DataMessage& m) {
  if (m.id != kInertial || m.args.size() != 6) return fail(ErrorCode::kInvalidArgument, "x-imu3: not Inertial");
  InertialSample s;
  s.timestamp_us = m.timestamp_us;
  for (std::size_t i = 0; i < 3; ++i) {
    s.gyro_dps[i] = m.args[i];
    s.accel_g[i] = m.args[3 + i];
  }
  return s;
}

DataMessage from_inertial(const InertialSample& s) {
  DataMessage m;
  m.id = kInertial;
  m.timestamp_us = s.timestamp_us;
  m.args = {s.gyro_dps[0], s.gyro_dps[1], s.gyro_dps[2], s.accel_g[0], s.accel_g[1], s.accel_g[2]};
  return m;
}

}  // namespace calib::drivers::ximu3
