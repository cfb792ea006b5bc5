// SPDX-License-Identifier: MIT
// The flash commit flow against a scripted CommitTarget that fails at any chosen step: after
// every failure the active record is exactly the one before (or the empty state), the device
// is back in raw output and the audit trail says what happened; plus the calibration value
// conversions, the calibd-wire adapter's record mapping and the verification verdict.
#include <gtest/gtest.h>

#include <limits>

#include "calib/flash/calibration_value.hpp"
#include "calib/flash/commit_flow.hpp"
#include "calib/flash/device_commit_target.hpp"
#include "fake_device.hpp"

using namespace calib;
using flash::CommitStep;

namespace {

solver::CalibrationResult result_for(const Eigen::Matrix3d& k, const Eigen::Vector3d& b) {
  solver::CalibrationResult r;
  r.model = solver::Model::kM9;
  r.matrix = k;
  r.bias = b;
  r.g_mps2 = 9.80665;
  r.matrix_std = Eigen::Matrix3d::Constant(1e-8);
  r.bias_std = Eigen::Vector3d::Constant(0.05);
  r.rms_norm_error_after = 2e-4;
  return r;
}

// A device with a two-slot store: `fail_at` makes one step fail the way a real device does.
class ScriptedTarget final : public flash::CommitTarget {
 public:
  enum class Fail { kNone, kRead, kStage, kReadback, kCommit, kConfirm, kOutput, kRevert };
  Fail fail_at = Fail::kNone;
  bool revert_supported = true;
  bool applies = true;                              // false: no calibrated output of its own (MAVLink, WitMotion)
  bool gone = false;                                // unplugged: every request fails with kDeviceGone
  std::optional<drivers::CalibrationState> active;  // none: empty state
  std::optional<drivers::CalibrationState> other;   // the other slot
  drivers::OutputMode mode = drivers::OutputMode::kRaw;
  int writes = 0;

  bool can_store() const override { return true; }
  bool can_apply() const override { return applies; }
  Result<drivers::CalibrationState> read() override {
    if (gone) return fail(ErrorCode::kDeviceGone, "gone");
    if (fail_at == Fail::kRead) return fail(ErrorCode::kTimeout, "no reply");
    return state();
  }
  Result<drivers::CalibrationState> write(const drivers::Calibration& v, std::uint32_t generation) override {
    ++writes;
    if (gone) return fail(ErrorCode::kDeviceGone, "gone");
    if (fail_at == Fail::kStage) return fail(ErrorCode::kNak, "stage: NAK write_refused");
    if (fail_at == Fail::kReadback) return fail(ErrorCode::kVerifyFailed, "readback: differs in bias[0]");
    if (fail_at == Fail::kCommit) return fail(ErrorCode::kNak, "commit: NAK flash_error");
    other = active;
    active = drivers::CalibrationState{true, generation, v, "slot"};
    if (fail_at == Fail::kConfirm) return fail(ErrorCode::kNak, "confirm: NAK flash_error");
    return state();
  }
  Result<drivers::CalibrationState> revert(std::uint32_t generation) override {
    if (gone) return fail(ErrorCode::kDeviceGone, "gone");
    if (!revert_supported) return fail(ErrorCode::kUnsupported, "no revert");
    if (fail_at == Fail::kRevert) return fail(ErrorCode::kTimeout, "no reply");
    if (!active || active->generation != generation) return fail(ErrorCode::kNak, "generation_mismatch");
    active = other;
    other.reset();
    return state();
  }
  Result<void> set_output(drivers::OutputMode m) override {
    if (gone) return fail(ErrorCode::kDeviceGone, "gone");
    if (m == drivers::OutputMode::kCalibrated && fail_at == Fail::kOutput) return fail(ErrorCode::kNak, "flash_error");
    mode = m;
    return {};
  }
  drivers::CalibrationState state() const { return active ? *active : drivers::CalibrationState{}; }
};

// Calibrated samples (µm/s²) of a device at rest whose output has the norm `norm_mps2`.
std::vector<drivers::Sample> calibrated_samples(double norm_mps2, int n) {
  std::vector<drivers::Sample> out;
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 2000.0);  // 2 mm/s² per sample
  for (int i = 0; i < n; ++i) {
    drivers::Sample s{};
    s.seq = static_cast<std::uint32_t>(i);
    s.t_us = static_cast<std::uint64_t>(i) * 10000;
    s.accel = {static_cast<std::int32_t>(noise(rng)), static_cast<std::int32_t>(noise(rng)),
               static_cast<std::int32_t>(std::lround(norm_mps2 * 1e6 + noise(rng)))};
    s.flags = drivers::kSampleCalibrated;
    out.push_back(s);
  }
  return out;
}

