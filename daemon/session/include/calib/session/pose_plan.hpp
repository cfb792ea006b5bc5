// SPDX-License-Identifier: MIT
// Pose plans: the still orientations a session asks for, each with its expected gravity
// direction in the device frame ("up" = where +a points when the device is still) and an
// operator-readable label ("+Z up", "X down, tilted 45° about Y toward +Z").
//
// Built-in plans: 6 faces; 12 = faces + six edges chosen so that every pair of axes is
// excited with both signs; 18 = faces + all 12 edges; 26 = faces + edges + 8 corners.
// Custom plans come from JSON: [{"up": [x, y, z], "label": "..."}] (label optional).
#pragma once

#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "calib/result.hpp"

namespace calib::session {

struct PlannedPose {
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();  // unit vector, device frame
  std::string label;                              // "+Z up"
  std::string hint;                               // picture hint: "face", "edge", "corner", "custom"
};

using PosePlan = std::vector<PlannedPose>;

// count ∈ {6, 12, 18, 26}.
Result<PosePlan> builtin_plan(int count);
// Parses a custom plan; rejects non-finite or zero directions and fewer than 1 pose.
Result<PosePlan> plan_from_json(const nlohmann::json& j);
nlohmann::json plan_to_json(const PosePlan& plan);
// Label for an arbitrary direction, composed from its axis components.
std::string label_for(const Eigen::Vector3d& up);
// Smallest angle (degrees) between any two poses of the plan; 180 for a single pose.
double min_separation_deg(const PosePlan& plan);

}  // namespace calib::session
