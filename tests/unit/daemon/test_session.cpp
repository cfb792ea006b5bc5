// SPDX-License-Identifier: MIT
// The session FSM end to end against fake devices and the real solver: any pose order,
// refusals, motion restarts, multi-device outcomes with a failing write, unplug/resume,
// restore after restart, verification failure with restore, abort.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "calib/flash/device_commit_target.hpp"
#include "calib/solver/result_json.hpp"
#include "calib/solver/solve.hpp"
#include "fake_device.hpp"

using namespace calib;
using namespace calib::session;
using calib::test::FakeDevice;

namespace {

struct Rig {
  test::QueueExecutor exec;
  test::Recorder rec;
  double clock_s = 1.7e9;
  std::vector<std::shared_ptr<FakeDevice>> devices;
  std::shared_ptr<Session> session;
  Eigen::Vector3d at = Eigen::Vector3d::UnitZ();

  SessionDeps deps() {
    SessionDeps d;
    d.executor = &exec;
    d.observer = &rec;
    d.solve = [](std::span<const solver::PoseWindow> p, const solver::SolveOptions& o) { return solver::solve(p, o); };
    d.now_s = [this] { return clock_s; };
    d.mono_s = [this] { return clock_s; };
    return d;
  }

  void add_device(const std::string& serial, unsigned seed, double skew = 1.0) {
    Eigen::Vector3d b(120.0 + seed, -85.0, 40.0 - seed);
    devices.push_back(std::make_shared<FakeDevice>(serial, test::truth_k(skew), b, 4.0, seed));
  }

  void create(SessionOptions o, std::optional<RestoredState> restored = std::nullopt, bool attach = true) {
    std::vector<SlotSpec> slots;
    for (const auto& d : devices) slots.push_back({d->identity().serial, d->identity().serial});
    session = std::make_shared<Session>("s1", std::move(o), slots, deps());
    if (attach) {
      for (const auto& d : devices) session->attach(d->identity().serial, d);
    }
    session->start(std::move(restored));
  }

  // Every device moves to `up` together (one fixture), then stays still for `still_n` samples.
  void pose(const Eigen::Vector3d& up, int still_n = 250, int move_n = 40) {
    for (auto& d : devices) {
      auto m = d->move(at, up, move_n);
      session->feed(d->identity().serial, m);
    }
    for (int chunk = 0; chunk < still_n; chunk += 10) {
      for (auto& d : devices) {
        auto s = d->samples(up, std::min(10, still_n - chunk));
        session->feed(d->identity().serial, s);
      }
      clock_s += 0.1;
      exec.run_all();
    }
    at = up;
  }
};

SessionOptions options(int plan, bool write) {
  SessionOptions o;
  o.plan_name = std::to_string(plan);
  o.plan = *builtin_plan(plan);
  o.solve.model = solver::Model::kM9;
  o.solve.method = solver::Method::kAutocal;
  o.write = write;
  o.collect_s = 2.0;
  return o;
}

void expect_near_truth(const solver::CalibrationResult& r, const FakeDevice& d) {
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j <= i; ++j) {
      EXPECT_NEAR(r.matrix(i, j), d.k()(i, j), 5 * r.matrix_std(i, j) + 2e-8) << i << j;
    }
    EXPECT_NEAR(r.bias[i], d.b()[i], 5 * r.bias_std[i] + 0.05) << i;
  }
}

// The record a device held before the session: an m6 at the nominal ±2 g scale.
cal_record previous_m6_record(std::uint32_t generation = 3) {
  cal_record old{};
  old.generation = generation;
  old.model_id = CAL_MODEL_M6;
  for (int k = 0; k < 3; ++k) old.matrix[k * 4] = static_cast<float>(9.80665 / 16384.0);
  old.g_mps2 = 9.80665F;
  return old;
}

}  // namespace