struct FlowRun {
  test::QueueExecutor exec;
  std::shared_ptr<ScriptedTarget> target = std::make_shared<ScriptedTarget>();
  std::vector<flash::AuditEntry> audit;
  std::vector<flash::LostRecord> lost;
  std::optional<flash::CommitOutcome> done;
  std::shared_ptr<flash::CommitFlow> flow;
  double clock_s = 100.0;
  std::function<Result<void>(const drivers::CalibrationState&)> archive;  // unset: none

  void start(const solver::CalibrationResult& r, bool verify = true) {
    flash::CommitRequest req;
    req.value = *flash::calibration_from_result(r, 1700000000);
    req.result = r;
    req.verify.enabled = verify;
    flash::CommitCallbacks cb;
    cb.audit = [this](const flash::AuditEntry& a) { audit.push_back(a); };
    cb.done = [this](const flash::CommitOutcome& o) { done = o; };
    cb.mono_s = [this] { return clock_s; };
    cb.lost = [this](const flash::LostRecord& l) { lost.push_back(l); };
    cb.archive = archive;
    flow = std::make_shared<flash::CommitFlow>(target, exec, std::move(req), std::move(cb));
    flow->start();
    exec.run_all();
  }
  // A write of only `on_device` (what a partial-storage device holds) of the fit `r`.
  void start_partial(const solver::CalibrationResult& r, const drivers::Calibration& on_device, bool verify = true) {
    flash::CommitRequest req;
    req.verify.enabled = verify;
    req.value = on_device;
    req.host_part =
        flash::HostPartRequest{*flash::calibration_from_result(r, 1700000000), "misalignment", "S", 42, std::nullopt};
    req.result = r;
    flash::CommitCallbacks cb;
    cb.audit = [this](const flash::AuditEntry& a) { audit.push_back(a); };
    cb.done = [this](const flash::CommitOutcome& o) { done = o; };
    cb.mono_s = [this] { return clock_s; };
    flow = std::make_shared<flash::CommitFlow>(target, exec, std::move(req), std::move(cb));
    flow->start();
    exec.run_all();
  }
  void hold_still(double norm_mps2) {
    flow->feed(calibrated_samples(norm_mps2, 300));
    exec.run_all();
  }
};

// Raw counts (no calibrated flag) of a device at rest under the fit a = K·(u − b), with
// `true_norm_mps2` of specific force along z.
std::vector<drivers::Sample> raw_samples_at_rest(const solver::CalibrationResult& fit, double true_norm_mps2) {
  std::vector<drivers::Sample> out;
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0.0, 3.0);  // counts
  const Eigen::Vector3d u = fit.matrix.inverse() * Eigen::Vector3d(0, 0, true_norm_mps2) + fit.bias;
  for (int i = 0; i < 300; ++i) {
    drivers::Sample s{};
    s.seq = static_cast<std::uint32_t>(i);
    s.t_us = static_cast<std::uint64_t>(i) * 10000;
    for (int k = 0; k < 3; ++k)
      s.accel[static_cast<std::size_t>(k)] = static_cast<std::int32_t>(std::lround(u[k] + noise(rng)));
    out.push_back(s);
  }
  return out;
}

