// SPDX-License-Identifier: MIT
// Session values → io.calibd JSON (see event_json.hpp).
#include "event_json.hpp"

#include "calib/solver/result_json.hpp"

namespace calib::service {
namespace {

using nlohmann::json;

json vec_json(const Eigen::Vector3d& v) {
  return json::array({v.x(), v.y(), v.z()});
}

template <typename T>
json or_null(const std::optional<T>& v) {
  return v ? json(*v) : json(nullptr);
}

json prompt_json(const session::Prompt& p) {
  json j = {{"pose_index", p.pose_index}, {"pose_count", p.pose_count}, {"target_gravity", vec_json(p.target_gravity)},
            {"label", p.label},           {"picture", p.picture},       {"pending", p.pending},
            {"stillness", p.stillness},   {"progress", p.progress}};
  j["measured_gravity"] = p.measured_gravity ? vec_json(*p.measured_gravity) : json(nullptr);
  j["matched_pose_index"] = or_null(p.matched_pose_index);
  return j;
}

}  // namespace

json outcome_json(const session::DeviceOutcome& o) {
  json j = {{"id", o.id}, {"serial", o.serial}, {"written", o.written}, {"verified", o.verified}};
  j["result"] = o.result ? solver::result_to_json(*o.result) : json(nullptr);
  j["generation"] = or_null(o.generation);
  j["previous_generation"] = or_null(o.previous_generation);
  j["error"] = or_null(o.error);
  if (o.written) {
    j["verify_error_mps2"] = o.verify_error_mps2;
    j["verify_tolerance_mps2"] = o.verify_tolerance_mps2;
  }
  if (o.board_fit) j["board_fit"] = flash::board_fit_json(*o.board_fit);
  return j;
}

json event_json(const std::string& session_id, const session::SessionEvent& e) {
  json j = {{"session", session_id},
            {"type", session::event_type_name(e.type)},
            {"seq", e.seq},
            {"state", session::state_name(e.state)},
            {"time_s", e.time_s}};
  if (e.pose_index) j["pose_index"] = *e.pose_index;
  if (e.prompt) j["prompt"] = prompt_json(*e.prompt);
  if (e.retry) {
    j["retry"] = {{"reason", e.retry->reason},
                  {"detail", e.retry->detail},
                  {"closest_pose_index", or_null(e.retry->closest_pose_index)},
                  {"angle_deg", or_null(e.retry->angle_deg)}};
    if (e.retry->noise_mps2) j["retry"]["noise_mps2"] = *e.retry->noise_mps2;
    if (e.retry->threshold_mps2) j["retry"]["threshold_mps2"] = *e.retry->threshold_mps2;
    if (e.retry->axis) j["retry"]["axis"] = *e.retry->axis;
  }
  if (e.device) j["device"] = *e.device;
  if (e.outcome) j["outcome"] = outcome_json(*e.outcome);
  if (e.message) j["message"] = *e.message;
  if (e.abort_reason) j["abort_reason"] = *e.abort_reason;
  return j;
}

}  // namespace calib::service
