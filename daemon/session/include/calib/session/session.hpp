// SPDX-License-Identifier: MIT
// One guided-pose calibration session for a group of devices on one fixture.
//
// Problem: turn a stream of raw samples from N devices that move together into one still,
// correctly classified window per planned pose and device, robustly against an operator or
// rig that moves too early, goes to a wrong or finished pose, unplugs a device, or a daemon
// restart; then solve, accept, write and verify every device independently.
//
// FSM (session level):
//   starting → waiting_still ⇄ collecting → … → solving → [writing → verifying] → done
//   any running state → paused (a device gone) → back where it was when all are attached
//   any → aborted (Abort, the owner's connection closed, idle timeout: abort(reason)) ; solving/writing/verifying →
//   failed when every device failed; any → failed when the store cannot hold a change (store_failed: the first
//   failed write stops the session; a running verification is cancelled so the device gets its previous record
//   back; nothing is written to a device for a session whose result or flash-write record could not be stored).
// Per device: each still block (StillDetector) is classified (classify_pose); an accepted,
// pending pose starts a collection that later still blocks extend as long as their mean
// stays within drift_k·σ of the collection's mean; a moving block, a drifting mean or a
// sample-sequence gap restarts it with a retry event. A pose is done for the group when
// every device holds a collected window for it; refused orientations emit one retry per
// still episode (already_done / off_plan / devices_disagree). After the last pose each
// device is solved on the worker, and (if accepted and write was asked) handed to the flash
// commit flow (flash::CommitFlow: write, calibrated output, verification from its own still
// samples, raw output; the previous calibration restored on any failure, also on Abort
// during the verification pose). A failure ends only that device's outcome. A device lost
// during the verification pose keeps the session verifying while its flow waits for it
// (SessionDeps::device_return_wait_s): the service restores the previous record when it is
// back and restore_done() reports it; otherwise the device's outcome ends with the restore
// pending, which the service carries out at the next attach (also after a restart).
//
// Threading: every method runs on the event-loop thread; blocking work goes through the
// Executor and comes back as a continuation that holds only a weak_ptr to the session.
#pragma once

#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "calib/drivers/device.hpp"
#include "calib/flash/commit_flow.hpp"
#include "calib/runtime/executor.hpp"
#include "calib/session/noise_watch.hpp"
#include "calib/session/pose_classifier.hpp"
#include "calib/session/session_events.hpp"
#include "calib/session/session_types.hpp"
#include "calib/signal/still_detector.hpp"
#include "calib/solver/types.hpp"

