// SPDX-License-Identifier: MIT
// The one flash commit flow: puts a new calibration on one device and proves the device
// applies it, or leaves the device exactly as it was. Used by a session's --write and by
// io.calibd.WriteCalibration alike.
//
// Problem: a write can fail at every step (NAK, timeout, unplug, a read-back that differs,
// a device that stores or applies something else than it was sent, a calibration that is
// simply wrong), and a device must never be left applying a calibration that did not pass.
//
// States (per device; blocking steps run on the executor, the rest on the event loop):
//   writing:   read the active state (generation g₀, or the empty state) → write as g₀+1
//              (stage → read back and compare → commit → confirm → compare, inside the target)
//   output:    switch to calibrated output                       (only when verifying)
//   verifying: average still calibrated output (VerificationWindow) until the verdict, the
//              timeout, an unplug or a cancel
//   restoring: raw output, then revert the new record so that the previous record — or the
//              empty state on a fresh device — is active again (a target that cannot revert
//              gets the previous value written back as a new generation)
//   awaiting:  the device vanished during the verification pose (target_gone) or during the
//              restore (the target reports kDeviceGone): the unverified record stays active
//              until it returns. callbacks.lost hands the LostRecord to the service, which
//              keeps it in the store and runs restore_lost_record() when the same serial
//              attaches again, then reports through restore_done(). Without a report within
//              CommitRequest::return_wait_s (or on cancel) the flow ends with the restore
//              pending (outcome.restore_pending): the service restores at the next attach,
//              also after a daemon restart.
//   done:      raw output; the outcome says what is active
// Any failure after the write is confirmed (confirm, output, verify) leads to restoring; a
// failure before it (read, stage, readback, commit) leaves the device's previous record
// active, which the flow checks by reading it back. Every change to the active record and
// every failure is reported once through `audit`, in one format (docs/daemon.md §audit).
// Deadlines use the monotonic clock (callbacks.mono_s), so a step of the system clock
// neither fails nor stretches a verification.
//
// Partial storage (CommitRequest::host_part): the device holds only part of the fit, so
// `value` is that part; after the confirmed write the flow builds the host-side remainder
// against the part as the device reports it (HostCalibration), and — when the device has no
// calibrated output of its own — runs the verification pose on the device's samples
// corrected by the device part and then the host part. A passed (or not asked for)
// verification hands the remainder to the caller in CommitOutcome::host_calibration (a device
// part that cannot be inverted, i.e. not affine, keeps none: host_calibration_error says why).
// Daemon shutdown (SIGTERM): begin_shutdown() refuses new flows (a flow started afterwards
// fails at once, before touching the device, without an audit row) and cancels every
// running verification, which restores the previous record; the daemon then waits
// (bounded) until running() is 0, so the step in flight finishes, its outcome is recorded
// and the device is back on raw output before the process exits.
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>

#include "calib/drivers/calibration.hpp"
#include "calib/flash/commit_target.hpp"
#include "calib/flash/host_calibration.hpp"
#include "calib/flash/lost_record.hpp"
#include "calib/flash/verification.hpp"
#include "calib/flash/verification_window.hpp"
#include "calib/proto/wire.hpp"
#include "calib/runtime/executor.hpp"
#include "calib/solver/types.hpp"