// A fit with misalignment and the m6 part a board would hold of it.
solver::CalibrationResult misaligned_result() {
  Eigen::Matrix3d k;
  k << 6.1e-4, 0, 0, 3e-6, 5.9e-4, 0, -2e-6, 4e-6, 6.0e-4;
  return result_for(k, Eigen::Vector3d(40, -25, 60));
}
drivers::Calibration board_part_of(const solver::CalibrationResult& r) {
  drivers::Calibration d;
  d.model = "m6";
  d.matrix = {r.matrix(0, 0), 0, 0, 0, r.matrix(1, 1), 0, 0, 0, r.matrix(2, 2)};
  d.bias = {r.bias[0], r.bias[1], r.bias[2]};
  d.g_mps2 = r.g_mps2;
  return d;
}

bool same(const drivers::CalibrationState& a, const drivers::CalibrationState& b) {
  return a.has_calibration == b.has_calibration && a.generation == b.generation && a.value == b.value;
}

drivers::CalibrationState previous_record() {
  drivers::CalibrationState st;
  st.has_calibration = true;
  st.generation = 5;
  st.value.model = "m6";
  st.value.matrix = {6e-4, 0, 0, 0, 6e-4, 0, 0, 0, 6e-4};
  return st;
}

const auto kGood = result_for(Eigen::Matrix3d::Identity() * 6e-4, Eigen::Vector3d::Zero());

}  // namespace

TEST(FlashCommit, VerifiedWriteLeavesTheNewRecordAndRawOutput) {
  FlowRun run;
  run.target->active = previous_record();
  run.start(kGood);
  ASSERT_EQ(run.flow->phase(), flash::CommitPhase::kVerifying);
  EXPECT_EQ(run.target->mode, drivers::OutputMode::kCalibrated);
  run.hold_still(9.80665);
  ASSERT_TRUE(run.done);
  EXPECT_TRUE(run.done->ok()) << run.done->error_text();
  EXPECT_TRUE(run.done->verified);
  EXPECT_EQ(run.done->previous_generation, 5U);
  EXPECT_EQ(run.done->active_generation, 6U);
  EXPECT_EQ(run.target->state().generation, 6U);
  EXPECT_EQ(run.target->mode, drivers::OutputMode::kRaw);
  ASSERT_EQ(run.audit.size(), 1U);
  EXPECT_EQ(run.audit[0].old_generation, 5U);
  EXPECT_EQ(run.audit[0].new_generation, 6U);
  EXPECT_EQ(run.audit[0].text, "");
}

TEST(FlashCommit, TheActiveRecordIsArchivedBeforeTheWrite) {
  FlowRun run;
  run.target->active = previous_record();
  std::vector<std::pair<drivers::CalibrationState, int>> archived;  // with the writes made by then
  run.archive = [&](const drivers::CalibrationState& st) -> Result<void> {
    archived.emplace_back(st, run.target->writes);
    return {};
  };
  run.start(kGood);
  run.hold_still(9.80665);
  ASSERT_TRUE(run.done);
  EXPECT_TRUE(run.done->ok()) << run.done->error_text();
  ASSERT_EQ(archived.size(), 1U);
  EXPECT_TRUE(same(archived[0].first, previous_record()));
  EXPECT_EQ(archived[0].second, 0);
  EXPECT_EQ(run.target->writes, 1);
}

TEST(FlashCommit, AFailedArchiveWritesNothing) {
  FlowRun run;
  run.target->active = previous_record();
  run.archive = [](const drivers::CalibrationState&) -> Result<void> { return fail(ErrorCode::kIo, "disk I/O error"); };
  run.start(kGood);
  ASSERT_TRUE(run.done);
  ASSERT_TRUE(run.done->failure);
  EXPECT_EQ(run.done->failure->step, flash::CommitStep::kRead);
  EXPECT_EQ(run.target->writes, 0);
  EXPECT_TRUE(same(run.target->state(), previous_record()));
  ASSERT_EQ(run.audit.size(), 1U);
  EXPECT_EQ(run.audit[0].text, "read: io: archive of the active calibration: disk I/O error") << run.audit[0].text;
}

