// SPDX-License-Identifier: MIT
// JSON (de)serialisation of CalibrationResult; the schema is documented in docs/solver-json.md.
// Reading checks every shape and that numbers are finite, so a hand-edited file cannot put a
// NaN into a flash record; unknown fields are ignored for forward compatibility.
#include "calib/solver/result_json.hpp"

#include <cmath>
#include <limits>

namespace calib::solver {
namespace {
using nlohmann::json;

json num(double v) {
  return std::isfinite(v) ? json(v) : json(nullptr);
}
json vec(const Eigen::Vector3d& v) {
  return json::array({num(v(0)), num(v(1)), num(v(2))});
}
json mat(const Eigen::Matrix3d& m) {
  json a = json::array();
  for (int r = 0; r < 3; ++r) a.push_back(vec(m.row(r).transpose()));
  return a;
}
json reasons(const std::vector<Reason>& rs) {
  json a = json::array();
  for (const auto& r : rs) a.push_back({{"code", r.code}, {"detail", r.detail}});
  return a;
}

Result<double> read_num(const json& j, const char* key, bool required, double fallback) {
  if (!j.contains(key) || j[key].is_null()) {
    if (required) return fail(ErrorCode::kInvalidArgument, std::string("missing field '") + key + "'");
    return fallback;
  }
  if (!j[key].is_number()) return fail(ErrorCode::kInvalidArgument, std::string("'") + key + "' is not a number");
  return j[key].get<double>();
}

Result<Eigen::Vector3d> read_vec(const json& j, const char* key, bool finite = true) {
  if (!j.is_array() || j.size() != 3)
    return fail(ErrorCode::kInvalidArgument, std::string("'") + key + "' must be an array of 3 numbers");
  Eigen::Vector3d v;
  for (int i = 0; i < 3; ++i) {
    if (j[i].is_null() && !finite) {
      v(i) = std::numeric_limits<double>::quiet_NaN();
      continue;
    }
    if (!j[i].is_number()) return fail(ErrorCode::kInvalidArgument, std::string("'") + key + "' holds a non-number");
    v(i) = j[i].get<double>();
  }
  return v;
}

Result<Eigen::Matrix3d> read_mat(const json& j, const char* key, bool finite = true) {
  if (!j.is_array() || j.size() != 3)
    return fail(ErrorCode::kInvalidArgument, std::string("'") + key + "' must be a 3x3 array");
  Eigen::Matrix3d m;
  for (int r = 0; r < 3; ++r) {
    auto row = read_vec(j[r], key, finite);
    if (!row) return std::unexpected(row.error());
    m.row(r) = row->transpose();
  }
  return m;
}

template <typename T>
Result<T> optional_field(const json& j, const char* key, T fallback) {
  if (!j.contains(key) || j[key].is_null()) return fallback;
  try {
    return j[key].get<T>();
  } catch (const json::exception&) {
    return fail(ErrorCode::kInvalidArgument, std::string("'") + key + "' has the wrong type");
  }
}

Result<std::vector<Reason>> read_reasons(const json& j, const char* key) {
  std::vector<Reason> out;
  if (!j.contains(key)) return out;
  if (!j[key].is_array()) return fail(ErrorCode::kInvalidArgument, std::string("'") + key + "' must be an array");
  for (const auto& r : j[key]) {
    if (!r.is_object() || !r.contains("code") || !r["code"].is_string())
      return fail(ErrorCode::kInvalidArgument, std::string("'") + key + "' entries need a string 'code'");
    out.push_back({r["code"].get<std::string>(),
                   r.contains("detail") && r["detail"].is_string() ? r["detail"].get<std::string>() : ""});
  }
  return out;
}
}  // namespace

json result_to_json(const CalibrationResult& r) {
  json j;
  j["model"] = std::string(model_name(r.model));
  j["method"] = std::string(method_name(r.method));
  j["g_mps2"] = num(r.g_mps2);
  j["g_source"] = r.g_source;
  j["matrix"] = mat(r.matrix);
  j["bias"] = vec(r.bias);
  j["matrix_std"] = mat(r.matrix_std);
  j["bias_std"] = vec(r.bias_std);
  json crlb = {{"matrix", mat(r.matrix_crlb)}, {"bias", vec(r.bias_crlb)}};
  if (r.has_quadratic) {
    j["quadratic"] = vec(r.quadratic);
    j["quadratic_std"] = vec(r.quadratic_std);
    crlb["quadratic"] = vec(r.quadratic_crlb);
  }
  if (r.has_temperature) {
    j["ref_temp_c"] = num(r.ref_temp_c);
    j["bias_tc"] = vec(r.bias_tc);
    j["scale_tc"] = vec(r.scale_tc);
    j["bias_tc_std"] = vec(r.bias_tc_std);
    j["scale_tc_std"] = vec(r.scale_tc_std);
    crlb["bias_tc"] = vec(r.bias_tc_crlb);
    crlb["scale_tc"] = vec(r.scale_tc_crlb);
  }
  j["crlb"] = crlb;
  j["scale_factors"] = vec(r.scale_factors);
  j["misalignment_deg"] = vec(r.misalignment_deg);
  j["scale_factors_std"] = vec(r.scale_factors_std);
  j["misalignment_deg_std"] = vec(r.misalignment_deg_std);
  j["parameter_names"] = r.parameter_names;
  json cov = json::array();
  for (Eigen::Index i = 0; i < r.covariance.rows(); ++i) {
    json row = json::array();
    for (Eigen::Index k = 0; k < r.covariance.cols(); ++k) row.push_back(num(r.covariance(i, k)));
    cov.push_back(row);
  }
  j["covariance"] = cov;
  json poses = json::array();
  for (const auto& p : r.poses)
    poses.push_back({{"mean", vec(p.mean)},
                     {"n", p.n},
                     {"residual", num(p.residual_mps2)},
                     {"outlier", p.outlier},
                     {"z", num(p.z)}});
  j["poses"] = poses;
  j["rms_norm_error_before"] = num(r.rms_norm_error_before);
  j["rms_norm_error_after"] = num(r.rms_norm_error_after);
  j["lopo_rms_mps2"] = num(r.lopo_rms_mps2);
  j["predicted_rms_mps2"] = num(r.predicted_rms_mps2);
  j["residual_threshold_mps2"] = num(r.residual_threshold_mps2);
  j["chi2_scale"] = num(r.chi2_scale);
  j["redundancy"] = r.redundancy;
  j["orientations_known"] = r.orientations_known;
  j["condition_number"] = num(r.condition_number);
  j["solve_time_s"] = num(r.solve_time_s);
  j["iterations"] = r.iterations;
  j["error_floor_mg"] = num(r.error_floor_mg);
  j["error_floor_significant"] = r.error_floor_significant;
  j["predicted_error_mg"] = num(r.predicted_error_mg);
  j["predicted_error_direction"] = vec(r.predicted_error_direction);
  j["tolerance_mg"] = num(r.tolerance_mg);
  j["outlier_z_bound"] = num(r.outlier_z_bound);
  j["converged"] = r.converged;
  if (!r.suggested_model.empty()) j["suggested_model"] = r.suggested_model;
  j["accepted"] = r.accepted;
  j["reasons"] = reasons(r.reasons);
  j["warnings"] = reasons(r.warnings);
  return j;
}

Result<CalibrationResult> result_from_json(const json& j) {
  if (!j.is_object()) return fail(ErrorCode::kInvalidArgument, "calibration JSON must be an object");
  CalibrationResult r;
  try {
    if (!j.contains("model") || !j["model"].is_string())
      return fail(ErrorCode::kInvalidArgument, "missing field 'model'");
    if (!j.contains("method") || !j["method"].is_string())
      return fail(ErrorCode::kInvalidArgument, "missing field 'method'");
    auto model = parse_model(j["model"].get<std::string>());
    if (!model) return std::unexpected(model.error());
    auto method = parse_method(j["method"].get<std::string>());
    if (!method) return std::unexpected(method.error());
    r.model = *model;
    r.method = *method;
    auto g = read_num(j, "g_mps2", false, 9.80665);
    if (!g) return std::unexpected(g.error());
    r.g_mps2 = *g;
    auto gs = optional_field<std::string>(j, "g_source", "default");
    if (!gs) return std::unexpected(gs.error());
    r.g_source = *gs;
    if (!j.contains("matrix") || !j.contains("bias"))
      return fail(ErrorCode::kInvalidArgument, "missing field 'matrix' or 'bias'");
    auto k = read_mat(j["matrix"], "matrix");
    if (!k) return std::unexpected(k.error());
    auto b = read_vec(j["bias"], "bias");
    if (!b) return std::unexpected(b.error());
    r.matrix = *k;
    r.bias = *b;
    if (!r.matrix.allFinite() || !r.bias.allFinite())
      return fail(ErrorCode::kInvalidArgument, "'matrix'/'bias' must be finite");
    auto opt_mat = [&](const json& o, const char* key, Eigen::Matrix3d& out) -> Result<void> {
      if (!o.contains(key)) return {};
      auto m = read_mat(o[key], key, false);
      if (!m) return std::unexpected(m.error());
      out = *m;
      return {};
    };
    auto opt_vec = [&](const json& o, const char* key, Eigen::Vector3d& out) -> Result<void> {
      if (!o.contains(key)) return {};
      auto v = read_vec(o[key], key, false);
      if (!v) return std::unexpected(v.error());
      out = *v;
      return {};
    };
    for (auto res : {opt_mat(j, "matrix_std", r.matrix_std), opt_vec(j, "bias_std", r.bias_std),
                     opt_vec(j, "scale_factors", r.scale_factors), opt_vec(j, "misalignment_deg", r.misalignment_deg),
                     opt_vec(j, "scale_factors_std", r.scale_factors_std),
                     opt_vec(j, "misalignment_deg_std", r.misalignment_deg_std)})
      if (!res) return std::unexpected(res.error());
    r.has_quadratic = j.contains("quadratic");
    if (r.has_quadratic) {
      auto q = read_vec(j["quadratic"], "quadratic");
      if (!q) return std::unexpected(q.error());
      r.quadratic = *q;
      if (auto e = opt_vec(j, "quadratic_std", r.quadratic_std); !e) return std::unexpected(e.error());
    }
    r.has_temperature = j.contains("bias_tc") || j.contains("scale_tc");
    if (r.has_temperature) {
      if (!j.contains("bias_tc") || !j.contains("scale_tc"))
        return fail(ErrorCode::kInvalidArgument, "'bias_tc' and 'scale_tc' come together");
      auto bt = read_vec(j["bias_tc"], "bias_tc");
      auto st = read_vec(j["scale_tc"], "scale_tc");
      if (!bt) return std::unexpected(bt.error());
      if (!st) return std::unexpected(st.error());
      r.bias_tc = *bt;
      r.scale_tc = *st;
      auto t0 = read_num(j, "ref_temp_c", true, 0.0);
      if (!t0) return std::unexpected(t0.error());
      r.ref_temp_c = *t0;
      for (auto res : {opt_vec(j, "bias_tc_std", r.bias_tc_std), opt_vec(j, "scale_tc_std", r.scale_tc_std)})
        if (!res) return std::unexpected(res.error());
    }
    if (j.contains("crlb") && j["crlb"].is_object()) {
      const json& c = j["crlb"];
      for (auto res : {opt_mat(c, "matrix", r.matrix_crlb), opt_vec(c, "bias", r.bias_crlb),
                       opt_vec(c, "quadratic", r.quadratic_crlb), opt_vec(c, "bias_tc", r.bias_tc_crlb),
                       opt_vec(c, "scale_tc", r.scale_tc_crlb)})
        if (!res) return std::unexpected(res.error());
    }
    if (j.contains("parameter_names")) r.parameter_names = j["parameter_names"].get<std::vector<std::string>>();
    if (j.contains("covariance") && j["covariance"].is_array()) {
      const auto n = static_cast<Eigen::Index>(j["covariance"].size());
      r.covariance = Eigen::MatrixXd::Zero(n, n);
      for (Eigen::Index a = 0; a < n; ++a) {
        const json& row = j["covariance"][static_cast<std::size_t>(a)];
        if (!row.is_array() || static_cast<Eigen::Index>(row.size()) != n)
          return fail(ErrorCode::kInvalidArgument, "'covariance' must be square");
        for (Eigen::Index c = 0; c < n; ++c)
          r.covariance(a, c) = row[static_cast<std::size_t>(c)].is_number()
                                   ? row[static_cast<std::size_t>(c)].get<double>()
                                   : std::numeric_limits<double>::quiet_NaN();
      }
    }
    if (j.contains("poses") && j["poses"].is_array()) {
      for (const auto& p : j["poses"]) {
        PoseResidual pr;
        if (!p.contains("mean")) return fail(ErrorCode::kInvalidArgument, "pose without 'mean'");
        auto m = read_vec(p["mean"], "mean");
        if (!m) return std::unexpected(m.error());
        pr.mean = *m;
        pr.n = p.value("n", 0);
        pr.residual_mps2 = p.contains("residual") && p["residual"].is_number()
                               ? p["residual"].get<double>()
                               : std::numeric_limits<double>::quiet_NaN();
        pr.outlier = p.value("outlier", false);
        pr.z = p.contains("z") && p["z"].is_number() ? p["z"].get<double>() : std::numeric_limits<double>::quiet_NaN();
        r.poses.push_back(pr);
      }
    }
    const double nan = std::numeric_limits<double>::quiet_NaN();
    for (auto [key, dst] :
         {std::pair{"rms_norm_error_before", &r.rms_norm_error_before},
          std::pair{"rms_norm_error_after", &r.rms_norm_error_after}, std::pair{"lopo_rms_mps2", &r.lopo_rms_mps2},
          std::pair{"predicted_rms_mps2", &r.predicted_rms_mps2},
          std::pair{"residual_threshold_mps2", &r.residual_threshold_mps2}, std::pair{"chi2_scale", &r.chi2_scale},
          std::pair{"condition_number", &r.condition_number}, std::pair{"solve_time_s", &r.solve_time_s},
          std::pair{"error_floor_mg", &r.error_floor_mg}, std::pair{"predicted_error_mg", &r.predicted_error_mg},
          std::pair{"tolerance_mg", &r.tolerance_mg}, std::pair{"outlier_z_bound", &r.outlier_z_bound}}) {
      auto v = read_num(j, key, false, nan);
      if (!v) return std::unexpected(v.error());
      *dst = *v;
    }
    if (j.contains("predicted_error_direction")) {
      auto d = read_vec(j["predicted_error_direction"], "predicted_error_direction", false);
      if (!d) return std::unexpected(d.error());
      r.predicted_error_direction = *d;
    }
    r.redundancy = j.value("redundancy", 0);
    r.iterations = j.value("iterations", 0);
    r.orientations_known = j.value("orientations_known", false);
    r.error_floor_significant = j.value("error_floor_significant", false);
    r.converged = j.value("converged", true);
    r.suggested_model = j.value("suggested_model", std::string());
    if (!j.contains("accepted") || !j["accepted"].is_boolean())
      return fail(ErrorCode::kInvalidArgument, "missing boolean field 'accepted'");
    r.accepted = j["accepted"].get<bool>();
    auto rs = read_reasons(j, "reasons");
    if (!rs) return std::unexpected(rs.error());
    r.reasons = *rs;
    auto ws = read_reasons(j, "warnings");
    if (!ws) return std::unexpected(ws.error());
    r.warnings = *ws;
  } catch (const json::exception& e) {
    return fail(ErrorCode::kInvalidArgument, std::string("calibration JSON: ") + e.what());
  }
  return r;
}

}  // namespace calib::solver
