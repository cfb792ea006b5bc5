// SPDX-License-Identifier: MIT
// The host-side remainder of a fit (see host_calibration.hpp).
#include "calib/flash/host_calibration.hpp"

#include <Eigen/LU>
#include <cmath>

namespace calib::flash {
namespace {

using nlohmann::json;

Eigen::Matrix3d matrix_of(const drivers::Calibration& c) {
  Eigen::Matrix3d k;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) k(i, j) = c.matrix[static_cast<std::size_t>(i * 3 + j)];
  return k;
}

Eigen::Vector3d vec_of(const std::array<double, 3>& v) {
  return {v[0], v[1], v[2]};
}

bool is_affine(const drivers::Calibration& c) {
  constexpr std::array<double, 3> kZero{};
  return c.quadratic == kZero && c.bias_tc == kZero && c.scale_tc == kZero;
}

bool all_finite(const drivers::Calibration& c) {
  bool ok = std::isfinite(c.ref_temp_c) && std::isfinite(c.g_mps2);
  for (double v : c.matrix) ok = ok && std::isfinite(v);
  for (const auto* a : {&c.bias, &c.quadratic, &c.bias_tc, &c.scale_tc})
    for (double v : *a) ok = ok && std::isfinite(v);
  return ok;
}

// D⁻¹(y) = K_d⁻¹·y + b_d (D affine, checked by make_host_calibration).
Eigen::Vector3d device_inverse(const drivers::Calibration& d, const Eigen::Vector3d& y) {
  return matrix_of(d).inverse() * y + vec_of(d.bias);
}

json vec_json(const std::array<double, 3>& v) {
  return json::array({v[0], v[1], v[2]});
}

json eigen_vec_json(const Eigen::Vector3d& v) {
  return json::array({v[0], v[1], v[2]});
}

json matrix_json(const Eigen::Matrix3d& k) {
  json m = json::array();
  for (int i = 0; i < 3; ++i) m.push_back({k(i, 0), k(i, 1), k(i, 2)});
  return m;
}

// Every field of the canonical value, the full model name ("m9q+t") included.
json model_json(const drivers::Calibration& c) {
  return {{"model", c.model},
          {"matrix", matrix_json(matrix_of(c))},
          {"bias", vec_json(c.bias)},
          {"quadratic", vec_json(c.quadratic)},
          {"bias_tc", vec_json(c.bias_tc)},
          {"scale_tc", vec_json(c.scale_tc)},
          {"ref_temp_c", c.ref_temp_c},
          {"g_mps2", c.g_mps2},
          {"calibrated_unix_s", c.calibrated_unix_s}};
}

bool read_vec(const json& j, const char* key, std::array<double, 3>& out) {
  if (!j.contains(key) || !j[key].is_array() || j[key].size() != 3) return false;
  for (std::size_t i = 0; i < 3; ++i) {
    if (!j[key][i].is_number()) return false;
    out[i] = j[key][i].get<double>();
  }
  return true;
}

Result<drivers::Calibration> model_from_json(const json& j, const char* what) {
  const auto bad = [what] { return fail(ErrorCode::kCorrupt, std::string("host calibration: unreadable ") + what); };
  if (!j.is_object() || !j.value("model", json()).is_string() || !j.value("matrix", json()).is_array() ||
      j["matrix"].size() != 3)
    return bad();
  drivers::Calibration c;
  c.model = j["model"].get<std::string>();
  for (std::size_t i = 0; i < 3; ++i) {
    const json& row = j["matrix"][i];
    if (!row.is_array() || row.size() != 3) return bad();
    for (std::size_t k = 0; k < 3; ++k) {
      if (!row[k].is_number()) return bad();
      c.matrix[i * 3 + k] = row[k].get<double>();
    }
  }
  if (!read_vec(j, "bias", c.bias) || !read_vec(j, "quadratic", c.quadratic) || !read_vec(j, "bias_tc", c.bias_tc) ||
      !read_vec(j, "scale_tc", c.scale_tc) || !j.value("ref_temp_c", json()).is_number() ||
      !j.value("g_mps2", json()).is_number() || !j.value("calibrated_unix_s", json()).is_number_unsigned())
    return bad();
  c.ref_temp_c = j["ref_temp_c"].get<double>();
  c.g_mps2 = j["g_mps2"].get<double>();
  c.calibrated_unix_s = j["calibrated_unix_s"].get<std::uint64_t>();
  return c;
}

}  // namespace

Result<HostCalibration> make_host_calibration(const drivers::Calibration& fit,
                                              std::optional<drivers::Calibration> on_device, std::string host_side,
                                              std::string session, std::uint64_t since_unix_s) {
  if (!all_finite(fit)) return fail(ErrorCode::kInvalidArgument, "host calibration: the fit is not finite");
  if (on_device) {
    if (!all_finite(*on_device) || !is_affine(*on_device))
      return fail(ErrorCode::kInvalidArgument, "host calibration: the device part must be finite and affine");
    const double det = matrix_of(*on_device).determinant();
    if (!std::isfinite(det) || std::abs(det) < 1e-300)
      return fail(ErrorCode::kInvalidArgument, "host calibration: the device part's matrix is singular");
  }
  return HostCalibration{fit,          std::move(on_device), std::move(host_side), std::move(session),
                         since_unix_s, std::nullopt};
}