TEST(FlashCommit, FailedVerificationRestoresThePreviousRecordExactly) {
  FlowRun run;
  run.target->active = previous_record();
  run.start(kGood);
  run.hold_still(0.980665);  // the device's output is a tenth of gravity
  ASSERT_TRUE(run.done);
  ASSERT_FALSE(run.done->ok());
  EXPECT_EQ(run.done->failure->step, CommitStep::kVerify);
  ASSERT_TRUE(run.done->check);
  EXPECT_GT(run.done->check->tolerance_mps2, 0.0);
  EXPECT_TRUE(run.done->restored);
  EXPECT_EQ(run.done->active_generation, 5U);
  EXPECT_TRUE(same(run.target->state(), previous_record()));
  EXPECT_EQ(run.target->mode, drivers::OutputMode::kRaw);
  const std::string text = run.done->error_text();
  EXPECT_NE(text.find("exceeds the tolerance"), std::string::npos) << text;
  EXPECT_NE(text.find("generation 5"), std::string::npos) << text;
  ASSERT_EQ(run.audit.size(), 2U);
  EXPECT_EQ(run.audit[1].old_generation, 6U);
  EXPECT_EQ(run.audit[1].new_generation, 5U);
  EXPECT_EQ(run.audit[1].text, "restore after verify failure (revert): generation 5 active");
}

TEST(FlashCommit, FreshDeviceReturnsToTheEmptyState) {
  FlowRun run;
  run.start(kGood);
  run.hold_still(0.980665);
  ASSERT_TRUE(run.done && !run.done->ok());
  EXPECT_TRUE(run.done->restored);
  EXPECT_FALSE(run.done->active_generation);
  EXPECT_FALSE(run.target->state().has_calibration);
  ASSERT_EQ(run.audit.size(), 2U);
  EXPECT_FALSE(run.audit[0].old_generation);
  EXPECT_EQ(run.audit[0].new_generation, 1U);
  EXPECT_EQ(run.audit[1].old_generation, 1U);
  EXPECT_FALSE(run.audit[1].new_generation);
  EXPECT_NE(run.done->error_text().find("the empty state"), std::string::npos) << run.done->error_text();
}

TEST(FlashCommit, EveryStepFailureLeavesThePreviousState) {
  using Fail = ScriptedTarget::Fail;
  const std::pair<Fail, CommitStep> cases[] = {
      {Fail::kRead, CommitStep::kRead},         {Fail::kStage, CommitStep::kStage},
      {Fail::kReadback, CommitStep::kReadback}, {Fail::kCommit, CommitStep::kCommit},
      {Fail::kConfirm, CommitStep::kConfirm},   {Fail::kOutput, CommitStep::kOutput}};
  for (const bool fresh : {false, true}) {
    for (const auto& [fail_at, step] : cases) {
      FlowRun run;
      if (!fresh) run.target->active = previous_record();
      const auto before = run.target->state();
      run.target->fail_at = fail_at;
      run.start(kGood);
      ASSERT_TRUE(run.done) << flash::step_name(step);
      ASSERT_FALSE(run.done->ok());
      EXPECT_EQ(run.done->failure->step, step);
      EXPECT_TRUE(same(run.target->state(), before)) << flash::step_name(step) << " fresh " << fresh;
      EXPECT_EQ(run.target->mode, drivers::OutputMode::kRaw);
      // The attempt row names the failing step; a confirmed write (then the output failed) is
      // a plain write row; a committed record adds the restore row.
      ASSERT_FALSE(run.audit.empty());
      const std::string name(flash::step_name(step));
      if (fail_at == Fail::kOutput) {
        EXPECT_EQ(run.audit[0].text, "");
      } else {
        EXPECT_TRUE(run.audit[0].text.starts_with(name + ":")) << run.audit[0].text;
      }
      const bool committed = fail_at == Fail::kConfirm || fail_at == Fail::kOutput;
      ASSERT_EQ(run.audit.size(), committed ? 2U : 1U) << name;
      if (committed) {
        EXPECT_TRUE(run.audit[1].text.starts_with("restore after " + name + " failure (revert)")) << run.audit[1].text;
      }
    }
  }
}

