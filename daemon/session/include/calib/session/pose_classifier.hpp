// SPDX-License-Identifier: MIT
// Pose classifier: which planned pose is the device in?
//
// Problem: an uncalibrated sensor's mean output only approximates the gravity direction
// (bias and scale errors of a few percent tilt it by a few degrees), and operators place
// poses in any order. The classifier normalises the mean and picks the
// nearest planned "up" direction; it accepts it only within `tolerance_deg`, and says why
// when it refuses (already done, or not on the plan, with the angle to the nearest pose).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "calib/session/pose_plan.hpp"

namespace calib::session {

enum class PoseStatus { kPending, kDone, kSkipped };

struct Classification {
  enum class Kind { kAccept, kAlreadyDone, kOffPlan, kTooWeak };
  Kind kind = Kind::kOffPlan;
  int pose = -1;           // nearest planned pose (accepted one for kAccept)
  double angle_deg = 0.0;  // angle between measured and planned direction
  std::string reason;      // empty for kAccept
};

// tolerance_deg: accept radius; should be below half of the plan's min separation.
// min_norm_units: a mean shorter than this is not a gravity reading (e.g. free fall, zero data).
Classification classify_pose(const Eigen::Vector3d& mean_units, const PosePlan& plan,
                             const std::vector<PoseStatus>& status, double tolerance_deg, double min_norm_units);

}  // namespace calib::session