namespace calib::session {

// What the session reports to the outside world (the service persists and broadcasts).
// Every call that persists returns its failure: the session then stops with store_failed
// before anything irreversible (see Session::store_failed), so it never goes on with, or
// writes a device's flash for, state the store does not hold.
// Raw samples kept per pose and device with its window (the window's samples; its last
// kMaxRawSamplesPerPose when it is longer), so a stored session can be looked at again sample by
// sample (docs/operations.md "Raw samples").
inline constexpr std::size_t kMaxRawSamplesPerPose = 2048;

class SessionObserver {
 public:
  virtual ~SessionObserver() = default;
  // Every event, numbered; the control layer serializes it (io.calibd Event).
  virtual Result<void> on_event(const std::string& session_id, const SessionEvent& event) = 0;
  // A pose window with its raw samples (at most kMaxRawSamplesPerPose; none for a window
  // restored from the store).
  virtual Result<void> on_pose_window(const std::string& session_id, const std::string& serial, int pose_index,
                                      const solver::PoseWindow& window, std::span<const drivers::Sample> raw) = 0;
  virtual Result<void> on_pose_status(const std::string& session_id, int pose_index, PoseStatus status) = 0;
  virtual Result<void> on_outcome(const std::string& session_id, const DeviceOutcome& outcome) = 0;
  // Before a device's flash is touched: the record that a write begins.
  virtual Result<void> on_flash_begin(const std::string& session_id, const std::string& serial, std::uint32_t uid) = 0;
  virtual Result<void> on_flash_write(const std::string& session_id, const std::string& serial, std::uint32_t uid,
                                      std::optional<std::uint32_t> old_generation,
                                      std::optional<std::uint32_t> new_generation, const std::string& error) = 0;
  virtual Result<void> on_state(const std::string& session_id, SessionState state, double wall_s) = 0;
  // A device was lost with an unverified record active: what its next attach must restore.
  virtual Result<void> on_restore_pending(const std::string& session_id, const std::string& serial, std::uint32_t uid,
                                          const flash::LostRecord& lost) = 0;
  // The host-side remainder of a device's new calibration (a device that stores part of the
  // fit, or none of it), to keep per serial; a failure is logged, the session goes on.
  virtual Result<void> on_host_calibration(const std::string& serial, const flash::HostCalibration& host) {
    (void)serial;
    (void)host;
    return {};
  }
  // Before a device is written: the calibration it applies, archived (flash::CommitCallbacks::archive);
  // a failure ends the write before the device is touched.
  virtual Result<void> on_archive(const std::string& session_id, const std::string& serial,
                                  const drivers::CalibrationState& active) {
    (void)session_id;
    (void)serial;
    (void)active;
    return {};
  }
};

using SolveFn =
    std::function<Result<solver::CalibrationResult>(std::span<const solver::PoseWindow>, const solver::SolveOptions&)>;

struct SessionDeps {
  runtime::Executor* executor = nullptr;  // the solver, and device requests without device_executor
  // The lane of a device's blocking requests (the flash commit flow); empty: `executor`.
  std::function<runtime::Executor&(const std::string& serial)> device_executor;
  double device_return_wait_s = 60.0;  // how long a device lost while verifying is waited for
  SessionObserver* observer = nullptr;
  SolveFn solve;
  std::function<double()> now_s;   // wall clock, seconds since the epoch: timestamps only
  std::function<double()> mono_s;  // monotonic seconds: every timeout and duration
};

struct SlotSpec {
  std::string id;
  std::string serial;
};

// State restored from the store after a daemon restart.
struct RestoredState {
  std::vector<PoseStatus> status;                                    // per plan pose
  std::map<std::string, std::map<int, solver::PoseWindow>> windows;  // serial → pose → window
  std::uint64_t last_seq = 0;
  double created_s = 0.0;
};

class Session : public std::enable_shared_from_this<Session> {
 public:
  Session(std::string id, SessionOptions options, std::vector<SlotSpec> slots, SessionDeps deps);

  // Begins (emits state + first prompt). Devices are attached before or after.
  void start(std::optional<RestoredState> restored = std::nullopt);

  // Device plumbing (event-loop thread).
  void attach(const std::string& serial, std::shared_ptr<drivers::Device> device);
  void detach(const std::string& serial);
  void feed(const std::string& serial, std::span<const drivers::Sample> samples);
  void tick();  // timeouts; call periodically

  // Operator requests; errors map to io.calibd errors (kState → WrongState, ...).
  Result<void> confirm(std::optional<int> pose_index);
  Result<void> skip(int pose_index);
  Result<void> redo(int pose_index);
  // Ends the session (aborted). `reason` is recorded: "requested" (Abort), "client_disconnected",
  // "idle_timeout"; every event from here on and the outcomes carry it.
  void abort(const std::string& reason = "requested");
  // The service restored (or found) the record of a device lost while verifying.
  void restore_done(const std::string& serial, const flash::RestoreReport& report);

  const std::string& id() const noexcept { return id_; }
  SessionState state() const noexcept { return state_; }
  const SessionOptions& options() const noexcept { return options_; }
  const std::vector<PoseStatus>& pose_status() const noexcept { return status_; }
  int poses_done() const;
  std::vector<DeviceOutcome> outcomes() const;
  std::vector<std::string> serials() const;
  bool uses(const std::string& serial) const;
  double created_s() const noexcept { return created_s_; }
  std::optional<double> wall_s() const;
  std::uint64_t last_seq() const noexcept { return seq_; }
  const std::optional<std::string>& abort_reason() const noexcept { return abort_reason_; }

 private:
  enum class Phase { kCollect, kSolving, kSolved, kWriting, kVerifying, kRestoring, kAwaitingDevice, kFinal };