TEST(FlashCommit, TimeoutAndCancelRestoreToo) {
  for (int how = 0; how < 2; ++how) {
    FlowRun run;
    run.target->active = previous_record();
    run.start(kGood);
    ASSERT_EQ(run.flow->phase(), flash::CommitPhase::kVerifying);
    if (how == 0) {
      run.clock_s += 21.0;
      run.flow->tick();
    } else {
      run.flow->cancel("aborted");
    }
    run.exec.run_all();
    ASSERT_TRUE(run.done);
    EXPECT_EQ(run.done->failure->step, CommitStep::kVerify);
    EXPECT_TRUE(same(run.target->state(), previous_record())) << how;
  }
}

// Unplugged during the verification pose: the flow waits with the unverified record active,
// hands over exactly what to restore, and reports the restore once the device is back.
TEST(FlashCommit, LostDuringVerificationWaitsAndReportsTheRestoreOnReturn) {
  FlowRun run;
  run.target->active = previous_record();
  run.start(kGood);
  ASSERT_EQ(run.flow->phase(), flash::CommitPhase::kVerifying);
  run.target->gone = true;
  run.flow->target_gone();
  EXPECT_EQ(run.exec.pending(), 0U) << "nothing is sent to a device that is gone";
  ASSERT_EQ(run.flow->phase(), flash::CommitPhase::kAwaitingDevice);
  EXPECT_FALSE(run.done);
  ASSERT_EQ(run.lost.size(), 1U);
  EXPECT_EQ(run.lost[0].unverified_generation, 6U);
  EXPECT_EQ(run.lost[0].previous_generation, 5U);
  ASSERT_EQ(run.audit.size(), 2U);
  EXPECT_EQ(run.audit[1].new_generation, 6U);
  EXPECT_NE(run.audit[1].text.find("unverified generation 6 active, restore pending"), std::string::npos)
      << run.audit[1].text;
  run.clock_s += 30.0;
  run.flow->tick();
  EXPECT_FALSE(run.done) << "still within the wait";
  // Back (the same flash): the service runs the restore and reports it.
  run.target->gone = false;
  run.target->mode = drivers::OutputMode::kCalibrated;
  const auto report = flash::restore_lost_record(*run.target, run.lost[0]);
  EXPECT_FALSE(report.pending);
  EXPECT_TRUE(report.restored);
  EXPECT_EQ(report.text.rfind("restore at re-attach (revert): generation 5 active", 0), 0U) << report.text;
  run.flow->restore_done(report);
  ASSERT_TRUE(run.done);
  EXPECT_TRUE(run.done->restored);
  EXPECT_FALSE(run.done->restore_pending);
  EXPECT_EQ(run.done->active_generation, 5U);
  EXPECT_TRUE(same(run.target->state(), previous_record()));
  EXPECT_EQ(run.target->mode, drivers::OutputMode::kRaw);
}

TEST(FlashCommit, LostDeviceNotBackInTimeEndsWithTheRestorePending) {
  for (int how = 0; how < 2; ++how) {
    FlowRun run;
    run.start(kGood);  // a fresh device: the empty state comes back later
    run.target->gone = true;
    run.flow->target_gone();
    if (how == 0) {
      run.clock_s += 61.0;
      run.flow->tick();
    } else {
      run.flow->cancel("calibd is stopping");
    }
    ASSERT_TRUE(run.done) << how;
    EXPECT_TRUE(run.done->restore_pending);
    EXPECT_FALSE(run.done->restored);
    EXPECT_EQ(run.done->active_generation, 1U);
    EXPECT_NE(run.done->error_text().find(
                  "unverified generation 1 active, restore pending (to the empty state (no calibration))"),
              std::string::npos)
        << run.done->error_text();
    // A report that comes after the flow ended changes nothing.
    run.flow->restore_done(flash::RestoreReport{false, true, std::nullopt, "late", {}});
    EXPECT_FALSE(run.done->restored);
  }
}

