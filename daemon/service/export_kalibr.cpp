// SPDX-License-Identifier: MIT
// The Kalibr form of a session export: each device's accelerometer result as the
// scale-misalignment IMU model of Kalibr's imu.yaml.
//
// Kalibr (IccScaledMisalignedImu) models the measurement as  a_m = M·a + b_a  with M lower
// triangular and a_m in m/s² as the IMU driver publishes it. Ours is  a = K·(u − b)  in input
// units u. With the driver publishing  a_m = s0·u  (s0 = g / nominal sensitivity, m/s² per
// input unit):  a_m = s0·K⁻¹·a + s0·b,  so  M = s0·K⁻¹  and  b_a = s0·b.  K of m6 is diagonal
// and of m9 lower triangular, so M has Kalibr's structure; m12's K is full (its rotation is
// Kalibr's T_i_b) and quadratic or temperature terms have no Kalibr field: the comment of the
// entry says so. Kalibr estimates b_a online as a random walk, so b_a is written under
// `calibd` (Kalibr ignores keys it does not know), as is everything else Kalibr has no field
// for. The gyroscope fields and the random walks are not measured by calibd and are left out.
#include <yaml-cpp/yaml.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "session_export.hpp"

namespace calib::service {
namespace {

using nlohmann::json;

Eigen::Matrix3d matrix_of(const json& m) {
  Eigen::Matrix3d out;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) out(r, c) = m.at(r).at(c).get<double>();
  }
  return out;
}

void emit_matrix(YAML::Emitter& out, const Eigen::Matrix3d& m) {
  out << YAML::Flow << YAML::BeginSeq;
  // + 0.0: the structural zeros of an inverted triangular K come out as −0; write them as 0.
  for (int r = 0; r < 3; ++r) out << YAML::Flow << std::vector<double>{m(r, 0) + 0.0, m(r, 1) + 0.0, m(r, 2) + 0.0};
  out << YAML::EndSeq;
}

struct WindowNoise {
  double sigma_units =
      std::numeric_limits<double>::quiet_NaN();  // per-sample σ, input units, RMS over the axes and windows
  double rate_hz = std::numeric_limits<double>::quiet_NaN();  // median sample rate of the windows
};

WindowNoise window_noise(const json& doc, const std::string& serial) {
  double var_sum = 0.0;
  int var_count = 0;
  std::vector<double> rates;
  for (const auto& pose : doc["poses"]) {
    const auto w = pose["devices"].find(serial);
    if (w == pose["devices"].end()) continue;
    for (int i = 0; i < 3; ++i) {
      var_sum += (*w)["cov"][i][i].get<double>();
      ++var_count;
    }
    const double span = (*w)["t_end_s"].get<double>() - (*w)["t_start_s"].get<double>();
    const int n = (*w)["n"].get<int>();
    if (span > 0.0 && n > 1) rates.push_back((n - 1) / span);
  }
  WindowNoise out;
  if (var_count > 0) out.sigma_units = std::sqrt(var_sum / var_count);
  if (!rates.empty()) {
    std::nth_element(rates.begin(), rates.begin() + static_cast<long>(rates.size() / 2), rates.end());
    out.rate_hz = rates[rates.size() / 2];
  }
  return out;
}

std::string structure_note(const json& r) {
  std::string note;
  const std::string model = r.value("model", "");
  if (model.starts_with("m12"))
    note += " m12: K is full, so M is not lower triangular (Kalibr puts that rotation in T_i_b).";
  if (r.contains("quadratic")) note += " The quadratic terms q have no Kalibr field and are not applied.";
  if (r.contains("bias_tc")) note += " The temperature terms have no Kalibr field and are not applied.";
  return note;
}