TEST(Session, TwelvePosesAnyOrderSolveWriteVerify) {
  Rig rig;
  rig.add_device("A1", 1);
  rig.create(options(12, true));
  EXPECT_EQ(rig.session->state(), SessionState::kWaitingStill);
  ASSERT_EQ(rig.rec.count("prompt"), 1);
  auto plan = rig.session->options().plan;
  std::vector<int> order(plan.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  std::shuffle(order.begin(), order.end(), std::mt19937(7));
  for (int p : order) rig.pose(plan[static_cast<std::size_t>(p)].up);
  // Last pose done → solved → written → verifying with the fixture still in place.
  rig.exec.run_all();
  EXPECT_EQ(rig.session->poses_done(), 12);
  rig.pose(rig.at, 200, 0);
  rig.exec.run_all();
  ASSERT_EQ(rig.session->state(), SessionState::kDone);
  auto out = rig.session->outcomes();
  ASSERT_EQ(out.size(), 1U);
  EXPECT_FALSE(out[0].error) << *out[0].error;
  ASSERT_TRUE(out[0].result);
  EXPECT_TRUE(out[0].result->accepted);
  EXPECT_TRUE(out[0].written);
  EXPECT_TRUE(out[0].verified);
  EXPECT_EQ(out[0].generation, 1U);
  expect_near_truth(*out[0].result, *rig.devices[0]);
  EXPECT_EQ(rig.devices[0]->info().generation, 1U);
  EXPECT_EQ(rig.devices[0]->mode(), drivers::OutputMode::kRaw);
  EXPECT_LT(std::abs(out[0].verify_error_mps2), out[0].verify_tolerance_mps2);
  ASSERT_EQ(rig.rec.writes.size(), 1U);
  EXPECT_FALSE(rig.rec.writes[0].old_gen);
  EXPECT_EQ(rig.rec.writes[0].new_gen, 1U);
  // Events: strictly increasing seq, each with session/state/type; ends with finished.
  std::uint64_t last = 0;
  for (const auto& e : rig.rec.events) {
    EXPECT_EQ(e["seq"].get<std::uint64_t>(), last + 1);
    last = e["seq"].get<std::uint64_t>();
    EXPECT_EQ(e["session"], "s1");
    EXPECT_TRUE(e.contains("state") && e.contains("type") && e.contains("time_s"));
  }
  EXPECT_EQ(rig.rec.events.back()["type"], "finished");
  EXPECT_EQ(rig.rec.count("pose_done"), 12);
  // One numbering (docs/control-protocol.md §pose numbers): the pose_index field counts from
  // 0, every text names the pose as the operator sees it, pose_index + 1 ("Pose 1 of 12").
  for (const auto& e : rig.rec.events) {
    if (e["type"] != "pose_done") continue;
    const int index = e["pose_index"].get<int>();
    EXPECT_EQ(e["message"].get<std::string>().rfind("pose " + std::to_string(index + 1) + " (", 0), 0U) << e.dump();
  }
  // No spurious retries for a rig that simply goes from pose to pose.
  EXPECT_TRUE(rig.rec.retry_reasons().empty());
}

TEST(Session, RefusesOffPlanAndDonePoses) {
  Rig rig;
  rig.add_device("A1", 2);
  rig.create(options(6, false));
  rig.pose(Eigen::Vector3d::UnitZ());
  EXPECT_EQ(rig.session->poses_done(), 1);
  rig.pose(Eigen::Vector3d(1, 1, 1).normalized());  // a corner: not on the 6-face plan
  auto reasons = rig.rec.retry_reasons();
  ASSERT_EQ(reasons.size(), 1U);
  EXPECT_EQ(reasons[0], "off_plan");
  rig.pose(Eigen::Vector3d::UnitZ());  // back to a finished pose
  reasons = rig.rec.retry_reasons();
  ASSERT_EQ(reasons.size(), 2U);
  EXPECT_EQ(reasons[1], "already_done");
  EXPECT_EQ(rig.session->poses_done(), 1);
  // The refusal names the nearest pose and the angle to it.
  nlohmann::json retry;
  for (const auto& e : rig.rec.events) {
    if (e["type"] == "retry") retry = e;
  }
  EXPECT_EQ(retry["retry"]["closest_pose_index"], 4);
  EXPECT_EQ(retry["prompt"]["pending"].size(), 5U);
}

TEST(Session, MotionDuringCollectionRestarts) {
  Rig rig;
  rig.add_device("A1", 3);
  rig.create(options(6, false));
  auto& d = *rig.devices[0];
  rig.session->feed("A1", d.samples(Eigen::Vector3d::UnitZ(), 100));
  EXPECT_EQ(rig.session->state(), SessionState::kCollecting);
  rig.session->feed("A1", d.move(Eigen::Vector3d::UnitZ(), Eigen::Vector3d(0.3, 0, 1), 10));
  rig.session->feed("A1", d.move(Eigen::Vector3d(0.3, 0, 1), Eigen::Vector3d::UnitZ(), 10));
  auto reasons = rig.rec.retry_reasons();
  ASSERT_FALSE(reasons.empty());
  EXPECT_EQ(reasons[0], "moved_during_collection");
  EXPECT_EQ(rig.session->poses_done(), 0);
  rig.session->feed("A1", d.samples(Eigen::Vector3d::UnitZ(), 250));
  EXPECT_EQ(rig.session->poses_done(), 1);
  // The window holds only still samples of one collection: 200 of them at 100 Hz, 2 s.
  const auto& w = rig.rec.windows["A1"][4];
  EXPECT_GE(w.n, 200);
  EXPECT_LT(w.n, 220);
  // Its raw samples go with it: exactly the window's (none of the motion or the first,
  // abandoned collection), so they average to its mean.
  const auto& raw = rig.rec.raw_samples["A1"][4];
  ASSERT_EQ(raw.size(), static_cast<std::size_t>(w.n));
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const auto& s : raw) {
    EXPECT_GE(static_cast<double>(s.t_us) * 1e-6, w.t_start_s - 1e-9);
    EXPECT_LE(static_cast<double>(s.t_us) * 1e-6, w.t_end_s + 1e-9);
    sum += Eigen::Vector3d(s.accel[0], s.accel[1], s.accel[2]);
  }
  EXPECT_LT((sum / static_cast<double>(raw.size()) - w.mean).norm(), 1e-6);
}

