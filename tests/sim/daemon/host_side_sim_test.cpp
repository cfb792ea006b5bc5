// SPDX-License-Identifier: MIT
// The host-side remainder through the real binaries: a full 12-pose rig session with --write
// against the MAVLink simulators (mock_device --family mavlink-ardupilot / mavlink-px4). The board can
// hold offsets and per-axis scales only, so the session also fits m6 for it: afterwards the
// board holds that fit, the session's m9 fit is stored host-side and shown by `calibctl
// device-info` (also after a daemon restart) with what the host part is worth (board_fit),
// board part ∘ host part is within 4σ of the simulator's truth, and the verification pose
// passed on the board's output corrected by calibd's host part. Both stacks: ArduPilot and PX4 (whose write ends with
// MAV_CMD_PREFLIGHT_STORAGE).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>

#include "sim_harness.hpp"

using namespace calib::simtest;

namespace {

// The board's part (m6, as read back: K_d diagonal, b_d) composed with the host-side remainder
// (a = K_h·(y − b_h)) is the recovered model K = K_h·K_d, b = b_d + K_d⁻¹·b_h in the driver's
// counts (counts_per_g 1e6); the truth is in the simulator's counts (counts_per_raw_unit per
// m/s²). Every lower-triangle entry of K and every b within 4σ of the session fit's 1σ.
void expect_board_and_host_match_truth(const json& host, const json& result, const json& truth) {
  constexpr double kDriverCountsPerG = 1e6;
  const double per_sim_count = kDriverCountsPerG / (truth["family"]["counts_per_raw_unit"].get<double>() * 9.80665);
  const json& kd = host["on_device"]["matrix"];
  const json& bd = host["on_device"]["bias"];
  const json& kh = host["remainder"]["matrix"];
  const json& bh = host["remainder"]["bias"];
  for (std::size_t i = 0; i < 3; ++i) {
    for (std::size_t j = 0; j <= i; ++j) {
      const double k = kh[i][j].get<double>() * kd[j][j].get<double>();
      const double tru = truth["matrix"][i][j].get<double>() / per_sim_count;
      const double sd = result["matrix_std"][i][j].get<double>();
      EXPECT_LE(std::abs(k - tru), 4 * sd) << "K" << i << j << " recovered " << k << " truth " << tru;
    }
    const double b = bd[i].get<double>() + bh[i].get<double>() / kd[i][i].get<double>();
    const double tru = truth["bias"][i].get<double>() * per_sim_count;
    const double sd = result["bias_std"][i].get<double>();
    EXPECT_LE(std::abs(b - tru), 4 * sd) << "b" << i << " recovered " << b << " truth " << tru;
  }
}

}  // namespace

class HostSideSim : public ::testing::TestWithParam<const char*> {};

