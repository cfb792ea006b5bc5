// SPDX-License-Identifier: MIT
// Nearest-planned-direction pose classification with refusal reasons.
#include "calib/session/pose_classifier.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace calib::session {
namespace {
constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

std::string fmt_deg(double d) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f°", d);
  return buf;
}
}  // namespace

Classification classify_pose(const Eigen::Vector3d& mean_units, const PosePlan& plan,
                             const std::vector<PoseStatus>& status, double tolerance_deg, double min_norm_units) {
  Classification c;
  const double norm = mean_units.norm();
  if (!(norm >= min_norm_units) || plan.empty()) {
    c.kind = Classification::Kind::kTooWeak;
    c.reason = "reading too small to be gravity; is the device streaming acceleration?";
    return c;
  }
  const Eigen::Vector3d dir = mean_units / norm;
  // Nearest pending pose and nearest pose overall.
  int best_any = -1;
  int best_pending = -1;
  double angle_any = 1e9;
  double angle_pending = 1e9;
  for (std::size_t i = 0; i < plan.size(); ++i) {
    const double a = std::acos(std::clamp(dir.dot(plan[i].up), -1.0, 1.0)) * kRadToDeg;
    if (a < angle_any) {
      angle_any = a;
      best_any = static_cast<int>(i);
    }
    if (status[i] == PoseStatus::kPending && a < angle_pending) {
      angle_pending = a;
      best_pending = static_cast<int>(i);
    }
  }
  if (best_pending >= 0 && angle_pending <= tolerance_deg) {
    c.kind = Classification::Kind::kAccept;
    c.pose = best_pending;
    c.angle_deg = angle_pending;
    return c;
  }
  c.pose = best_any;
  c.angle_deg = angle_any;
  const auto& nearest = plan[static_cast<std::size_t>(best_any)];
  if (angle_any <= tolerance_deg) {
    c.kind = Classification::Kind::kAlreadyDone;
    c.reason = "pose " + std::to_string(best_any + 1) + " (" + nearest.label + ") is already " +
               (status[static_cast<std::size_t>(best_any)] == PoseStatus::kDone ? "done" : "skipped") +
               "; move to a pending pose";
  } else {
    c.kind = Classification::Kind::kOffPlan;
    c.reason = "orientation is not on the plan: nearest pose " + std::to_string(best_any + 1) + " (" + nearest.label +
               ") is " + fmt_deg(angle_any) + " away, tolerance " + fmt_deg(tolerance_deg);
  }
  return c;
}

}  // namespace calib::session
