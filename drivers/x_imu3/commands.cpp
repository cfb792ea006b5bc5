// SPDX-License-Identifier: MIT
// x-IMU3 JSON command codec and calibration model (see commands.hpp).
#include "x_imu3/commands.hpp"

#include <algorithm>
#include <cmath>

#include "x_imu3/framing.hpp"

namespace calib::drivers::ximu3 {
namespace {

template <std::size_t N>
Result<std::array<double, N>> numbers(const nlohmann::json& v, std::string_view key) {
  if (!v.is_array() || v.size() != N) {
    return fail(ErrorCode::kProtocol, "x-imu3: " + std::string(key) + " must be " + std::to_string(N) + " numbers");
  }
  std::array<double, N> out{};
  for (std::size_t i = 0; i < N; ++i) {
    if (!v[i].is_number()) return fail(ErrorCode::kProtocol, "x-imu3: " + std::string(key) + " has a non-number");
    out[i] = v[i].get<double>();
  }
  return out;
}

}  // namespace

std::vector<std::uint8_t> encode_command(std::string_view key, const nlohmann::json& value) {
  nlohmann::json j = nlohmann::json::object();
  j[std::string(key)] = value;
  const std::string s = j.dump();
  std::vector<std::uint8_t> out(s.begin(), s.end());
  out.push_back(kEnd);
  return out;
}

Result<CommandResponse> parse_response(std::span<const std::uint8_t> message) {
  const auto j = nlohmann::json::parse(as_text(message), nullptr, false);
  if (j.is_discarded() || !j.is_object() || j.size() != 1) {
    return fail(ErrorCode::kProtocol, "x-imu3: command response is not a one-member JSON object");
  }
  CommandResponse r{j.begin().key(), j.begin().value(), std::nullopt};
  if (r.value.is_object() && r.value.contains("error")) {
    const auto& e = r.value["error"];
    r.error = e.is_string() ? e.get<std::string>() : e.dump();
  }
  return r;
}

Result<nlohmann::json> match_response(const CommandResponse& r, std::string_view key) {
  if (r.key != key)
    return fail(ErrorCode::kNotFound, "x-imu3: response to \"" + r.key + "\", not \"" + std::string(key) + "\"");
  if (r.error) return fail(ErrorCode::kNak, "x-imu3: " + r.key + ": " + *r.error);
  return r.value;
}

Result<PingReply> parse_ping(const CommandResponse& r) {
  if (r.key != "ping" || !r.value.is_object()) return fail(ErrorCode::kProtocol, "x-imu3: not a ping reply");
  PingReply p;
  for (auto [field, out] :
       {std::pair{"interface", &p.interface}, std::pair{"name", &p.name}, std::pair{"sn", &p.serial}}) {
    if (!r.value.contains(field) || !r.value[field].is_string()) {
      return fail(ErrorCode::kProtocol, std::string("x-imu3: ping reply without \"") + field + "\"");
    }
    *out = r.value[field].get<std::string>();
  }
  return p;
}

Result<void> apply_calibration_response(const CommandResponse& r, AccelCalibration& cal) {
  if (r.error) return fail(ErrorCode::kNak, "x-imu3: " + r.key + ": " + *r.error);
  if (r.key == kKeyMisalignment) {
    auto v = numbers<9>(r.value, r.key);
    if (!v) return std::unexpected(v.error());
    cal.misalignment = *v;
  } else if (r.key == kKeySensitivity) {
    auto v = numbers<3>(r.value, r.key);
    if (!v) return std::unexpected(v.error());
    cal.sensitivity = *v;
  } else if (r.key == kKeyOffset) {
    auto v = numbers<3>(r.value, r.key);
    if (!v) return std::unexpected(v.error());
    cal.offset_g = *v;
  } else {
    return fail(ErrorCode::kProtocol, "x-imu3: " + r.key + " is not an accelerometer calibration key");
  }
  return {};
}

nlohmann::json calibration_setting(const AccelCalibration& cal, std::string_view key) {
  const auto array = [](const auto& values) {
    nlohmann::json j = nlohmann::json::array();
    for (double v : values) j.push_back(v);
    return j;
  };
  if (key == kKeyMisalignment) return array(cal.misalignment);
  if (key == kKeySensitivity) return array(cal.sensitivity);
  return array(cal.offset_g);
}

bool same_in_device_format(double a, double b) noexcept {
  return std::abs(a - b) <= 1e-6 * std::max(std::abs(a), std::abs(b)) + 1e-9;
}

bool same_settings(const AccelCalibration& a, const AccelCalibration& b) noexcept {
  const auto same = [](const auto& x, const auto& y) {
    for (std::size_t i = 0; i < x.size(); ++i) {
      if (!same_in_device_format(x[i], y[i])) return false;
    }
    return true;
  };
  return same(a.misalignment, b.misalignment) && same(a.sensitivity, b.sensitivity) && same(a.offset_g, b.offset_g);
}

std::array<double, 3> calibrate(const std::array<double, 3>& raw, const AccelCalibration& cal) noexcept {
  std::array<double, 3> out{};
  for (std::size_t r = 0; r < 3; ++r) {
    for (std::size_t c = 0; c < 3; ++c) {
      out[r] += cal.misalignment[3 * r + c] * cal.sensitivity[c] * (raw[c] - cal.offset_g[c]);
    }
  }
  return out;
}

Result<std::array<double, 3>> uncalibrate(const std::array<double, 3>& a, const AccelCalibration& cal) {
  std::array<double, 9> k{};  // K = M·diag(s)
  for (std::size_t r = 0; r < 3; ++r) {
    for (std::size_t c = 0; c < 3; ++c) k[3 * r + c] = cal.misalignment[3 * r + c] * cal.sensitivity[c];
  }
  const double det =
      k[0] * (k[4] * k[8] - k[5] * k[7]) - k[1] * (k[3] * k[8] - k[5] * k[6]) + k[2] * (k[3] * k[7] - k[4] * k[6]);
  if (!(std::abs(det) > 1e-9) || !std::isfinite(det)) {
    return fail(ErrorCode::kNumerical, "x-imu3: calibration matrix M·diag(s) is singular");
  }
  const std::array<double, 9> inv{
      (k[4] * k[8] - k[5] * k[7]) / det, (k[2] * k[7] - k[1] * k[8]) / det, (k[1] * k[5] - k[2] * k[4]) / det,
      (k[5] * k[6] - k[3] * k[8]) / det, (k[0] * k[8] - k[2] * k[6]) / det, (k[2] * k[3] - k[0] * k[5]) / det,
      (k[3] * k[7] - k[4] * k[6]) / det, (k[1] * k[6] - k[0] * k[7]) / det, (k[0] * k[4] - k[1] * k[3]) / det};
  std::array<double, 3> u{};
  for (std::size_t r = 0; r < 3; ++r) {
    u[r] = cal.offset_g[r];
    for (std::size_t c = 0; c < 3; ++c) u[r] += inv[3 * r + c] * a[c];
  }
  return u;
}

}  // namespace calib::drivers::ximu3