TEST(Session, RawSamplesOfALongWindowAreBounded) {
  Rig rig;
  rig.add_device("A1", 5);
  SessionOptions o = options(6, false);
  o.collect_s = 30.0;  // 3000 samples at 100 Hz: more than kept
  rig.create(o);
  auto& d = *rig.devices[0];
  rig.session->feed("A1", d.samples(Eigen::Vector3d::UnitZ(), 3400));
  ASSERT_EQ(rig.session->poses_done(), 1);
  const auto& w = rig.rec.windows["A1"][4];
  const auto& raw = rig.rec.raw_samples["A1"][4];
  EXPECT_GT(static_cast<std::size_t>(w.n), kMaxRawSamplesPerPose);
  ASSERT_EQ(raw.size(), kMaxRawSamplesPerPose);
  EXPECT_NEAR(static_cast<double>(raw.back().t_us) * 1e-6, w.t_end_s, 1e-9);  // the window's last ones
}

TEST(Session, SequenceGapRestartsCollection) {
  Rig rig;
  rig.add_device("A1", 4);
  rig.create(options(6, false));
  auto& d = *rig.devices[0];
  rig.session->feed("A1", d.samples(Eigen::Vector3d::UnitZ(), 100));
  (void)d.samples(Eigen::Vector3d::UnitZ(), 3);  // a short gap: tolerated
  rig.session->feed("A1", d.samples(Eigen::Vector3d::UnitZ(), 50));
  EXPECT_TRUE(rig.rec.retry_reasons().empty());
  (void)d.samples(Eigen::Vector3d::UnitZ(), 30);  // longer than a block: restart
  rig.session->feed("A1", d.samples(Eigen::Vector3d::UnitZ(), 20));
  auto reasons = rig.rec.retry_reasons();
  ASSERT_EQ(reasons.size(), 1U);
  EXPECT_EQ(reasons[0], "samples_lost");
  rig.session->feed("A1", d.samples(Eigen::Vector3d::UnitZ(), 220));
  EXPECT_EQ(rig.session->poses_done(), 1);
}

TEST(Session, FourDevicesOneRefusesWriteOthersSucceed) {
  Rig rig;
  for (unsigned i = 0; i < 4; ++i) rig.add_device("D" + std::to_string(i), 10 + i, 0.5 + i * 0.3);
  rig.devices[3]->set_record(previous_m6_record(5));
  rig.devices[3]->set_nak_writes(true);
  rig.create(options(12, true));
  for (const auto& p : rig.session->options().plan) rig.pose(p.up);
  rig.exec.run_all();
  rig.pose(rig.at, 200, 0);
  rig.exec.run_all();
  ASSERT_EQ(rig.session->state(), SessionState::kDone);
  auto out = rig.session->outcomes();
  ASSERT_EQ(out.size(), 4U);
  for (int i = 0; i < 3; ++i) {
    EXPECT_FALSE(out[static_cast<std::size_t>(i)].error) << i;
    EXPECT_TRUE(out[static_cast<std::size_t>(i)].written) << i;
    EXPECT_TRUE(out[static_cast<std::size_t>(i)].verified) << i;
    expect_near_truth(*out[static_cast<std::size_t>(i)].result, *rig.devices[static_cast<std::size_t>(i)]);
  }
  ASSERT_TRUE(out[3].error);
  EXPECT_NE(out[3].error->find("write failed"), std::string::npos) << *out[3].error;
  EXPECT_NE(out[3].error->find("keeps generation 5"), std::string::npos) << *out[3].error;
  EXPECT_FALSE(out[3].written);
  EXPECT_EQ(rig.devices[3]->info().generation, 5U);
  EXPECT_EQ(rig.devices[3]->write_attempts(), 1);
}

