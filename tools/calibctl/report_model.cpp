// SPDX-License-Identifier: MIT
// The numbers behind `calibctl report` (see report_model.hpp).
#include "report_model.hpp"

#include <Eigen/Dense>
#include <cmath>

namespace calib::calibctl::report {
namespace {

using nlohmann::json;

Eigen::Vector3d vec_of(const json& j) {
  if (!j.is_array() || j.size() != 3) return Eigen::Vector3d::Zero();
  Eigen::Vector3d v;
  for (int i = 0; i < 3; ++i) v(i) = j[static_cast<std::size_t>(i)].is_number() ? j[i].get<double>() : 0.0;
  return v;
}

Eigen::Matrix3d mat_of(const json& j) {
  Eigen::Matrix3d m = Eigen::Matrix3d::Zero();
  if (!j.is_array() || j.size() != 3) return m;
  for (int r = 0; r < 3; ++r) m.row(r) = vec_of(j[static_cast<std::size_t>(r)]).transpose();
  return m;
}

// The export window of `serial` whose mean is `mean` (the solver keeps the means it was given).
const json* window_for(const json& export_doc, const std::string& serial, const Eigen::Vector3d& mean,
                       const json** pose_out) {
  const auto poses = export_doc.find("poses");
  if (poses == export_doc.end() || !poses->is_array()) return nullptr;
  for (const auto& pose : *poses) {  // references into the document: the caller keeps them
    const auto devices = pose.find("devices");
    if (devices == pose.end() || !devices->contains(serial)) continue;
    const json& w = (*devices)[serial];
    if ((vec_of(w.value("mean", json())) - mean).norm() <= 1e-9 * (1.0 + mean.norm())) {
      *pose_out = &pose;
      return &w;
    }
  }
  return nullptr;
}

}  // namespace

Eigen::Vector3d calibrated(const json& result, const Eigen::Vector3d& u) {
  const Eigen::Matrix3d k = mat_of(result.value("matrix", json()));
  const Eigen::Vector3d ut = u - vec_of(result.value("bias", json()));
  Eigen::Vector3d v = ut;
  if (result.contains("quadratic")) v += vec_of(result["quadratic"]).cwiseProduct(ut.cwiseProduct(ut));
  return k * v;
}

PoseAnalysis analyse_poses(const json& result, const json& export_doc, const std::string& serial,
                           double nominal_units_per_g) {
  PoseAnalysis out;
  const double g = result.value("g_mps2", 9.80665);
  const json poses = result.value("poses", json::array());
  double k0 = 0.0;
  if (nominal_units_per_g > 0.0) {
    k0 = g / nominal_units_per_g;
    out.before_scale_source = "nominal sensitivity";
  } else {
    double mean_norm = 0.0;
    for (const auto& p : poses) mean_norm += vec_of(p.value("mean", json())).norm() / static_cast<double>(poses.size());
    k0 = mean_norm > 0.0 ? g / mean_norm : 0.0;
    out.before_scale_source = "mean norm of the poses";
  }
  out.axis_residual_known = result.value("orientations_known", false);
  for (std::size_t i = 0; i < poses.size(); ++i) {
    PosePoint p;
    p.index = static_cast<int>(i);
    p.mean_units = vec_of(poses[i].value("mean", json()));
    p.outlier = poses[i].value("outlier", false);
    const json* pose = nullptr;
    const json* window = window_for(export_doc, serial, p.mean_units, &pose);
    Eigen::Vector3d plan_up = Eigen::Vector3d::Zero();
    if (window != nullptr && pose != nullptr) {
      p.index = pose->value("index", p.index);
      p.label = pose->value("label", "");
      plan_up = vec_of(pose->value("gravity", json()));
    }
    const Eigen::Vector3d a = calibrated(result, p.mean_units);
    const double norm = a.norm();
    p.direction = norm > 0.0 ? Eigen::Vector3d(a / norm) : Eigen::Vector3d::UnitZ();
    p.before_mps2 = k0 * p.mean_units.norm() - g;
    p.after_mps2 = norm - g;
    const bool known = out.axis_residual_known && plan_up.norm() > 0.5;
    p.axis_residual = a - g * (known ? Eigen::Vector3d(plan_up.normalized()) : p.direction);
    out.poses.push_back(std::move(p));
  }
  return out;
}

DiscPoint equal_area(const Eigen::Vector3d& unit) {
  const Eigen::Vector3d d = unit.norm() > 0.0 ? Eigen::Vector3d(unit.normalized()) : Eigen::Vector3d::UnitZ();
  DiscPoint p;
  p.upper = d.z() >= 0.0;
  // Radius sqrt(2)·sin(θ/2) from the hemisphere's pole, scaled so the equator is the unit circle.
  const double s = std::sqrt(1.0 / (1.0 + std::abs(d.z())));
  p.x = s * d.x();
  p.y = s * d.y() * (p.upper ? 1.0 : -1.0);
  return p;
}

std::vector<DriftSeries> drift_series(const json& history, const std::string& model) {
  std::vector<DriftSeries> series;
  auto find_or_add = [&series](const std::string& name) -> DriftSeries& {
    for (auto& s : series) {
      if (s.name == name) return s;
    }
    series.push_back({name, {}, {}, {}, {}});
    return series.back();
  };
  for (const auto& s : history.value("sessions", json::array())) {
    const json outcome = s.value("outcome", json());
    if (!outcome.is_object() || !outcome.contains("result") || !outcome["result"].is_object()) continue;
    const json& r = outcome["result"];
    if (!model.empty() && r.value("model", "") != model) continue;
    const Eigen::Matrix3d k = mat_of(r.value("matrix", json()));
    const Eigen::Matrix3d ks = mat_of(r.value("matrix_std", json()));
    const Eigen::Vector3d b = vec_of(r.value("bias", json()));
    const Eigen::Vector3d bs = vec_of(r.value("bias_std", json()));
    auto add = [&](const std::string& name, double v, double sd) {
      DriftSeries& d = find_or_add(name);
      d.sessions.push_back(s.value("session", ""));
      d.created_s.push_back(s.value("created_s", 0.0));
      d.values.push_back(v);
      d.stds.push_back(sd);
    };
    for (int row = 0; row < 3; ++row) {
      for (int col = 0; col < 3; ++col) {
        if (k(row, col) != 0.0 || ks(row, col) != 0.0) {
          add("K" + std::to_string(row) + std::to_string(col), k(row, col), ks(row, col));
        }
      }
    }
    for (int i = 0; i < 3; ++i) add("b" + std::to_string(i), b(i), bs(i));
  }
  return series;
}

}  // namespace calib::calibctl::report
