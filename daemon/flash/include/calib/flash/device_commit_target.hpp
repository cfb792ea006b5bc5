// SPDX-License-Identifier: MIT
// The one adapter between the flash commit flow and today's drivers::Device: converts the
// family-neutral Calibration to and from the calibd-wire cal_record, names the failing step
// at the start of a write error, and maps the output mode. After the driver interface
// speaks Calibration/CalibrationState itself (docs/daemon.md §flash), only this file changes.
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

// Exposed for tests: the calibd-wire record of `value` as `generation`, and back.
Result<cal_record> record_of(const drivers::Calibration& value, std::uint32_t generation);
drivers::CalibrationState state_of(const proto::CalInfo& info);

}  // namespace calib::flash
