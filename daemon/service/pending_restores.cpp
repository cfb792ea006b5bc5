// SPDX-License-Identifier: MIT
// Restores pending for lost devices (see pending_restores.hpp).
#include "pending_restores.hpp"

#include <spdlog/spdlog.h>

#include "calib/flash/calibration_value.hpp"
#include "calib/flash/device_commit_target.hpp"
#include "calib/runtime/clock.hpp"

namespace calib::service {

Result<void> PendingRestores::lost(const std::string& session_id, const std::string& serial, std::uint32_t uid,
                                   const flash::LostRecord& lost) {
  if (lost.previous_value) {
    previous_values_[serial] = *lost.previous_value;
  } else {
    previous_values_.erase(serial);
  }
  const std::string text = flash::pending_text(lost);
  spdlog::warn("device {} lost during a flash write: {}", serial, text);
  return logged(ctx_.store.put_pending_restore({serial, session_id, uid, runtime::wall_s(), lost.unverified_generation,
                                                lost.previous_generation, text}),
                "pending restore");
}

void PendingRestores::attached(const pool::PoolDevice& d) {
  auto row = ctx_.store.pending_restore(d.serial);
  if (!row) {
    spdlog::error("store: reading the pending restore of {}: {}", d.serial, row.error().message);
    return;
  }
  if (!*row || running_.contains(d.serial)) return;
  flash::LostRecord lost{(*row)->unverified_generation, (*row)->previous_generation, std::nullopt};
  if (auto it = previous_values_.find(d.serial); it != previous_values_.end()) {
    lost.previous_value = it->second;
  } else {
    lost.previous_value = archived_value(d.serial);
  }
  spdlog::info("device {} is back: {}; restoring before anything else", d.serial, (*row)->text);
  running_.insert(d.serial);
  auto target = std::make_shared<flash::DeviceCommitTarget>(d.device);
  std::weak_ptr<bool> alive = alive_;
  ctx_.lanes.lane(d.serial).submit([this, alive, target, lost, r = **row]() -> runtime::Continuation {
    auto report = flash::restore_lost_record(*target, lost);
    return [this, alive, r, report] {
      if (!alive.expired()) finished(r, report);
    };
  });
}

// After a restart the previous values are known only from the archive row the flow wrote
// before its write (the newest for the serial: the device has been busy since).
std::optional<drivers::Calibration> PendingRestores::archived_value(const std::string& serial) {
  auto row = ctx_.store.latest_archived_calibration(serial);
  if (!row || !*row) {
    if (!row) spdlog::error("store: reading the archived calibration of {}: {}", serial, row.error().message);
    return std::nullopt;
  }
  auto state = flash::calibration_state_from_json((**row).value("calibration", nlohmann::json()));
  if (!state) {
    spdlog::error("store: the archived calibration of {}: {}", serial, state.error().message);
    return std::nullopt;
  }
  if (!state->has_calibration) return std::nullopt;
  return state->value;
}

void PendingRestores::finished(const store::PendingRestoreRow& row, const flash::RestoreReport& report) {
  running_.erase(row.serial);
  // The audit row first: it is what the device holds now (a failure halts the daemon).
  (void)logged(ctx_.store.add_flash_write({row.session, row.serial, row.uid, runtime::wall_s(),
                                           row.unverified_generation, report.active_generation, report.text}),
               "flash write audit");
  if (report.pending) {
    spdlog::warn("device {}: {}", row.serial, report.text);
  } else {
    previous_values_.erase(row.serial);
    (void)logged(ctx_.store.clear_pending_restore(row.serial), "pending restore done");
    if (report.restored) {
      spdlog::info("device {}: {}", row.serial, report.text);
    } else {
      spdlog::warn("device {}: {}", row.serial, report.text);
    }
  }
  if (!report.raw) spdlog::warn("device {}: cannot switch to raw output: {}", row.serial, report.raw.error().message);
  if (done_) done_(row.serial, report);
}

}  // namespace calib::service