// Unplugged while a failed verification is being undone: the revert cannot reach the device.
TEST(FlashCommit, LostDuringTheRestoreWaitsToo) {
  FlowRun run;
  run.target->active = previous_record();
  run.start(kGood);
  run.target->gone = true;
  run.flow->feed(calibrated_samples(0.5, 300));  // fails the verdict → restore
  run.exec.run_all();
  ASSERT_EQ(run.flow->phase(), flash::CommitPhase::kAwaitingDevice);
  ASSERT_EQ(run.lost.size(), 1U);
  EXPECT_EQ(run.lost[0].unverified_generation, 6U);
  EXPECT_NE(run.audit.back().text.find("restore after verify failure: device gone"), std::string::npos)
      << run.audit.back().text;
}

TEST(FlashCommit, RestoreOfALostRecordNeverRemovesARecordItDidNotWrite) {
  const flash::LostRecord lost{6, 5, std::nullopt};
  {
    ScriptedTarget t;  // the unverified record did not stay (e.g. a power cut before the commit finished)
    t.active = previous_record();
    const auto r = flash::restore_lost_record(t, lost);
    EXPECT_TRUE(r.restored);
    EXPECT_FALSE(r.pending);
    EXPECT_NE(r.text.find("already active"), std::string::npos) << r.text;
  }
  {
    ScriptedTarget t;  // someone else wrote generation 9 meanwhile
    t.active = previous_record();
    t.active->generation = 9;
    const auto r = flash::restore_lost_record(t, lost);
    EXPECT_FALSE(r.restored);
    EXPECT_FALSE(r.pending);
    EXPECT_EQ(t.active->generation, 9U);
    EXPECT_NE(r.text.find("left unchanged"), std::string::npos) << r.text;
  }
  {
    ScriptedTarget t;  // gone again before it answered
    t.gone = true;
    const auto r = flash::restore_lost_record(t, lost);
    EXPECT_TRUE(r.pending);
    EXPECT_FALSE(r.restored);
  }
  {
    ScriptedTarget t;  // no revert: the previous parameters come back as a new generation
    t.revert_supported = false;
    t.active = previous_record();
    t.active->generation = 6;
    flash::LostRecord with_value = lost;
    with_value.previous_value = previous_record().value;
    const auto r = flash::restore_lost_record(t, with_value);
    EXPECT_TRUE(r.restored);
    EXPECT_EQ(r.active_generation, 7U);
    EXPECT_EQ(t.active->value, previous_record().value);
  }
}

// A device without generations (a MAVLink board) reads back as generation 0 whatever its
// parameters: after a reboot during write-back it claims the previous generation, but its
// parameters are partly new. They tell: the previous ones are written back; the old ones
// unchanged are already restored.
TEST(FlashCommit, RestoreOfALostRecordOnADeviceWithoutGenerationsComparesItsParameters) {
  flash::LostRecord lost{1, 0, previous_record().value};
  {
    ScriptedTarget t;
    t.revert_supported = false;
    t.active = previous_record();
    t.active->generation = 0;
    t.active->value.bias[1] += 3.0;  // the parameters set before the reboot
    const auto r = flash::restore_lost_record(t, lost);
    EXPECT_TRUE(r.restored) << r.text;
    EXPECT_FALSE(r.pending);
    EXPECT_NE(r.text.find("rewrite of the previous parameters"), std::string::npos) << r.text;
    EXPECT_EQ(t.active->value, previous_record().value);
  }
  {
    ScriptedTarget t;
    t.revert_supported = false;
    t.active = previous_record();
    t.active->generation = 0;  // the board lost the unsaved sets (PX4)
    const auto r = flash::restore_lost_record(t, lost);
    EXPECT_TRUE(r.restored);
    EXPECT_NE(r.text.find("already active"), std::string::npos) << r.text;
  }
}

TEST(FlashCommit, WithoutRevertThePreviousValueIsRewritten) {
  FlowRun run;
  run.target->active = previous_record();
  run.target->revert_supported = false;
  run.start(kGood);
  run.hold_still(0.980665);
  ASSERT_TRUE(run.done);
  EXPECT_TRUE(run.done->restored);
  EXPECT_EQ(run.done->active_generation, 7U);
  EXPECT_EQ(run.target->state().value, previous_record().value);
}

