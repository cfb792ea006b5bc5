// SPDX-License-Identifier: MIT
// Builds the built-in pose plans and their labels, and parses custom plans from JSON.
#include "calib/session/pose_plan.hpp"

#include <array>
#include <cmath>
#include <nlohmann/json.hpp>

namespace calib::session {
namespace {

constexpr std::array<char, 3> kAxisNames = {'X', 'Y', 'Z'};
constexpr double kPi = 3.14159265358979323846;

std::string signed_axis(int axis, double sign) {
  return std::string(sign > 0 ? "+" : "-") + kAxisNames[static_cast<std::size_t>(axis)];
}

std::string face_label(int axis, double sign) {
  return sign > 0 ? signed_axis(axis, sign) + " up"
                  : std::string(1, kAxisNames[static_cast<std::size_t>(axis)]) + " down";
}

PlannedPose make_pose(const Eigen::Vector3d& v, std::string hint) {
  PlannedPose p;
  // A vector already of unit length (within rounding) is kept as given: normalising it again
  // moves its last bit, so a stored plan would not reload identically (found by fuzz_options).
  // The stable norm: a component past 1e154 squares to infinity, and v / ∞ is the zero vector
  // (found by fuzz_options: [4.4e219, 0, 1] was accepted, stored as [0, 0, 0] and refused on reload).
  p.up = std::abs(v.stableNorm() - 1.0) <= 1e-12 ? v : v.stableNormalized();
  p.label = label_for(p.up);
  p.hint = std::move(hint);
  return p;
}

void add_faces(PosePlan& plan) {
  for (int axis = 0; axis < 3; ++axis) {
    for (double sign : {1.0, -1.0}) {
      Eigen::Vector3d v = Eigen::Vector3d::Zero();
      v[axis] = sign;
      plan.push_back(make_pose(v, "face"));
    }
  }
}

Eigen::Vector3d edge(int i, double si, int j, double sj) {
  Eigen::Vector3d v = Eigen::Vector3d::Zero();
  v[i] = si;
  v[j] = sj;
  return v;
}

}  // namespace

std::string label_for(const Eigen::Vector3d& up_in) {
  const Eigen::Vector3d up = up_in.normalized();
  std::array<int, 3> nonzero{};
  int count = 0;
  for (int axis = 0; axis < 3; ++axis) {
    const double c = up[axis];
    if (std::abs(c) > 1e-6) {
      nonzero[static_cast<std::size_t>(count++)] = axis;
    }
  }
  const auto equal_weights = [&](int k) {
    const double expected = 1.0 / std::sqrt(static_cast<double>(k));
    for (int n = 0; n < k; ++n) {
      if (std::abs(std::abs(up[nonzero[static_cast<std::size_t>(n)]]) - expected) > 1e-6) return false;
    }
    return true;
  };
  if (count == 1) {
    return face_label(nonzero[0], up[nonzero[0]]);
  }
  if (count == 2 && equal_weights(2)) {
    const int i = nonzero[0];
    const int j = nonzero[1];
    const int k = 3 - i - j;
    return face_label(i, up[i]) + ", tilted 45° about " + kAxisNames[static_cast<std::size_t>(k)] + " toward " +
           signed_axis(j, up[j]);
  }
  if (count == 3 && equal_weights(3)) {
    return "corner " + signed_axis(0, up[0]) + signed_axis(1, up[1]) + signed_axis(2, up[2]) + " up";
  }
  char buf[96];
  std::snprintf(buf, sizeof buf, "up = (%+.3f, %+.3f, %+.3f)", up[0], up[1], up[2]);
  return buf;
}

Result<PosePlan> builtin_plan(int count) {
  PosePlan plan;
  switch (count) {
    case 6:
      add_faces(plan);
      return plan;
    case 12:
      add_faces(plan);
      // One edge per axis pair and sign pattern of the product, so cross-axis terms are
      // excited with both signs.
      for (const auto& v : {edge(0, 1, 1, 1), edge(0, -1, 1, 1), edge(1, 1, 2, 1), edge(1, -1, 2, 1), edge(0, 1, 2, 1),
                            edge(0, 1, 2, -1)}) {
        plan.push_back(make_pose(v, "edge"));
      }
      return plan;
    case 18:
    case 26:
      add_faces(plan);
      for (const auto& [i, j] : {std::pair{0, 1}, std::pair{1, 2}, std::pair{0, 2}}) {
        for (double si : {1.0, -1.0}) {
          for (double sj : {1.0, -1.0}) {
            plan.push_back(make_pose(edge(i, si, j, sj), "edge"));
          }
        }
      }
      if (count == 26) {
        for (double sx : {1.0, -1.0}) {
          for (double sy : {1.0, -1.0}) {
            for (double sz : {1.0, -1.0}) {
              plan.push_back(make_pose(Eigen::Vector3d(sx, sy, sz), "corner"));
            }
          }
        }
      }
      return plan;
    default:
      return fail(ErrorCode::kInvalidArgument,
                  "plan must be 6, 12, 18, 26 or a custom list (got " + std::to_string(count) + ")");
  }
}

Result<PosePlan> plan_from_json(const nlohmann::json& j) {
  const nlohmann::json* list = &j;
  if (j.is_object() && j.contains("poses")) list = &j.at("poses");
  if (!list->is_array() || list->empty()) {
    return fail(ErrorCode::kInvalidArgument, "custom plan: expected a non-empty array of poses");
  }
  PosePlan plan;
  for (std::size_t n = 0; n < list->size(); ++n) {
    const auto& item = (*list)[n];
    const std::string where = "custom plan pose " + std::to_string(n);
    if (!item.is_object() || !item.contains("up") || !item["up"].is_array() || item["up"].size() != 3) {
      return fail(ErrorCode::kInvalidArgument, where + ": needs \"up\": [x, y, z]");
    }
    Eigen::Vector3d v;
    for (int k = 0; k < 3; ++k) {
      const auto& c = item["up"][static_cast<std::size_t>(k)];
      if (!c.is_number()) return fail(ErrorCode::kInvalidArgument, where + ": non-numeric direction");
      v[k] = c.get<double>();
    }
    if (!v.allFinite() || !(v.stableNorm() >= 1e-9)) {
      return fail(ErrorCode::kInvalidArgument, where + ": direction must be finite and non-zero");
    }
    PlannedPose p = make_pose(v, "custom");
    if (item.contains("label") && item["label"].is_string()) p.label = item["label"].get<std::string>();
    plan.push_back(std::move(p));
  }
  return plan;
}

nlohmann::json plan_to_json(const PosePlan& plan) {
  nlohmann::json out = nlohmann::json::array();
  for (const auto& p : plan) {
    out.push_back({{"up", {p.up.x(), p.up.y(), p.up.z()}}, {"label", p.label}, {"hint", p.hint}});
  }
  return out;
}

double min_separation_deg(const PosePlan& plan) {
  double best = 180.0;
  for (std::size_t a = 0; a < plan.size(); ++a) {
    for (std::size_t b = a + 1; b < plan.size(); ++b) {
      const double c = std::clamp(plan[a].up.dot(plan[b].up), -1.0, 1.0);
      best = std::min(best, std::acos(c) * 180.0 / kPi);
    }
  }
  return best;
}

}  // namespace calib::session