void emit_device(YAML::Emitter& out, const json& doc, const json& outcome, const json& r) {
  const std::string serial = outcome.value("serial", "");
  const double g = r.value("g_mps2", 9.80665);
  const json nominal = doc.value("nominal_units_per_g", json::object()).value(serial, json());
  // Input units → m/s²: the device's nominal sensitivity; a device the daemon does not know now
  // falls back to the fitted mean scale (M is then near identity, its relative errors the same).
  double s0 = 0.0;
  std::string s0_source;
  if (nominal.is_number() && nominal.get<double>() > 0.0) {
    s0 = g / nominal.get<double>();
    s0_source = "nominal sensitivity of the device";
  } else {
    const json sf = r.value("scale_factors", json::array());
    for (const auto& v : sf) s0 += v.get<double>() / 3.0;
    s0_source = "fitted mean scale factor (device not connected: nominal sensitivity unknown)";
  }
  const Eigen::Matrix3d k = matrix_of(r.at("matrix"));
  const Eigen::Matrix3d m = s0 * k.inverse();
  const Eigen::Vector3d b(r.at("bias").at(0).get<double>(), r.at("bias").at(1).get<double>(),
                          r.at("bias").at(2).get<double>());
  const WindowNoise noise = window_noise(doc, serial);

  out << YAML::BeginMap;
  out << YAML::Key << "model" << YAML::Value << "scale-misalignment";
  if (std::isfinite(noise.rate_hz)) out << YAML::Key << "update_rate" << YAML::Value << noise.rate_hz;
  if (std::isfinite(noise.rate_hz) && std::isfinite(noise.sigma_units)) {
    // Kalibr's continuous-time density: σ_discrete / sqrt(rate).
    out << YAML::Key << "accelerometer_noise_density" << YAML::Value
        << s0 * noise.sigma_units / std::sqrt(noise.rate_hz);
  }
  out << YAML::Key << "accelerometers" << YAML::Value << YAML::BeginMap << YAML::Key << "M" << YAML::Value;
  emit_matrix(out, m);
  out << YAML::EndMap;
  out << YAML::Key << "calibd" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "session" << YAML::Value << doc.value("session", "");
  out << YAML::Key << "device" << YAML::Value << outcome.value("id", serial);
  out << YAML::Key << "serial" << YAML::Value << serial;
  out << YAML::Key << "model" << YAML::Value << r.value("model", "");
  out << YAML::Key << "method" << YAML::Value << r.value("method", "");
  out << YAML::Key << "accepted" << YAML::Value << r.value("accepted", false);
  out << YAML::Key << "g_mps2" << YAML::Value << g;
  out << YAML::Key << "input_units_to_mps2" << YAML::Value << s0;
  out << YAML::Key << "input_units_to_mps2_source" << YAML::Value << s0_source;
  out << YAML::Key << "bias_mps2" << YAML::Value << YAML::Flow
      << std::vector<double>{s0 * b.x(), s0 * b.y(), s0 * b.z()};
  const std::string note = structure_note(r);
  if (!note.empty()) out << YAML::Key << "note" << YAML::Value << note.substr(1);
  out << YAML::EndMap;
  out << YAML::EndMap;
}

}  // namespace

std::string render_kalibr(const json& doc) {
  YAML::Emitter out;
  out << YAML::Comment(
             "calibd session " + doc.value("session", std::string()) +
             ": accelerometer calibration in Kalibr's scale-misalignment form, a_m = M*a + b_a (docs/calibctl.md "
             "\"Kalibr\"). Not measured by calibd, add them: rostopic, random walks, gyroscope fields.")
      << YAML::Newline;
  out << YAML::BeginMap;
  int index = 0;
  for (const auto& outcome : doc.value("results", json::array())) {
    if (!outcome.contains("result") || !outcome["result"].is_object()) continue;
    out << YAML::Key << "imu" + std::to_string(index++) << YAML::Value;
    emit_device(out, doc, outcome, outcome["result"]);
  }
  out << YAML::EndMap;
  if (index == 0) return "# calibd session " + doc.value("session", std::string()) + ": no device has a result\n{}\n";
  return std::string(out.c_str()) + "\n";
}

}  // namespace calib::service
