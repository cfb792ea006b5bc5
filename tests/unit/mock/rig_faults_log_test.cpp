// SPDX-License-Identifier: MIT
// Unit tests of the rig motion model and its request handler, the fault injector, the
// traffic log format and the simulated NOR flash primitives.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>

#include "faults.hpp"
#include "nor_flash.hpp"
#include "rig.hpp"
#include "rig_server.hpp"
#include "traffic_log.hpp"
#include "truth_model.hpp"

namespace calib::mock {
namespace {

TEST(Rig, StillPoseReadsGravityReactionInTheSensorFrame) {
  Rig rig(1, kStandardGravity);
  EXPECT_LT((rig.kinematics(0.0).specific_force_mps2 - Eigen::Vector3d(0, 0, kStandardGravity)).norm(), 1e-12);
  for (const char* pose : {"+x", "-x", "+y", "-y", "+z", "-z"}) {
    const Eigen::Vector3d g = pose_gravity(pose).value();
    ASSERT_TRUE(rig.move(10.0, g, 0.5, 0.0));
    EXPECT_FALSE(rig.status(10.2).settled);
    EXPECT_TRUE(rig.status(10.2).moving);
    EXPECT_TRUE(rig.status(10.5).settled);
    EXPECT_LT((rig.kinematics(10.6).specific_force_mps2 - g * kStandardGravity).norm(), 1e-9) << pose;
    EXPECT_LT(rig.kinematics(10.6).omega_dps.norm(), 1e-9);
  }
  EXPECT_FALSE(pose_gravity("up"));
  EXPECT_FALSE(rig.move(0.0, Eigen::Vector3d::Zero(), 1.0, 0.0));
  EXPECT_FALSE(rig.move(0.0, Eigen::Vector3d::UnitX(), -1.0, 0.0));
}

TEST(Rig, AMoveCarriesMotionAccelerationAndRotation) {
  Rig rig(2, kStandardGravity);
  ASSERT_TRUE(rig.move(1.0, Eigen::Vector3d(1, 0, 0), 1.0, 0.0));
  double max_dev = 0.0;
  double max_rate = 0.0;
  for (double t = 1.0; t < 2.0; t += 0.01) {
    const RigKinematics k = rig.kinematics(t);
    max_dev = std::max(max_dev, std::abs(k.specific_force_mps2.norm() - kStandardGravity));
    max_rate = std::max(max_rate, k.omega_dps.norm());
  }
  EXPECT_GT(max_dev, 0.05);
  // A 90° minimum-jerk rotation over 1 s peaks at 1.875·90 °/s.
  EXPECT_NEAR(max_rate, 1.875 * 90.0, 3.0);
}

TEST(Rig, PlacementTiltErrorHasExactlyTheSetSize) {
  Rig rig(3, kStandardGravity);
  rig.set_tilt_error_deg(0.5);
  for (int i = 0; i < 6; ++i) {
    const Eigen::Vector3d g = i % 2 ? Eigen::Vector3d(0, 0, 1) : Eigen::Vector3d(0, -1, 0);
    ASSERT_TRUE(rig.move(i, g, 0.0, 0.0));
    const RigStatus st = rig.status(i + 0.1);
    EXPECT_LT((st.gravity - g).norm(), 1e-12) << "status reports the commanded pose";
    const double angle = std::acos(std::clamp(st.actual_gravity.dot(g), -1.0, 1.0)) * 180.0 / std::numbers::pi;
    EXPECT_NEAR(angle, 0.5, 1e-6);
    EXPECT_LT((rig.kinematics(i + 0.1).specific_force_mps2 / kStandardGravity - st.actual_gravity).norm(), 1e-9);
  }
}

TEST(Rig, TremorHasTheRequestedRms) {
  Rig rig(4, kStandardGravity);
  rig.set_tremor_mps2(0.2);
  double sq = 0.0;
  int n = 0;
  for (double t = 0.0; t < 60.0; t += 0.003, ++n) {
    const Eigen::Vector3d d = rig.kinematics(t).specific_force_mps2 - Eigen::Vector3d(0, 0, kStandardGravity);
    sq += d.squaredNorm() / 3.0;
  }
  EXPECT_NEAR(std::sqrt(sq / n), 0.2, 0.03);
}

TEST(RigRequests, HandlesEveryCommandAndRejectsGarbage) {
  Rig rig(5, kStandardGravity);
  auto st = handle_rig_request(rig, 0.0, R"({"cmd":"status"})");
  EXPECT_TRUE(st["ok"].get<bool>());
  EXPECT_TRUE(st["settled"].get<bool>());
  auto mv = handle_rig_request(rig, 0.0, R"({"cmd":"move","pose":"-z","duration_s":2,"tremor_mps2":0.1})");
  EXPECT_TRUE(mv["ok"].get<bool>());
  EXPECT_FALSE(handle_rig_request(rig, 1.0, R"({"cmd":"status"})")["settled"].get<bool>());
  EXPECT_TRUE(handle_rig_request(rig, 2.5, R"({"cmd":"status"})")["settled"].get<bool>());
  auto g = handle_rig_request(rig, 3.0, R"({"cmd":"move","gravity":[0,2,0]})");
  EXPECT_TRUE(g["ok"].get<bool>());
  EXPECT_NEAR(g["gravity"][1].get<double>(), 1.0, 1e-12);
  auto set = handle_rig_request(rig, 3.0, R"({"cmd":"set","tilt_error_deg":1.5,"tremor_mps2":0.05})");
  EXPECT_TRUE(set["ok"].get<bool>());
  EXPECT_DOUBLE_EQ(set["tilt_error_deg"].get<double>(), 1.5);
  for (const char* bad : {"", "nonsense", "[1,2]", R"({"cmd":3})", R"({"cmd":"jump"})", R"({"cmd":"move"})",
                          R"({"cmd":"move","pose":"+q"})", R"({"cmd":"move","gravity":[0,0]})",
                          R"({"cmd":"move","gravity":[0,0,0]})", R"({"cmd":"move","pose":"+z","duration_s":"x"})",
                          R"({"cmd":"set","tilt_error_deg":-1})", "{\"cmd\":\"status\"", "\xff\xfe"}) {
    const auto r = handle_rig_request(rig, 4.0, bad);
    EXPECT_FALSE(r["ok"].get<bool>()) << bad;
    EXPECT_TRUE(r["error"].is_string());
  }
}

TEST(Faults, RatesAndCountersMatch) {
  std::vector<std::uint8_t> frame(100, 0x11);
  frame.back() = 0;
  FaultInjector drop({0.0, 0.0, 1.0}, 1);
  std::vector<std::uint8_t> out;
  drop.apply(frame, out);
  EXPECT_TRUE(out.empty());
  EXPECT_EQ(drop.counters().dropped_frames, 1U);

  FaultInjector corrupt({0.01, 0.0, 0.0}, 2);
  out.clear();
  for (int i = 0; i < 1000; ++i) corrupt.apply(frame, out);
  std::uint64_t changed = 0;
  for (std::size_t i = 0; i < out.size(); ++i) changed += out[i] != frame[i % frame.size()] ? 1 : 0;
  EXPECT_EQ(changed, corrupt.counters().corrupted_bytes);
  EXPECT_NEAR(static_cast<double>(changed), 1000.0, 150.0);

  FaultInjector garbage({0.0, 0.5, 0.0}, 3);
  out.clear();
  for (int i = 0; i < 1000; ++i) garbage.apply(frame, out);
  EXPECT_NEAR(static_cast<double>(garbage.counters().garbage_bursts), 500.0, 80.0);
  EXPECT_EQ(out.size(), 1000 * frame.size() + garbage.counters().garbage_bytes);

  FaultInjector none({}, 4);
  EXPECT_FALSE(none.active());
  out.clear();
  none.apply(frame, out);
  EXPECT_EQ(out, frame);
}

TEST(TrafficLog, RecordThenReadRoundTrips) {
  const std::filesystem::path p = std::filesystem::temp_directory_path() / ("calib_log_" + std::to_string(::getpid()));
  {
    auto rec = TrafficRecorder::open(p, "MOCK-IMU1 serial=S1", "mock-1.0.0", "unit test");
    ASSERT_TRUE(rec);
    const std::uint8_t a[] = {0x01, 0x02, 0x00};
    const std::uint8_t b[] = {0xFF};
    (*rec)->add(5, Direction::kHostToDevice, a, sizeof a);
    (*rec)->add(1200, Direction::kDeviceToHost, b, sizeof b);
  }
  auto log = read_traffic_log(p);
  ASSERT_TRUE(log) << log.error().message;
  EXPECT_EQ(log->device, "MOCK-IMU1 serial=S1");
  EXPECT_EQ(log->firmware, "mock-1.0.0");
  EXPECT_EQ(log->scenario, "unit test");
  ASSERT_EQ(log->chunks.size(), 2U);
  EXPECT_EQ(log->chunks[0].t_us, 5U);
  EXPECT_EQ(log->chunks[0].dir, Direction::kHostToDevice);
  EXPECT_EQ(log->chunks[0].bytes, (std::vector<std::uint8_t>{1, 2, 0}));
  EXPECT_EQ(log->chunks[1].bytes, (std::vector<std::uint8_t>{0xFF}));
  for (const char* bad : {"5 h2d 0g", "5 up 00", "x d2h 00", "5 d2h 000", "9 d2h 00\n3 d2h 00"}) {
    std::ofstream(p) << "# calibd-traffic v1\n" << bad << "\n";
    EXPECT_FALSE(read_traffic_log(p)) << bad;
  }
  std::ofstream(p) << "1 d2h 00\n";
  EXPECT_FALSE(read_traffic_log(p)) << "header required";
  std::filesystem::remove(p);
}

TEST(NorFlashSim, ProgramOnlyClearsBitsEraseSetsTheSector) {
  NorFlash f(2 * NorFlash::kSectorSize, 4);
  const std::uint8_t a[4] = {0xF0, 0x0F, 0xAA, 0x55};
  const std::uint8_t b[4] = {0x0F, 0xFF, 0xFF, 0x00};
  EXPECT_EQ(f.program(8, a, 4), 0);
  EXPECT_EQ(f.program(8, b, 4), 0);
  std::uint8_t got[4];
  ASSERT_EQ(f.read(8, got, 4), 0);
  EXPECT_EQ(got[0], 0x00);
  EXPECT_EQ(got[1], 0x0F);
  EXPECT_EQ(got[2], 0xAA);
  EXPECT_EQ(got[3], 0x00);
  EXPECT_NE(f.program(6, a, 4), 0) << "unaligned";
  EXPECT_NE(f.program(8, a, 2), 0) << "not a whole unit";
  EXPECT_EQ(f.erase_sector(100), 0);
  ASSERT_EQ(f.read(8, got, 4), 0);
  EXPECT_EQ(got[0], 0xFF);
  EXPECT_EQ(f.ops(), 5U);
}

TEST(NorFlashSim, TornOperationsApplyOneOrAllButOneBit) {
  const std::uint8_t zeros[16] = {};
  for (TornMode mode : {TornMode::kNone, TornMode::kOneBit, TornMode::kAllButOneBit}) {
    NorFlash f(NorFlash::kSectorSize, 16);
    bool cut = false;
    f.arm_power_cut(1, mode, [&] { cut = true; });
    EXPECT_NE(f.program(0, zeros, 16), 0);
    EXPECT_TRUE(cut);
    EXPECT_TRUE(f.power_lost());
    int cleared = 0;
    for (std::size_t i = 0; i < 16; ++i) cleared += 8 - __builtin_popcount(f.image()[i]);
    EXPECT_EQ(cleared, mode == TornMode::kNone ? 0 : mode == TornMode::kOneBit ? 1 : 127);
    EXPECT_NE(f.erase_sector(0), 0) << "nothing works after the power is gone";
  }
  NorFlash g(NorFlash::kSectorSize, 16);
  g.program(0, zeros, 16);
  g.arm_power_cut(2, TornMode::kAllButOneBit, [] {});
  g.erase_sector(0);
  int zero_bits = 0;
  for (std::size_t i = 0; i < 16; ++i) zero_bits += 8 - __builtin_popcount(g.image()[i]);
  EXPECT_EQ(zero_bits, 1) << "torn erase leaves one bit programmed";
}

TEST(NorFlashSim, FileBackingPersistsAndStartsErased) {
  const std::filesystem::path p =
      std::filesystem::temp_directory_path() / ("calib_flash_" + std::to_string(::getpid()));
  std::filesystem::remove(p);
  {
    auto f = NorFlash::open_file(p, 2 * NorFlash::kSectorSize, 4);
    ASSERT_TRUE(f);
    EXPECT_EQ((*f)->image()[100], 0xFF);
    const std::uint8_t d[4] = {1, 2, 3, 4};
    EXPECT_EQ((*f)->program(100, d, 4), 0);
  }
  EXPECT_EQ(std::filesystem::file_size(p), 2 * NorFlash::kSectorSize);
  {
    auto f = NorFlash::open_file(p, 2 * NorFlash::kSectorSize, 4);
    ASSERT_TRUE(f);
    EXPECT_EQ((*f)->image()[101], 2);
  }
  EXPECT_FALSE(NorFlash::open_file(p, 3 * NorFlash::kSectorSize, 4)) << "size mismatch is an error";
  std::filesystem::remove(p);
}

}  // namespace
}  // namespace calib::mock
