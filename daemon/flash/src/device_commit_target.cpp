// SPDX-License-Identifier: MIT
// CommitTarget over drivers::Device (see device_commit_target.hpp).
#include "calib/flash/device_commit_target.hpp"

namespace calib::flash {
namespace {

// The driver's write errors start with the failing step ("record: …", "read: …", "stage: …",
// "readback: …", "commit: …", "confirm: …"). A record that cannot be built was never sent, so
// the flow reports it as a failed stage.
Error step_first(const Error& e) {
  if (e.message.starts_with("record: ")) return Error{e.code, "stage: " + e.message};
  return e;
}

}  // namespace

bool DeviceCommitTarget::can_store() const {
  return device_->capabilities().flash_calibration;
}
bool DeviceCommitTarget::can_apply() const {
  return device_->capabilities().calibrated_output;
}

Result<drivers::CalibrationState> DeviceCommitTarget::read() {
  return device_->read_calibration();
}

Result<drivers::CalibrationState> DeviceCommitTarget::write(const drivers::Calibration& value,
                                                            std::uint32_t generation) {
  auto state = device_->write_calibration(value, generation);
  if (!state) return std::unexpected(step_first(state.error()));
  if (state->has_calibration && state->generation == 0) state->generation = generation;  // a device without generations
  return state;
}

Result<drivers::CalibrationState> DeviceCommitTarget::revert(std::uint32_t generation) {
  return device_->revert_calibration(generation);
}

Result<void> DeviceCommitTarget::set_output(drivers::OutputMode mode) {
  return device_->set_output_mode(mode);
}

}  // namespace calib::flash