Eigen::Vector3d apply_model(const drivers::Calibration& c, const Eigen::Vector3d& u, double temp_c) {
  const double dt = temp_c - c.ref_temp_c;
  const Eigen::Vector3d ut = u - (vec_of(c.bias) + vec_of(c.bias_tc) * dt);
  const Eigen::Vector3d q = vec_of(c.quadratic);
  const Eigen::Vector3d shaped = ut + q.cwiseProduct(ut.cwiseProduct(ut));
  const Eigen::Vector3d scale = Eigen::Vector3d::Ones() + vec_of(c.scale_tc) * dt;
  return matrix_of(c) * scale.asDiagonal() * shaped;
}

Eigen::Vector3d apply_host_part(const HostCalibration& h, const Eigen::Vector3d& y, double temp_c) {
  const Eigen::Vector3d u = h.on_device ? device_inverse(*h.on_device, y) : y;
  return apply_model(h.fit, u, temp_c);
}

HostRemainder host_remainder(const HostCalibration& h) {
  HostRemainder r;
  const Eigen::Matrix3d k = matrix_of(h.fit);
  if (!h.on_device) {
    r.matrix = k;
    r.bias = vec_of(h.fit.bias);
    return r;
  }
  const Eigen::Matrix3d kd = matrix_of(*h.on_device);
  r.matrix = k * kd.inverse();
  r.bias = kd * (vec_of(h.fit.bias) - vec_of(h.on_device->bias));
  return r;
}

drivers::Sample host_calibrated_sample(const HostCalibration& h, const drivers::Sample& raw) {
  const double temp_c = (raw.flags & drivers::kSampleHasTemp) != 0 ? raw.temp_centi_c / 100.0 : h.fit.ref_temp_c;
  const Eigen::Vector3d u(raw.accel[0], raw.accel[1], raw.accel[2]);
  // The device's output as it applies its part, then the host part.
  const Eigen::Vector3d y = h.on_device ? apply_model(*h.on_device, u, temp_c) : u;
  const Eigen::Vector3d a = apply_host_part(h, y, temp_c);
  drivers::Sample s = raw;
  for (int i = 0; i < 3; ++i) s.accel[static_cast<std::size_t>(i)] = static_cast<std::int32_t>(std::lround(a[i] * 1e6));
  s.flags = static_cast<std::uint8_t>(s.flags | drivers::kSampleCalibrated);
  return s;
}

drivers::Calibration probe_model() {
  drivers::Calibration c;
  c.model = "m12q+t";
  c.matrix = {1e-3, 1e-5, 2e-5, 3e-5, 1e-3, 4e-5, 5e-5, 6e-5, 1e-3};
  c.bias = {10, 20, 30};
  c.quadratic = {1e-6, 2e-6, 3e-6};
  c.bias_tc = {0.1, 0.2, 0.3};
  c.scale_tc = {1e-4, 2e-4, 3e-4};
  c.ref_temp_c = 25.0;
  c.g_mps2 = 9.80665;
  return c;
}

std::string stored_terms(const drivers::StoragePlan& plan) {
  const auto& d = plan.on_device;
  const auto nonzero = [](const auto& values) {
    for (double v : values)
      if (v != 0.0) return true;
    return false;
  };
  const std::array<double, 6> off = {d.matrix[1], d.matrix[2], d.matrix[3], d.matrix[5], d.matrix[6], d.matrix[7]};
  const std::array<double, 3> diag = {d.matrix[0], d.matrix[4], d.matrix[8]};
  std::string out;
  const auto add = [&out](const char* what) { out += (out.empty() ? "" : ", ") + std::string(what); };
  if (nonzero(d.bias)) add("offsets");
  if (nonzero(off)) {
    add("full matrix");
  } else if (nonzero(diag)) {
    add("per-axis scales");
  }
  if (nonzero(d.quadratic)) add("quadratic terms");
  if (nonzero(d.bias_tc) || nonzero(d.scale_tc)) add("temperature terms");
  return out.empty() ? "nothing" : out;
}

json host_calibration_json(const HostCalibration& h) {
  const HostRemainder r = host_remainder(h);
  return {{"since_unix_s", h.since_unix_s},
          {"session", h.session.empty() ? json(nullptr) : json(h.session)},
          {"host_side", h.host_side},
          {"on_device", h.on_device ? model_json(*h.on_device) : json(nullptr)},
          {"fit", model_json(h.fit)},
          {"remainder", {{"matrix", matrix_json(r.matrix)}, {"bias", eigen_vec_json(r.bias)}}},
          {"board_fit", h.board_fit ? board_fit_json(*h.board_fit) : json(nullptr)}};
}

Result<HostCalibration> host_calibration_from_json(const json& j) {
  if (!j.is_object() || !j.value("since_unix_s", json()).is_number_unsigned() ||
      !j.value("host_side", json()).is_string())
    return fail(ErrorCode::kCorrupt, "host calibration: unreadable record");
  auto fit = model_from_json(j.value("fit", json()), "fit");
  if (!fit) return std::unexpected(fit.error());
  std::optional<drivers::Calibration> on_device;
  if (j.contains("on_device") && !j["on_device"].is_null()) {
    auto d = model_from_json(j["on_device"], "device part");
    if (!d) return std::unexpected(d.error());
    on_device = *d;
  }
  std::optional<BoardFitReport> board_fit;
  if (j.contains("board_fit") && !j["board_fit"].is_null()) {  // absent in records before it existed
    auto b = board_fit_from_json(j["board_fit"]);
    if (!b) return std::unexpected(b.error());
    board_fit = *b;
  }
  const json session = j.value("session", json());
  auto host = make_host_calibration(*fit, std::move(on_device), j["host_side"].get<std::string>(),
                                    session.is_string() ? session.get<std::string>() : std::string(),
                                    j["since_unix_s"].get<std::uint64_t>());
  if (host) host->board_fit = std::move(board_fit);
  return host;
}

}  // namespace calib::flash
