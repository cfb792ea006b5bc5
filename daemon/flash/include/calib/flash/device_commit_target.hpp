// SPDX-License-Identifier: MIT
// The one adapter between the flash commit flow and drivers::Device. The device speaks the
// family-neutral Calibration/CalibrationState itself (each family maps it to what it stores);
// the adapter only makes sure a write error names the failing step first, as the flow reports it,
// and that a family whose device keeps no generation (MAVLink, WitMotion: they report 0)
// confirms a write with the generation the flow assigned (the store keeps the history).
#pragma once

#include <memory>

#include "calib/drivers/device.hpp"
#include "calib/flash/commit_target.hpp"

namespace calib::flash {

class DeviceCommitTarget final : public CommitTarget {
 public:
  explicit DeviceCommitTarget(std::shared_ptr<drivers::Device> device) : device_(std::move(device)) {}

  bool can_store() const override;
  bool can_apply() const override;
  Result<drivers::CalibrationState> read() override;
  Result<drivers::CalibrationState> write(const drivers::Calibration& value, std::uint32_t generation) override;
  Result<drivers::CalibrationState> revert(std::uint32_t generation) override;
  Result<void> set_output(drivers::OutputMode mode) override;

 private:
  std::shared_ptr<drivers::Device> device_;
};

}  // namespace calib::flash
