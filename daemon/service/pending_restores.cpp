// SPDX-License-Identifier: MIT
// Restores pending for lost devices (see pending_restores.hpp).
#include "pending_restores.hpp"

#include <spdlog/spdlog.h>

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
  if (auto it = previous_values_.find(d.serial); it != previous_values_.end()) lost.previous_value = it->second;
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
