// SPDX-License-Identifier: MIT
// StartSession's early refusals (see session_start_checks.hpp).
#include "session_start_checks.hpp"

#include "calib/service/idl_errors.hpp"
#include "calib/solver/minimum_poses.hpp"

namespace calib::service {

std::optional<StartRefusal> check_plan(const session::SessionOptions& o) {
  const int minimum = solver::minimum_poses(o.solve.model, o.solve.method, o.solve.temperature_terms);
  const auto poses = static_cast<int>(o.plan.size());
  if (poses >= minimum) return std::nullopt;
  return StartRefusal{std::string(idl_errors::kInsufficientPlan),
                      {{"plan", o.plan_name},
                       {"poses", poses},
                       {"model", o.model_text},
                       {"method", o.method_text},
                       {"minimum_poses", minimum}}};
}

std::optional<StartRefusal> check_device(const session::SessionOptions& o, const std::string& id,
                                         const drivers::Capabilities& caps, std::vector<std::string>& warnings) {
  if (o.write && !caps.flash_calibration) {
    return StartRefusal{std::string(idl_errors::kUnsupported),
                        {{"id", id}, {"reason", "the device has no flash calibration, so write cannot be used"}}};
  }
  if (o.solve.temperature_terms && !caps.temperature) {
    return StartRefusal{
        std::string(idl_errors::kUnsupported),
        {{"id", id}, {"reason", "the device reports no temperature, which model " + o.model_text + " needs"}}};
  }
  if (o.write && o.verify && !caps.calibrated_output) {
    warnings.push_back("device " + id + " has no calibrated output: its write will not be verified");
  }
  return std::nullopt;
}

}  // namespace calib::service