TEST_P(HostSideSim, MavlinkSessionWriteKeepsTheRemainderHostSideAcrossARestart) {
  if (::geteuid() != 0) GTEST_SKIP() << "write: true needs admin rights (root)";
  TempDir dir;
  Process mock({Binaries{}.mock, "--family", GetParam(), "--pty", dir / "imu", "--rig", dir / "rig.sock", "--seed", "7",
                "--truth-out", dir / "truth.json"},
               dir / "mock.log");
  ASSERT_TRUE(wait_for([&] { return mock.output().find("ready") != std::string::npos; }, 10.0)) << mock.output();
  auto calibd = start_calibd(dir, {dir / "imu" + "?family=mavlink"});
  auto serials = wait_devices(dir, 1);
  ASSERT_EQ(serials.size(), 1U) << calibd->output();
  EXPECT_TRUE(device_info_json(dir, serials[0], "before")["host_calibration"].is_null());
  // `calibctl devices` says what goes on the board and what stays host-side.
  auto [drc, devices] = run_calibctl(dir, {"devices", "--socket", dir / "calibd.sock"}, 20, "devices.out");
  EXPECT_EQ(drc, 0) << devices;
  EXPECT_NE(devices.find("stores on the device: offsets, per-axis scales; host-side: misalignment"), std::string::npos)
      << devices;

  const CalibrateRun run = run_rig_calibration(dir, serials[0], {"--write", "--yes"});
  ASSERT_EQ(run.rc, 0) << run.out << "\n" << calibd->output();
  const json& r = run.result;
  ASSERT_TRUE(r.contains("devices")) << run.out;
  const json& d = r["devices"][0];
  EXPECT_TRUE(d["written"].get<bool>()) << d.dump();
  EXPECT_TRUE(d["verified"].get<bool>()) << d.dump();
  const std::string session = r.value("session", std::string());
  ASSERT_FALSE(session.empty()) << run.out;

  const json info = device_info_json(dir, serials[0], "after");
  const json& host = info["host_calibration"];
  ASSERT_TRUE(host.is_object()) << info.dump();
  EXPECT_NE(host["host_side"].get<std::string>().find("misalignment"), std::string::npos);
  EXPECT_EQ(host["session"], session);
  EXPECT_GT(host["since_unix_s"].get<std::uint64_t>(), 1'600'000'000U);
  ASSERT_TRUE(host["on_device"].is_object());
  EXPECT_EQ(host["on_device"]["model"], "m6");
  // On the board: its own m6 fit (not the m9 fit's diagonal), as read back; the report says
  // what the host-side part is worth: the truth has misalignment, so the board alone is worse.
  const json& board = info["calibration"];
  ASSERT_TRUE(board.is_object()) << info.dump();
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(board["matrix"][i][i], host["on_device"]["matrix"][i][i]) << i;
    EXPECT_EQ(board["bias"][i], host["on_device"]["bias"][i]) << i;
  }
  ASSERT_TRUE(d.contains("board_fit")) << d.dump();
  EXPECT_EQ(host["board_fit"], d["board_fit"]);
  const json& worth = d["board_fit"];
  EXPECT_EQ(worth["model"], "m6");
  const double alone = worth["board_only_predicted_error_mg"].get<double>();
  const double with_host = worth["with_host_predicted_error_mg"].get<double>();
  EXPECT_DOUBLE_EQ(with_host, d["result"]["predicted_error_mg"].get<double>());
  EXPECT_GT(alone, with_host) << worth.dump();
  EXPECT_GT(worth["board_only_rms_residual_mps2"].get<double>(), worth["with_host_rms_residual_mps2"].get<double>());
  // Board + host-side = the recovered model, within 4σ of the simulator's truth.
  expect_board_and_host_match_truth(host, d["result"], json::parse(read_file(dir / "truth.json")));
  // Host-side: the misalignment the board cannot hold (the simulator's truth has some).
  const json& rem = host["remainder"]["matrix"];
  const double off = std::abs(rem[1][0].get<double>()) + std::abs(rem[2][0].get<double>()) +
                     std::abs(rem[2][1].get<double>()) + std::abs(rem[0][1].get<double>());
  EXPECT_GT(off, 1e-5) << rem.dump();
  // The board's m6 scale is not the m9 diagonal (it absorbs the misalignment's share of the
  // axis length): K_h's diagonal is near 1, but not 1 as with the diagonal on the board.
  EXPECT_NEAR(rem[0][0].get<double>(), 1.0, 1e-2) << rem.dump();
  EXPECT_GT(std::abs(rem[0][0].get<double>() - 1.0), 1e-6) << rem.dump();
  std::printf(
      "[ figures  ] %s: verification |‖a‖ − g| = %.5f m/s² (tolerance %.5f); host-side off-diagonal sum %.3g; "
      "predicted error %.3f mg board alone, %.3f mg with the host part\n",
      GetParam(), std::abs(d.value("verify_error_mps2", json(0.0)).get<double>()),
      d.value("verify_tolerance_mps2", json(0.0)).get<double>(), off, alone, with_host);

  // A restart keeps it: the store holds the remainder per serial.
  calibd.reset();
  calibd = start_calibd(dir, {dir / "imu" + "?family=mavlink"}, "calibd2.log");
  ASSERT_EQ(wait_devices(dir, 1).size(), 1U) << calibd->output();
  const json again = device_info_json(dir, serials[0], "restart");
  EXPECT_EQ(again["host_calibration"], host) << again.dump();

  auto [trc, text] = run_calibctl(dir, {"device-info", "--socket", dir / "calibd.sock", serials[0]}, 20, "info.txt");
  EXPECT_EQ(trc, 0) << text;
  EXPECT_NE(text.find("host-side since"), std::string::npos) << text;
  EXPECT_NE(text.find("K_host"), std::string::npos) << text;
  EXPECT_NE(text.find("board fit m6: predicted error"), std::string::npos) << text;
}