  struct Slot {
    SlotSpec spec;
    std::shared_ptr<drivers::Device> device;
    std::unique_ptr<signal::StillDetector> detector;
    std::unique_ptr<NoiseWatch> noise;  // why the detector refuses a resting device
    double units_per_g = 0.0;
    double rate_hz = 100.0;
    int collect_samples = 200;
    // collection
    int collecting = -1;
    signal::BlockStats acc;
    int hold_pose = -1;       // window just finished; suppress already_done until it moves
    bool retry_sent = false;  // one retry per still episode
    bool moving_since_retry = true;
    std::optional<std::uint32_t> last_seq;
    double stillness = 0.0;
    std::optional<Eigen::Vector3d> last_still_mean;
    int matched = -1;
    std::map<int, solver::PoseWindow> windows;  // collected, pose → window
    // The latest samples while collecting (bounded), and each collected window's share of them.
    std::deque<drivers::Sample> recent;
    std::map<int, std::vector<drivers::Sample>> raw_windows;
    // after collection
    Phase phase = Phase::kCollect;
    DeviceOutcome outcome;
    std::optional<solver::CalibrationResult> board_result;  // the board's own fit (begin_board_fit)
    std::shared_ptr<flash::CommitFlow> commit;              // from the write on
    bool written_reported = false;                          // the "written" event went out
  };

  // FSM steps
  void set_state(SessionState s);
  void on_block(Slot& slot, const signal::BlockVerdict& v);
  void restart_collection(Slot& slot, const std::string& reason_code, const std::string& detail);
  void start_collection(Slot& slot, int pose, const signal::BlockStats& first);
  void finish_collection(Slot& slot);
  void check_pose_complete(int pose);
  void after_pose_change();
  void prompt();
  void progress(const Slot& slot, std::uint64_t t_us);
  void begin_solve();
  std::vector<solver::PoseWindow> collected_windows(const Slot& slot) const;
  solver::SolveOptions solve_options(const Slot& slot) const;
  void on_solved(std::size_t slot_index, Result<solver::CalibrationResult> result);
  // The board's own fit on the same windows (flash/board_fit.hpp), then begin_write.
  void begin_board_fit(std::size_t slot_index, solver::Model model);
  void begin_write(std::size_t slot_index);
  void on_commit_phase(std::size_t slot_index, flash::CommitPhase phase, const flash::CommitOutcome& outcome);
  void on_commit_done(std::size_t slot_index, const flash::CommitOutcome& outcome);
  static void apply_commit(DeviceOutcome& out, const flash::CommitOutcome& outcome);
  // A device that stores nothing: the accepted fit becomes its host-side calibration.
  void keep_host_side(const Slot& slot);
  void emit_outcome_event(EventType type, const Slot& slot);
  void finalize(std::size_t slot_index);
  void maybe_finish();
  void pause_if_detached();
  void resume_if_attached();
  void configure_slot(Slot& slot);
  bool collecting_phase() const;
  void reset_all_collections();

  // store failures: false (and the session stopped with store_failed) when `r` failed
  bool stored(const Result<void>& r, const char* what);
  void store_failed(const std::string& reason);

  // events
  SessionEvent new_event(EventType type) const;
  void emit(SessionEvent event);
  void emit_retry(const std::string& reason, const std::string& detail, int closest, double angle_deg);
  // A block the detector refused: adapts the ceiling to a resting device's measured noise
  // (a log event) or says it is too noisy (retry too_noisy).
  void on_refused_block(Slot& slot, const signal::BlockStats& block);
  Prompt prompt_view(int pose) const;
  int prompt_pose() const;

  Slot* find(const std::string& serial);
  std::string id_;
  SessionOptions options_;
  SessionDeps deps_;
  std::vector<Slot> slots_;
  std::vector<PoseStatus> status_;
  SessionState state_ = SessionState::kStarting;
  SessionState resume_state_ = SessionState::kWaitingStill;
  std::uint64_t seq_ = 0;
  double created_s_ = 0.0;       // wall clock (stored, shown)
  double started_mono_s_ = 0.0;  // monotonic: wall_s = finished_mono_s_ - started_mono_s_
  double finished_mono_s_ = 0.0;
  double prompt_since_s_ = 0.0;  // monotonic
  bool store_failing_ = false;   // store_failed() runs or ran: later store errors change nothing
  bool stopped_ = false;         // store_failed() sent the finished event: nothing more goes out
  std::uint64_t last_progress_us_ = 0;
  int last_prompted_ = -1;
  std::optional<std::string> abort_reason_;
};

}  // namespace calib::session