TEST(FlashCommit, FailedRestoreIsReportedAndAudited) {
  FlowRun run;
  run.target->active = previous_record();
  run.start(kGood);
  run.target->fail_at = ScriptedTarget::Fail::kRevert;
  run.hold_still(0.980665);
  ASSERT_TRUE(run.done);
  EXPECT_FALSE(run.done->restored);
  EXPECT_EQ(run.done->active_generation, 6U);
  EXPECT_NE(run.done->error_text().find("could not be removed"), std::string::npos) << run.done->error_text();
  ASSERT_EQ(run.audit.size(), 2U);
  EXPECT_NE(run.audit[1].text.find("failed"), std::string::npos);
}

TEST(FlashValue, FromResultToRecordAndBack) {
  auto r = result_for(test::truth_k(), Eigen::Vector3d(120, -85, 40));
  auto v = flash::calibration_from_result(r, 1700000000);
  ASSERT_TRUE(v);
  EXPECT_EQ(v->model, "m9");
  auto rec = drivers::wire::record_from_calibration(*v, 7);
  ASSERT_TRUE(rec);
  EXPECT_EQ(rec->generation, 7U);
  EXPECT_EQ(rec->model_id, CAL_MODEL_M9);
  EXPECT_EQ(rec->flags, 0);
  EXPECT_FLOAT_EQ(rec->matrix[3], static_cast<float>(r.matrix(1, 0)));
  EXPECT_FLOAT_EQ(rec->bias[1], -85.0F);
  proto::CalInfo info;
  info.has_record = true;
  info.generation = 7;
  info.record = *rec;
  auto j = flash::calibration_json(drivers::wire::state_from_cal_info(info));
  EXPECT_EQ(j["generation"], 7);
  EXPECT_EQ(j["model"], "m9");
  EXPECT_EQ(j["matrix"].size(), 3U);
  EXPECT_TRUE(j["quadratic"].is_null());
  EXPECT_EQ(j["bias"][1].get<double>(), -85.0);
  r.bias[0] = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(flash::calibration_from_result(r, 0));
  EXPECT_TRUE(flash::calibration_json(drivers::CalibrationState{}).is_null());
  drivers::Calibration unknown;
  unknown.model = "m7";
  EXPECT_FALSE(drivers::wire::record_from_calibration(unknown, 1));
}

TEST(FlashVerify, ToleranceComesFromNoiseFitAndParameters) {
  auto r = result_for(test::truth_k(), Eigen::Vector3d::Zero());
  const Eigen::Matrix3d cov = Eigen::Matrix3d::Identity() * (0.01 * 0.01);  // 0.01 m/s² per sample
  // Tolerance: 4·sqrt(1e-4/100 + (2e-4)² + σ_param²) + 1e-5·g, with σ_param ≈ 0.03 µ-scale and
  // bias 0.05 counts · 6e-4 m/s²/count ≈ 3e-5 m/s².
  auto ok = flash::check_verification(Eigen::Vector3d(0, 0, 9.80665 + 0.0005), cov, 100, r);
  EXPECT_TRUE(ok.passed);
  EXPECT_GT(ok.tolerance_mps2, 4 * 1e-3);
  EXPECT_LT(ok.tolerance_mps2, 6e-3);
  auto bad = flash::check_verification(Eigen::Vector3d(0, 0, 9.80665 * 1.01), cov, 100, r);
  EXPECT_FALSE(bad.passed);
  EXPECT_NEAR(bad.error_mps2, 0.0980665, 1e-9);
  auto none = flash::check_verification(Eigen::Vector3d::Zero(), cov, 0, r);
  EXPECT_FALSE(none.passed);
  // A hand-made calibration without uncertainties still gets a finite tolerance.
  r.rms_norm_error_after = std::numeric_limits<double>::quiet_NaN();
  r.matrix_std = Eigen::Matrix3d::Constant(std::numeric_limits<double>::quiet_NaN());
  auto handmade = flash::check_verification(Eigen::Vector3d(0, 0, 0.98), cov, 100, r);
  EXPECT_TRUE(std::isfinite(handmade.tolerance_mps2));
  EXPECT_FALSE(handmade.passed);
}

