// SPDX-License-Identifier: MIT
// Restores of records left unverified by a lost device (flash::LostRecord): kept in the
// store (pending_restores) from the moment the device is lost, run when the same serial
// attaches again — before any other request of this daemon reaches the device (the job is
// the first on the device's lane, and the device is busy for sessions and writes until it
// is done) — and reported to the flow still waiting for it, if any.
//
// Problem: the device may come back while its flow waits (the session reports the
// restore), after the flow gave up (the session ended failed with the restore pending), or
// only after a daemon restart; one path serves all three, driven by the store row. Every
// restore attempt adds a flash audit row; the row is cleared once the device answered
// (restored, found already restored, or found with a record nobody expected, which is left
// alone), and kept when it was gone again or did not answer.
// Event-loop thread only.
#pragma once

#include <functional>
#include <map>
#include <set>
#include <string>

#include "calib/flash/lost_record.hpp"
#include "service_context.hpp"

namespace calib::service {

class PendingRestores {
 public:
  using Done = std::function<void(const std::string& serial, const flash::RestoreReport& report)>;
  PendingRestores(ServiceContext& ctx, Done done) : ctx_(ctx), done_(std::move(done)) {}

  // A flow lost its device: the store row (a failure is logged and halts the daemon).
  Result<void> lost(const std::string& session_id, const std::string& serial, std::uint32_t uid,
                    const flash::LostRecord& lost);
  // Call first when a device attaches: queues its restore if the store holds one.
  void attached(const pool::PoolDevice& device);
  // A restore of this device is queued or running.
  bool busy(const std::string& serial) const { return running_.contains(serial); }

 private:
  void finished(const store::PendingRestoreRow& row, const flash::RestoreReport& report);
  std::optional<drivers::Calibration> archived_value(const std::string& serial);

  ServiceContext& ctx_;
  Done done_;
  std::set<std::string> running_;
  // The previous parameters of this run's losses (for targets that cannot revert); after a
  // restart they come from the store's calibration_archive.
  std::map<std::string, drivers::Calibration> previous_values_;
  std::shared_ptr<bool> alive_ = std::make_shared<bool>(true);
};

}  // namespace calib::service