// WitMotion: only the offsets go on the device (int16 registers; the write runs while the
// session streams); K and the rest stay host-side. The register unit is given
// (offset_lsb_counts, the simulator's 2.048): the simulator starts with offsets left by an
// earlier calibration, and without the unit the session's samples would be the device's
// offset output, a different domain than the raw counts after the write (docs/devices/witmotion.md).
TEST(HostSideOffsetsOnlySim, WitMotionSessionWriteKeepsKHostSide) {
  if (::geteuid() != 0) GTEST_SKIP() << "write: true needs admin rights (root)";
  TempDir dir;
  Process mock({Binaries{}.mock, "--family", "witmotion", "--pty", dir / "imu", "--rig", dir / "rig.sock", "--seed",
                "7", "--flash", dir / "flash.json"},
               dir / "mock.log");
  ASSERT_TRUE(wait_for([&] { return mock.output().find("ready") != std::string::npos; }, 10.0)) << mock.output();
  auto calibd = start_calibd(dir, {dir / "imu" + "?family=witmotion&serial=WT-HOST-1&offset_lsb_counts=2.048"});
  auto serials = wait_devices(dir, 1);
  ASSERT_EQ(serials.size(), 1U) << calibd->output();
  const CalibrateRun run = run_rig_calibration(dir, serials[0], {"--write", "--yes"});
  ASSERT_EQ(run.rc, 0) << run.out << "\n" << calibd->output();
  ASSERT_TRUE(run.result.contains("devices")) << run.out;
  const json& d = run.result["devices"][0];
  EXPECT_TRUE(d["written"].get<bool>()) << d.dump();
  EXPECT_TRUE(d["verified"].get<bool>()) << d.dump();
  const json info = device_info_json(dir, serials[0], "after");
  const json& host = info["host_calibration"];
  ASSERT_TRUE(host.is_object()) << info.dump();
  EXPECT_NE(host["host_side"].get<std::string>().find("offset registers only"), std::string::npos);
  ASSERT_TRUE(host["on_device"].is_object());
  const json& fit = host["fit"];
  const json& regs = info["calibration"];
  ASSERT_TRUE(regs.is_object()) << info.dump();
  // On the device: the fit's offsets, rounded to whole registers (a few counts per LSB).
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_NEAR(regs["bias"][i].get<double>(), fit["bias"][i].get<double>(), 5.0) << i;
    EXPECT_EQ(regs["bias"][i], host["on_device"]["bias"][i]) << i;
  }
  // Host-side: the scale the device cannot hold (nominal K on the device) and the rounding.
  const json& rem = host["remainder"];
  EXPECT_GT(std::abs(rem["matrix"][0][0].get<double>() - 1.0), 1e-4) << rem.dump();
  std::printf("[ figures  ] witmotion: verification |‖a‖ − g| = %.5f m/s² (tolerance %.5f); host-side b %s m/s²\n",
              std::abs(d.value("verify_error_mps2", json(0.0)).get<double>()),
              d.value("verify_tolerance_mps2", json(0.0)).get<double>(), rem["bias"].dump().c_str());
}

// A device calibd writes nothing to (x-IMU3 today, text-stream always): the accepted fit of a
// session without --write becomes its host-side calibration, shown by device-info.
TEST(HostSideStoresNothingSim, XImu3SessionKeepsTheWholeFitHostSide) {
  TempDir dir;
  Process mock({Binaries{}.mock, "--family", "x-imu3", "--pty", dir / "imu", "--rig", dir / "rig.sock", "--seed", "7"},
               dir / "mock.log");
  ASSERT_TRUE(wait_for([&] { return mock.output().find("ready") != std::string::npos; }, 10.0)) << mock.output();
  auto calibd = start_calibd(dir, {dir / "imu" + "?family=x-imu3"});
  auto serials = wait_devices(dir, 1);
  ASSERT_EQ(serials.size(), 1U) << calibd->output();
  const CalibrateRun run = run_rig_calibration(dir, serials[0]);
  ASSERT_EQ(run.rc, 0) << run.out << "\n" << calibd->output();
  const json& r = run.result;
  ASSERT_TRUE(r.contains("devices")) << run.out;
  const json& res = r["devices"][0]["result"];
  const json host = device_info_json(dir, serials[0], "after")["host_calibration"];
  ASSERT_TRUE(host.is_object()) << run.out;
  EXPECT_TRUE(host["on_device"].is_null());
  EXPECT_EQ(host["session"], r["session"]);
  EXPECT_NE(host["host_side"].get<std::string>().find("everything"), std::string::npos);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_DOUBLE_EQ(host["fit"]["bias"][i].get<double>(), res["bias"][i].get<double>()) << i;
    EXPECT_DOUBLE_EQ(host["remainder"]["bias"][i].get<double>(), res["bias"][i].get<double>()) << i;
  }
}

INSTANTIATE_TEST_SUITE_P(Boards, HostSideSim, ::testing::Values("mavlink-ardupilot", "mavlink-px4"),
                         [](const ::testing::TestParamInfo<const char*>& info) {
                           return std::string(info.param) == "mavlink-px4" ? std::string("Px4")
                                                                           : std::string("ArduPilot");
                         });
