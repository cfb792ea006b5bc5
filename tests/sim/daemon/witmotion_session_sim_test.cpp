// SPDX-License-Identifier: MIT
// WitMotion write-back through the real binaries (mock_device --family witmotion, calibd,
// calibctl): a 12-pose rig session with --write on a device that already holds offsets
// left by an earlier calibration, with the register unit NOT given (the driver measures it
// on the device). The write passes, the registers are the fit's bias in the model's unit
// (the simulator's truth) within one register step, the fit is within 4σ of the truth, and a
// lost register write (no ACK) is caught by the read back and re-sent. Faults: a Z register
// whose unit differs from X's — a little (the write passes the driver's effect check, the
// verification pose fails, calibd reverts) or a lot (the driver's effect check fails) —
// leave the registers at the old offsets, never at 0; so does a device that resets in the
// middle of the session's register writes.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>

#include "sim_harness.hpp"

using namespace calib::simtest;

namespace {

constexpr double kUnit = 2.048;  // the simulator's counts per offset-register LSB
using Offsets = std::array<int, 3>;
const Offsets kOldOffsets{300, -250, 400};

struct WitSession {
  json device;  // calibctl calibrate --json, devices[0]
  json info;    // calibctl device-info --json afterwards
  json truth;
  json flash;  // the simulator's persisted registers
  json stats;  // mock_device --stats-out
  std::string log;
};

std::string offsets_arg(const Offsets& o) {
  return std::to_string(o[0]) + "," + std::to_string(o[1]) + "," + std::to_string(o[2]);
}

std::int16_t flash_register(const json& flash, const char* key) {
  const json& regs = flash["registers"];
  return regs.contains(key) ? static_cast<std::int16_t>(regs[key].get<std::uint16_t>()) : std::int16_t{0};
}

// One session with --write against a simulator with `extra` options; empty device on failure.
WitSession run_witmotion_session(const TempDir& dir, std::vector<std::string> extra, const std::string& seed = "11",
                                 const Offsets& old = kOldOffsets) {
  WitSession s;
  std::vector<std::string> args{Binaries{}.mock,
                                "--family",
                                "witmotion",
                                "--pty",
                                dir / "imu",
                                "--rig",
                                dir / "rig.sock",
                                "--seed",
                                seed,
                                "--flash",
                                dir / "flash.json",
                                "--truth-out",
                                dir / "truth.json",
                                "--stats-out",
                                dir / "stats.json",
                                "--witmotion-offsets",
                                offsets_arg(old)};
  args.insert(args.end(), extra.begin(), extra.end());
  Process mock(args, dir / "mock.log");
  if (!wait_for([&] { return mock.output().find("ready") != std::string::npos; }, 10.0)) {
    ADD_FAILURE() << mock.output();
    return s;
  }
  auto calibd = start_calibd(dir, {dir / "imu" + "?family=witmotion&serial=WT-SESSION-1"});
  auto serials = wait_devices(dir, 1, 20.0);
  if (serials.size() != 1U) {
    ADD_FAILURE() << calibd->output();
    return s;
  }
  const CalibrateRun run = run_rig_calibration(dir, serials[0], {"--write", "--yes"});
  if (run.result.contains("devices") && !run.result["devices"].empty()) s.device = run.result["devices"][0];
  auto [irc, iout] =
      run_calibctl(dir, {"device-info", "--socket", dir / "calibd.sock", serials[0], "--json"}, 20, "info.out");
  s.info = json::parse(iout, nullptr, false);
  s.truth = json::parse(read_file(dir.path / "truth.json"), nullptr, false);
  s.flash = json::parse(read_file(dir.path / "flash.json"), nullptr, false);
  wait_for([&] { return std::filesystem::exists(dir.path / "stats.json"); }, 3.0);
  std::this_thread::sleep_for(std::chrono::milliseconds(1200));  // the next periodic stats write
  s.stats = json::parse(read_file(dir.path / "stats.json"), nullptr, false);
  s.log = "rc " + std::to_string(run.rc) + "\n" + run.out + "\n" + calibd->output();
  return s;
}

void expect_old_offsets(const WitSession& s, const Offsets& old = kOldOffsets) {
  for (std::size_t i = 0; i < 3; ++i) {
    const char* keys[3] = {"05", "06", "07"};
    EXPECT_EQ(flash_register(s.flash, keys[i]), old[i]) << i << " " << s.flash.dump();
    // device-info reads the registers: the old offsets in the measured unit.
    EXPECT_NEAR(s.info["calibration"]["bias"][i].get<double>(), old[i] * kUnit, 0.01 * std::abs(old[i]))
        << i << " " << s.info.dump();
  }
}

TEST(WitMotionSessionSim, WriteMeasuresTheUnitOnADeviceHoldingOffsetsAndSurvivesALostWrite) {
  if (::geteuid() != 0) GTEST_SKIP() << "write: true needs admin rights (root)";
  TempDir dir;
  // Offset-register writes: 9 while the unit is measured at open (3 × the three registers),
  // then the session's; the second of those (AY) is lost.
  const WitSession s = run_witmotion_session(dir, {"--witmotion-lose-offset-write", "11"});
  ASSERT_TRUE(s.device.is_object()) << s.log;
  EXPECT_TRUE(s.device["written"].get<bool>()) << s.device.dump() << s.log;
  EXPECT_TRUE(s.device["verified"].get<bool>()) << s.device.dump() << s.log;
  EXPECT_EQ(s.stats["devices"][0]["family"]["offset_writes_lost"], 1) << s.stats.dump();
  const json& res = s.device["result"];
  ASSERT_TRUE(res.is_object()) << s.device.dump();
  const char* keys[3] = {"05", "06", "07"};
  double worst_reg = 0.0;
  for (std::size_t i = 0; i < 3; ++i) {
    // The fit is in raw counts (the samples were de-calibrated with the measured unit).
    const double est = res["bias"][i].get<double>();
    const double tru = s.truth["bias"][i].get<double>();
    EXPECT_LE(std::abs(est - tru), 4 * res["bias_std"][i].get<double>()) << i << " est " << est << " truth " << tru;
    for (std::size_t j = 0; j < 3; ++j) {
      const double k = res["matrix"][i][j].get<double>();
      const double kt = s.truth["matrix"][i][j].get<double>();
      EXPECT_LE(std::abs(k - kt), 4 * res["matrix_std"][i][j].get<double>() + 1e-12) << i << j;
    }
    // The register is the fit's bias in the model's unit, within one register step.
    const std::int16_t reg = flash_register(s.flash, keys[i]);
    EXPECT_NE(reg, kOldOffsets[i]) << i;
    worst_reg = std::max(worst_reg, std::abs(reg - est / kUnit));
    EXPECT_LE(std::abs(reg - est / kUnit), 1.0) << i << " register " << reg << " fit " << est / kUnit;
  }
  const json& host = s.info["host_calibration"];
  ASSERT_TRUE(host.is_object()) << s.info.dump();
  for (std::size_t i = 0; i < 3; ++i) EXPECT_EQ(s.info["calibration"]["bias"][i], host["on_device"]["bias"][i]) << i;
  std::printf(
      "[ figures  ] witmotion session without the unit: registers within %.2f LSB of the fit, "
      "verification |‖a‖ − g| = %.5f m/s² (tolerance %.5f)\n",
      worst_reg, std::abs(s.device.value("verify_error_mps2", json(0.0)).get<double>()),
      s.device.value("verify_tolerance_mps2", json(0.0)).get<double>());
}

// Z's register unit 12 % above X's: the driver's effect check (20 %) lets the write through,
// the fit's Z offset is then off by ~0.12·Δregister, the verification pose fails and calibd
// reverts: the registers hold the old offsets again.
TEST(WitMotionSessionSim, FailedVerificationRestoresTheOldOffsets) {
  if (::geteuid() != 0) GTEST_SKIP() << "write: true needs admin rights (root)";
  TempDir dir;
  const WitSession s = run_witmotion_session(dir, {"--witmotion-z-offset-lsb-counts", "2.3"});
  ASSERT_TRUE(s.device.is_object()) << s.log;
  EXPECT_TRUE(s.device["written"].get<bool>()) << s.device.dump() << s.log;
  EXPECT_FALSE(s.device["verified"].get<bool>()) << s.device.dump() << s.log;
  EXPECT_NE(s.device.value("error", std::string()).find("verif"), std::string::npos) << s.device.dump();
  expect_old_offsets(s);
}

// Z's unit twice X's: the driver sees the output move by twice what the registers should
// do, puts the old registers back and fails the write. (Z starts at 0, so the samples are
// raw counts on Z whatever its unit; seed 2 has a Z bias of −157 counts, a large move.)
TEST(WitMotionSessionSim, WrongEffectOfTheRegistersRestoresTheOldOffsets) {
  if (::geteuid() != 0) GTEST_SKIP() << "write: true needs admin rights (root)";
  TempDir dir;
  const Offsets old{300, -250, 0};
  const WitSession s = run_witmotion_session(dir, {"--witmotion-z-offset-lsb-counts", "4.096"}, "2", old);
  ASSERT_TRUE(s.device.is_object()) << s.log;
  EXPECT_FALSE(s.device["written"].get<bool>()) << s.device.dump() << s.log;
  EXPECT_NE(s.device.value("error", std::string()).find("axis 2"), std::string::npos) << s.device.dump();
  expect_old_offsets(s, old);
}

// The device resets behind its USB-UART bridge at the session's second register write (AY):
// the port stays, the device is deaf for 1.5 s and forgets the unsaved AX write. The read
// back cannot confirm the write; the driver keeps putting the old registers back until the
// device answers again (up to a restart's 5 s), and the session ends without a write.
TEST(WitMotionSessionSim, ResetDuringTheRegisterWritesEndsWithTheOldOffsets) {
  if (::geteuid() != 0) GTEST_SKIP() << "write: true needs admin rights (root)";
  TempDir dir;
  // Unlocked writes before the session's: the rate (RRATE, save, restart) and the unit's
  // measurement at open (3 × the three offset registers); then AX (13) and AY (14).
  const WitSession s = run_witmotion_session(dir, {"--reset-at-write", "14"});
  ASSERT_TRUE(s.device.is_object()) << s.log;
  EXPECT_EQ(s.stats["devices"][0]["resets"], 2) << s.stats.dump();  // the restart after the rate write, the fault
  EXPECT_FALSE(s.device["verified"].get<bool>()) << s.device.dump() << s.log;
  const std::string error = s.device.value("error", std::string());
  EXPECT_NE(error.find("the previous registers 300 -250 400 are back"), std::string::npos) << error;
  expect_old_offsets(s);
  std::printf("[ figures  ] witmotion reset during the register writes: %s\n", error.c_str());
}

}  // namespace