TEST(Session, UnplugPausesAndSameSerialResumes) {
  Rig rig;
  rig.add_device("A1", 5);
  rig.create(options(12, false));
  auto plan = rig.session->options().plan;
  rig.pose(plan[0].up);
  rig.pose(plan[1].up);
  rig.session->feed("A1", rig.devices[0]->samples(plan[2].up, 100));  // half a collection
  rig.session->detach("A1");
  EXPECT_EQ(rig.session->state(), SessionState::kPaused);
  EXPECT_EQ(rig.rec.count("device_paused"), 1);
  rig.session->feed("A1", rig.devices[0]->samples(plan[2].up, 300));  // ignored while gone
  EXPECT_EQ(rig.session->poses_done(), 2);
  rig.session->attach("A1", rig.devices[0]);
  EXPECT_EQ(rig.session->state(), SessionState::kWaitingStill);
  EXPECT_EQ(rig.rec.count("device_resumed"), 1);
  for (std::size_t p = 2; p < plan.size(); ++p) rig.pose(plan[p].up);
  rig.exec.run_all();
  EXPECT_EQ(rig.session->state(), SessionState::kDone);
  EXPECT_EQ(rig.session->poses_done(), 12);
}

TEST(Session, RestoredSessionKeepsCompletedPoses) {
  Rig first;
  first.add_device("A1", 6);
  first.create(options(12, false));
  auto plan = first.session->options().plan;
  for (int p = 0; p < 5; ++p) first.pose(plan[static_cast<std::size_t>(p)].up);
  ASSERT_EQ(first.session->poses_done(), 5);

  RestoredState st;
  st.status = first.session->pose_status();
  st.windows = first.rec.windows;
  st.last_seq = first.session->last_seq();
  st.created_s = first.session->created_s();

  Rig second;
  second.devices = first.devices;
  second.at = first.at;
  second.create(options(12, false), st, /*attach=*/false);
  EXPECT_EQ(second.session->state(), SessionState::kPaused);
  EXPECT_EQ(second.session->poses_done(), 5);
  EXPECT_EQ(second.rec.events.front()["seq"].get<std::uint64_t>(), st.last_seq + 1);
  second.session->attach("A1", second.devices[0]);
  EXPECT_EQ(second.session->state(), SessionState::kWaitingStill);
  for (std::size_t p = 5; p < plan.size(); ++p) second.pose(plan[p].up);
  second.exec.run_all();
  ASSERT_EQ(second.session->state(), SessionState::kDone);
  auto out = second.session->outcomes();
  ASSERT_TRUE(out[0].result);
  expect_near_truth(*out[0].result, *second.devices[0]);
}

TEST(Session, FailedVerificationRestoresPreviousCalibration) {
  Rig rig;
  rig.add_device("A1", 7);
  rig.devices[0]->set_record(previous_m6_record());
  rig.devices[0]->set_calibrated_gain(1.01);  // the device applies the record wrongly
  rig.create(options(12, true));
  for (const auto& p : rig.session->options().plan) rig.pose(p.up);
  rig.exec.run_all();
  rig.pose(rig.at, 200, 0);
  rig.exec.run_all();
  ASSERT_EQ(rig.session->state(), SessionState::kFailed);
  auto out = rig.session->outcomes();
  EXPECT_TRUE(out[0].written);
  EXPECT_FALSE(out[0].verified);
  ASSERT_TRUE(out[0].error);
  EXPECT_NE(out[0].error->find("the previous calibration is active again (generation 3)"), std::string::npos)
      << *out[0].error;
  EXPECT_NE(out[0].error->find("exceeds the tolerance"), std::string::npos) << *out[0].error;
  // The device runs exactly the record it had before.
  EXPECT_EQ(out[0].generation, 3U);
  EXPECT_EQ(rig.devices[0]->info().generation, 3U);
  ASSERT_EQ(rig.rec.writes.size(), 2U);
  EXPECT_EQ(rig.rec.writes[1].old_gen, 4U);
  EXPECT_EQ(rig.rec.writes[1].new_gen, 3U);
  EXPECT_NE(rig.rec.writes[1].error.find("restore after verify failure (revert)"), std::string::npos)
      << rig.rec.writes[1].error;
  EXPECT_EQ(rig.devices[0]->info().record.model_id, CAL_MODEL_M6);
  EXPECT_EQ(rig.devices[0]->mode(), drivers::OutputMode::kRaw);
}