namespace calib::flash {

enum class CommitStep { kRead, kStage, kReadback, kCommit, kConfirm, kOutput, kVerify };
std::string_view step_name(CommitStep step) noexcept;  // "read", "stage", ..., "verify"

// The flow's one failure type: the first step that failed and why.
struct CommitFailure {
  CommitStep step = CommitStep::kStage;
  Error error;
  std::optional<VerifyCheck> check;  // kVerify with a verdict (not a timeout or unplug)
};
// "<step>: <reason>"; for a failed verdict: "verify: |‖a‖ − g| = … m/s² exceeds the tolerance … m/s²".
std::string failure_text(const CommitFailure& failure);

// One row of the flash audit trail: an attempt or a change of the active record.
struct AuditEntry {
  std::optional<std::uint32_t> old_generation;  // active before (none: empty state)
  std::optional<std::uint32_t> new_generation;  // made active by this step (none: nothing / empty state)
  std::string text;                             // "" for a confirmed write, else what happened
};

struct CommitOutcome {
  std::optional<std::uint32_t> previous_generation;  // active before the flow (none: empty)
  std::optional<std::uint32_t> written_generation;   // committed by the flow (also when later reverted)
  std::optional<std::uint32_t> active_generation;    // active at the end (none: empty state)
  bool verified = false;
  bool restored = false;  // the previous state is active again
  // The device vanished with the unverified written_generation active and did not return
  // within the wait: the service restores it at the next attach (docs/daemon.md).
  bool restore_pending = false;
  std::optional<VerifyCheck> check;
  std::optional<CommitFailure> failure;
  std::string note;  // restore or raw-output trouble, for the operator
  // Partial storage: the remainder to keep host-side (set when the write stands).
  std::optional<HostCalibration> host_calibration;
  std::optional<std::string> host_calibration_error;  // partial storage without a remainder kept
  bool ok() const noexcept { return !failure; }
  // Operator text for a failed flow: the failure, then what is active now.
  std::string error_text() const;
  // For a reply that names the step and the active generation itself: why it failed and
  // whether the new record was removed again.
  std::string reason_text() const;
};

struct VerifySettings {
  bool enabled = true;  // only used when the target can apply its calibration
  double rate_hz = 100.0;
  double verify_s = 1.0;
  double block_s = 0.1;
  double still_factor = 3.0;
  double still_ceiling_mps2 = 0.05;
  double timeout_s = 20.0;
};

// What a partial-storage write keeps host-side (see the note above).
struct HostPartRequest {
  drivers::Calibration fit;                 // the whole fitted model
  std::string host_side;                    // StoragePlan::host_side
  std::string session;                      // for the record (empty: a direct write)
  std::uint64_t unix_s = 0;                 // since when
  std::optional<BoardFitReport> board_fit;  // when the device part is the board's own fit
};

struct CommitRequest {
  drivers::Calibration value;  // the generation is assigned by the flow (the device part with host_part)
  std::optional<HostPartRequest> host_part;
  solver::CalibrationResult result;  // the fit, for the verification tolerance
  VerifySettings verify;
  double return_wait_s = 60.0;  // how long a lost device is waited for (awaiting)
};

enum class CommitPhase { kWriting, kVerifying, kRestoring, kAwaitingDevice, kDone };

struct CommitCallbacks {
  std::function<void(const AuditEntry&)> audit;
  std::function<void(CommitPhase, const CommitOutcome&)> phase;  // entering a phase (not kDone)
  std::function<void(const CommitOutcome&)> done;
  std::function<double()> mono_s;  // monotonic seconds (verification deadline)
  // Entering awaiting: the record to restore when the device is back. Its failure (the
  // store could not keep it) is the caller's to act on; the flow waits all the same.
  std::function<void(const LostRecord&)> lost;
  // Set: between the read and the write, the calibration the device applies as read, to
  // archive in the store (a device that keeps no generations, such as an x-IMU3 or a
  // MAVLink board, has no other copy of it). Its failure ends the flow at the read step,
  // before anything is written.
  std::function<Result<void>(const drivers::CalibrationState&)> archive;
};

class CommitFlow : public std::enable_shared_from_this<CommitFlow> {
 public:
  CommitFlow(std::shared_ptr<CommitTarget> target, runtime::Executor& executor, CommitRequest request,
             CommitCallbacks callbacks);

  // Event-loop thread only.
  void start();
  void feed(std::span<const drivers::Sample> samples);  // samples of this device while verifying
  void tick();                                          // verification timeout
  void target_gone();                                   // unplugged: a running verification awaits the device
  void cancel(const std::string& reason);  // e.g. Abort: a running verification fails, awaiting ends pending
  // awaiting: the service ran restore_lost_record() on the returned device.
  void restore_done(const RestoreReport& report);
  CommitPhase phase() const noexcept { return phase_; }

  // Process-wide, event-loop thread only (see the shutdown note above).
  static void begin_shutdown(const std::string& reason);
  static bool stopping() noexcept;
  static int running() noexcept;  // flows started and not yet done
  const CommitOutcome& outcome() const noexcept { return outcome_; }

 private:
  struct Written;
  static void write_step(CommitTarget& target, const drivers::Calibration& value, Written& w);
  void on_read(Written w);  // with callbacks.archive
  void on_written(Written w);
  void on_output(Result<void> r);
  void end_verification(std::optional<CommitFailure> failure);
  void restore(CommitFailure failure, std::uint32_t active_generation);
  void await_device(std::uint32_t unverified_generation, const std::string& text);
  void give_up_waiting(const std::string& why);
  void finish(const Result<void>& raw);
  void enter(CommitPhase p);

  std::shared_ptr<CommitTarget> target_;
  runtime::Executor& executor_;
  CommitRequest request_;
  CommitCallbacks callbacks_;
  CommitPhase phase_ = CommitPhase::kWriting;
  CommitOutcome outcome_;
  std::optional<drivers::Calibration> previous_value_;
  std::unique_ptr<VerificationWindow> window_;
  double deadline_s_ = 0.0;              // verification (verifying) or the device's return (awaiting)
  std::optional<LostRecord> lost_;       // awaiting
  std::optional<HostCalibration> host_;  // partial storage, from the confirmed write on
};

}  // namespace calib::flash
