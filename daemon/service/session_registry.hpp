// SPDX-License-Identifier: MIT
// Every session of this daemon run: creation, lookup by id and by device, routing of device
// arrivals, departures and samples to the session that uses the device, restore of unfinished
// sessions after a restart, and — as the sessions' observer — persistence of everything they
// report in the store *before* an event is fanned out to the subscribers, so a subscriber
// never sees an event a later Subscribe could not replay.
//
// Ownership: a session belongs to the connection that started it (and the uid behind it).
// When that connection closes, the session is aborted (reason "client_disconnected") unless
// it was started detached; a restored session that was not detached has lost its owner's
// connection with the previous daemon run and is aborted the same way instead of coming back
// paused. Every session in a collecting state (starting, waiting_still, collecting, paused)
// that makes no progress (a pose done, skipped or redone, an operator request, a device
// back) for its idle_timeout_s, on the monotonic clock, is aborted ("idle_timeout").
// Event-loop thread only.
#pragma once

#include <chrono>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "calib/session/session.hpp"
#include "pending_restores.hpp"
#include "service_context.hpp"

namespace calib::service {

class SessionRegistry final : public session::SessionObserver {
 public:
  SessionRegistry(ServiceContext& ctx, PendingRestores& restores) : ctx_(ctx), restores_(restores) {}

  std::shared_ptr<session::Session> create(const std::string& id, session::SessionOptions options,
                                           std::vector<session::SlotSpec> slots);
  // The connection that started `id` (StartSession); its close aborts the session unless the
  // session is detached.
  void set_owner_connection(const std::string& id, std::uint64_t client_id);
  // A varlink connection closed (VarlinkServer::on_client_closed).
  void client_closed(std::uint64_t client_id);
  // An accepted operator request (confirm, skip, redo) counts as progress for the idle timeout.
  void touch(const std::string& id);
  // The pose of the latest prompt, and the most recently completed pose still done.
  std::optional<int> prompted_pose(const std::string& id) const;
  std::optional<int> last_done_pose(const std::string& id) const;
  std::shared_ptr<session::Session> find(const std::string& id) const;
  // The unfinished session that uses the device, if any.
  std::shared_ptr<session::Session> active_of(const std::string& serial) const;
  // Re-creates every unfinished session from the store (paused until its devices attach).
  Result<int> restore();

  void attached(const pool::PoolDevice& device);
  void detached(const std::string& serial);
  void samples(const std::string& serial, std::span<const drivers::Sample> samples);
  // PendingRestores ran the restore of a device lost while a session verified it.
  void restore_done(const std::string& serial, const flash::RestoreReport& report);
  void tick();

  // Live events of `session_id` go to `reply` until the session finishes or it closes.
  void add_subscriber(const std::string& session_id, const ReplyPtr& reply);

  // SessionObserver: every store write's result goes back to the session (logged here)
  Result<void> on_event(const std::string& session_id, const session::SessionEvent& event) override;
  Result<void> on_pose_window(const std::string& session_id, const std::string& serial, int pose_index,
                              const solver::PoseWindow& window, std::span<const drivers::Sample> raw) override;
  Result<void> on_pose_status(const std::string& session_id, int pose_index, session::PoseStatus status) override;
  Result<void> on_outcome(const std::string& session_id, const session::DeviceOutcome& outcome) override;
  Result<void> on_flash_begin(const std::string& session_id, const std::string& serial, std::uint32_t uid) override;
  Result<void> on_flash_write(const std::string& session_id, const std::string& serial, std::uint32_t uid,
                              std::optional<std::uint32_t> old_generation, std::optional<std::uint32_t> new_generation,
                              const std::string& text) override;
  Result<void> on_state(const std::string& session_id, session::SessionState state, double wall_s) override;
  Result<void> on_restore_pending(const std::string& session_id, const std::string& serial, std::uint32_t uid,
                                  const flash::LostRecord& lost) override;
  Result<void> on_host_calibration(const std::string& serial, const flash::HostCalibration& host) override;
  Result<void> on_archive(const std::string& session_id, const std::string& serial,
                          const drivers::CalibrationState& active) override;

 private:
  struct Subscriber {
    std::uint64_t token = 0;
    ReplyPtr reply;
  };
  using MonoClock = std::chrono::steady_clock;
  // What the registry follows of each live session beyond the FSM itself.
  struct Tracking {
    std::uint64_t owner_client = 0;  // 0: none (restored, detached)
    MonoClock::time_point last_progress = MonoClock::now();
    std::optional<int> prompted;
    std::vector<int> done;  // completed poses, in completion order
  };
  void abort_session(const std::shared_ptr<session::Session>& s, const std::string& reason, const std::string& why);

  ServiceContext& ctx_;
  PendingRestores& restores_;
  std::map<std::string, std::shared_ptr<session::Session>> sessions_;  // this run's sessions
  std::map<std::string, std::vector<Subscriber>> subscribers_;
  std::map<std::string, Tracking> tracking_;
  std::uint64_t next_token_ = 1;
  std::shared_ptr<bool> alive_ = std::make_shared<bool>(true);
};

}  // namespace calib::service