// The device vanishes during the verification pose: the session keeps verifying with the
// unverified record reported as pending, and once the service has restored the previous
// record on the device's return the session reports it and ends failed.
TEST(Session, DeviceLostWhileVerifyingReportsTheRestoreOnItsReturn) {
  for (const bool returns : {true, false}) {
    Rig rig;
    rig.add_device("A1", 7);
    rig.devices[0]->set_record(previous_m6_record());
    rig.create(options(12, true));
    for (const auto& p : rig.session->options().plan) rig.pose(p.up);
    rig.exec.run_all();
    ASSERT_EQ(rig.session->state(), SessionState::kVerifying);
    rig.session->detach("A1");
    ASSERT_EQ(rig.rec.lost.size(), 1U);
    EXPECT_EQ(rig.rec.lost[0].unverified_generation, 4U);
    EXPECT_EQ(rig.rec.lost[0].previous_generation, 3U);
    EXPECT_EQ(rig.session->state(), SessionState::kVerifying) << "waits for the device";
    bool told = false;
    for (const auto& e : rig.rec.events) {
      const std::string m = e.contains("message") && e["message"].is_string() ? e["message"].get<std::string>() : "";
      if (m.find("unverified generation 4 is active") != std::string::npos) told = true;
      EXPECT_EQ(m.find("the session resumes"), std::string::npos) << m;
    }
    EXPECT_TRUE(told);
    if (returns) {
      rig.session->attach("A1", rig.devices[0]);
      flash::DeviceCommitTarget target(rig.devices[0]);
      rig.session->restore_done("A1", flash::restore_lost_record(target, rig.rec.lost[0]));
    } else {
      rig.clock_s += 61.0;  // the default wait is 60 s
      rig.session->tick();
    }
    ASSERT_EQ(rig.session->state(), SessionState::kFailed);
    const auto out = rig.session->outcomes();
    ASSERT_TRUE(out[0].error);
    if (returns) {
      EXPECT_EQ(out[0].generation, 3U);
      EXPECT_EQ(rig.devices[0]->info().generation, 3U);
      EXPECT_NE(out[0].error->find("the previous calibration is active again (generation 3)"), std::string::npos)
          << *out[0].error;
    } else {
      EXPECT_EQ(out[0].generation, 4U);
      EXPECT_NE(out[0].error->find("unverified generation 4 active, restore pending (to generation 3)"),
                std::string::npos)
          << *out[0].error;
    }
  }
}

TEST(Session, SkipRedoAndAbort) {
  Rig rig;
  rig.add_device("A1", 8);
  rig.create(options(6, false));
  auto plan = rig.session->options().plan;
  rig.pose(plan[0].up);
  EXPECT_FALSE(rig.session->skip(0));  // done, not pending
  EXPECT_TRUE(rig.session->skip(5));
  EXPECT_EQ(rig.rec.count("pose_skipped"), 1);
  EXPECT_TRUE(rig.session->redo(0));
  EXPECT_EQ(rig.session->poses_done(), 0);
  EXPECT_EQ(rig.rec.count("pose_redo"), 1);
  rig.session->abort();
  EXPECT_EQ(rig.session->state(), SessionState::kAborted);
  EXPECT_EQ(rig.rec.events.back()["type"], "finished");
  EXPECT_FALSE(rig.session->skip(1));
}

TEST(Session, ConfirmStartsCollectionAtOnce) {
  Rig rig;
  rig.add_device("A1", 9);
  auto o = options(6, false);
  rig.create(o);
  auto& d = *rig.devices[0];
  EXPECT_FALSE(rig.session->confirm(std::nullopt));  // nothing still yet
  rig.session->feed("A1", d.move(Eigen::Vector3d::UnitX(), Eigen::Vector3d(0.2, 0, 1), 30));
  rig.session->feed("A1", d.samples(Eigen::Vector3d(0.45, 0, 1), 10));  // 24° off +Z: off-plan
  EXPECT_EQ(rig.rec.retry_reasons().back(), "off_plan");
  // The operator vouches for +Z up (index 4): accepted within twice the tolerance.
  EXPECT_TRUE(rig.session->confirm(4));
  EXPECT_EQ(rig.session->state(), SessionState::kCollecting);
}