TEST(FlashCommit, PartialStorageVerifiesTheDevicePartThenTheHostPartOnTheHost) {
  FlowRun run;
  run.target->applies = false;
  const auto fit = misaligned_result();
  run.start_partial(fit, board_part_of(fit));
  ASSERT_EQ(run.flow->phase(), flash::CommitPhase::kVerifying);
  EXPECT_EQ(run.target->mode, drivers::OutputMode::kRaw);  // nothing switched on the device
  run.flow->feed(raw_samples_at_rest(fit, 9.80665));
  run.exec.run_all();
  ASSERT_TRUE(run.done);
  EXPECT_TRUE(run.done->ok()) << run.done->error_text();
  EXPECT_TRUE(run.done->verified);
  ASSERT_TRUE(run.done->host_calibration);
  const auto& host = *run.done->host_calibration;
  ASSERT_TRUE(host.on_device);
  EXPECT_EQ(*host.on_device, run.target->state().value);  // against what the device holds
  EXPECT_EQ(host.fit.matrix[3], fit.matrix(1, 0));
  EXPECT_EQ(host.session, "S");
  EXPECT_EQ(host.since_unix_s, 42U);
}

TEST(FlashCommit, PartialStorageWithAFailedHostVerificationRestoresAndKeepsNoRemainder) {
  FlowRun run;
  run.target->applies = false;
  run.target->active = previous_record();
  const auto fit = misaligned_result();
  run.start_partial(fit, board_part_of(fit));
  run.flow->feed(raw_samples_at_rest(fit, 9.0));  // the fit is wrong by 0.8 m/s² here
  run.exec.run_all();
  ASSERT_TRUE(run.done);
  ASSERT_FALSE(run.done->ok());
  EXPECT_EQ(run.done->failure->step, CommitStep::kVerify);
  EXPECT_TRUE(run.done->restored);
  EXPECT_FALSE(run.done->host_calibration);
  EXPECT_TRUE(same(run.target->state(), previous_record()));
}

TEST(FlashCommit, PartialStorageWithoutVerificationStillHandsOverTheRemainder) {
  FlowRun run;
  run.target->applies = false;
  const auto fit = misaligned_result();
  run.start_partial(fit, board_part_of(fit), /*verify=*/false);
  ASSERT_TRUE(run.done);
  EXPECT_TRUE(run.done->ok()) << run.done->error_text();
  EXPECT_FALSE(run.done->verified);
  EXPECT_TRUE(run.done->host_calibration);
}

TEST(FlashCommit, PartialStorageCancelledDuringTheHostVerificationKeepsNoRemainder) {
  FlowRun run;
  run.target->applies = false;
  const auto fit = misaligned_result();
  run.start_partial(fit, board_part_of(fit));
  ASSERT_EQ(run.flow->phase(), flash::CommitPhase::kVerifying);
  run.flow->cancel("aborted");
  run.exec.run_all();
  ASSERT_TRUE(run.done);
  EXPECT_FALSE(run.done->ok());
  EXPECT_TRUE(run.done->restored);
  EXPECT_FALSE(run.done->host_calibration);
}

TEST(FlashCommit, PartialStorageWithADevicePartItCannotInvertKeepsTheWriteWithoutARemainder) {
  FlowRun run;
  const auto fit = misaligned_result();
  drivers::Calibration quadratic_part = board_part_of(fit);
  quadratic_part.quadratic = {1e-6, 0, 0};  // e.g. a record with quadratic but no temperature terms
  run.start_partial(fit, quadratic_part, /*verify=*/false);
  ASSERT_TRUE(run.done);
  EXPECT_TRUE(run.done->ok()) << run.done->error_text();
  EXPECT_EQ(run.target->state().value, quadratic_part);
  EXPECT_FALSE(run.done->host_calibration);
  ASSERT_TRUE(run.done->host_calibration_error);
  EXPECT_NE(run.done->host_calibration_error->find("affine"), std::string::npos);
}
