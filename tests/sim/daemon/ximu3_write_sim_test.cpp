// SPDX-License-Identifier: MIT
// x-IMU3 write-back through the real binaries (mock_device --family x-imu3, calibd,
// calibctl). With the factory=1 opt-in, a full 12-pose rig session with --write puts the
// fit's M, s and b on the simulated device (its settings file afterwards holds them, as
// float), keeps the float rounding host-side (remainder ≈ identity, stored and shown by
// device-info), passes the verification pose on the device's own output, and recovers the
// simulator's truth within 4σ. Without the opt-in --write is refused and nothing changes.
// The previous settings are archived in the store (calibration_archive) before the write.
// A lost save echo and a disconnect during the write each end with the previous settings
// on the device, a clear error and the attempt in the audit trail.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <fstream>

#include "sim_harness.hpp"
#include "sim_store.hpp"

using namespace calib::simtest;

namespace {

constexpr double kG = 9.80665;
constexpr double kCountsPerG = 1e6;  // the driver's fixed point (counts_per_g default)

std::unique_ptr<Process> start_ximu3(const TempDir& dir, std::vector<std::string> extra, const std::string& log) {
  std::vector<std::string> args = {
      Binaries{}.mock,   "--family", "x-imu3", "--pty",   dir / "imu",        "--rig",
      dir / "rig.sock",  "--seed",   "7",      "--flash", dir / "flash.json", "--truth-out",
      dir / "truth.json"};
  args.insert(args.end(), extra.begin(), extra.end());
  auto p = std::make_unique<Process>(args, dir / log);
  wait_for([&] { return p->output().find("ready") != std::string::npos; }, 10.0);
  return p;
}

json settings_file(const TempDir& dir) {
  return json::parse(read_file(dir.path / "flash.json"), nullptr, false);
}

// The fitted m9 parameters within 4σ of the simulator's truth, converted from its counts
// (counts_per_raw_unit per g) to the driver's (1e6 per g).
void expect_truth_within_4_sigma(const json& result, const json& truth) {
  const double ratio = truth["family"]["counts_per_raw_unit"].get<double>() / kCountsPerG;
  for (std::size_t i = 0; i < 3; ++i) {
    for (std::size_t j = 0; j <= i; ++j) {
      const double est = result["matrix"][i][j].get<double>();
      const double tru = truth["matrix"][i][j].get<double>() * ratio;
      EXPECT_LE(std::abs(est - tru), 4 * result["matrix_std"][i][j].get<double>()) << "K" << i << j;
    }
    const double est = result["bias"][i].get<double>();
    const double tru = truth["bias"][i].get<double>() / ratio;
    EXPECT_LE(std::abs(est - tru), 4 * result["bias_std"][i].get<double>()) << "b" << i;
  }
}

// The device's current calibration moved a little (1 % scale on x, 0.01 g offsets), in the
// calibctl solve shape, for a direct write.
json moved_solve(const json& cal) {
  json m = cal["matrix"];
  m[0][0] = m[0][0].get<double>() * 1.01;
  json b = cal["bias"];
  for (std::size_t i = 0; i < 3; ++i) b[i] = b[i].get<double>() + 1e4;
  return {{"model", "m9"},    {"method", "autocal"},         {"matrix", m}, {"bias", b}, {"g_mps2", kG},
          {"accepted", true}, {"rms_norm_error_after", 5e-4}};
}

// The calibration_archive rows of the serial: the active calibration before each write.
std::vector<json> archived(const TempDir& dir, const std::string& serial) {
  std::vector<json> out;
  for (const auto& row : query_rows(dir / "calibd.db",
                                    "SELECT record FROM calibration_archive WHERE serial='" + serial + "' ORDER BY id"))
    out.push_back(json::parse(row, nullptr, false));
  return out;
}

std::vector<std::string> ximu3_audit(const TempDir& dir) {
  return query_rows(dir / "calibd.db", "SELECT old_generation, new_generation, error FROM flash_writes ORDER BY id");
}

TEST(XImu3WriteSim, FactoryOptInSessionWritesTheFitAndKeepsTheRoundingHostSide) {
  if (::geteuid() != 0) GTEST_SKIP() << "write: true needs admin rights (root)";
  TempDir dir;
  auto mock = start_ximu3(dir, {}, "mock.log");
  auto calibd = start_calibd(dir, {dir / "imu" + "?family=x-imu3&factory=1"});
  auto serials = wait_devices(dir, 1);
  ASSERT_EQ(serials.size(), 1U) << calibd->output();
  auto [drc, devices] = run_calibctl(dir, {"devices", "--socket", dir / "calibd.sock"}, 20, "devices.out");
  EXPECT_EQ(drc, 0) << devices;
  EXPECT_NE(devices.find("stores on the device: offsets, full matrix; host-side: quadratic and temperature terms, and "
                         "the float rounding of M, s and b"),
            std::string::npos)
      << devices;
  const json cal_before = device_info_json(dir, serials[0], "before")["calibration"];
  ASSERT_TRUE(cal_before.is_object());

  auto [rc, out] = run_calibctl(
      dir,
      {"calibrate", "--socket", dir / "calibd.sock", serials[0], "--plan", "12", "--model", "m9", "--method", "autocal",
       "--collect-s", "0.5", "--rig", "unix:" + (dir / "rig.sock"), "--write", "--yes", "--json"},
      180, "calibrate.out");
  ASSERT_EQ(rc, 0) << out << "\n" << calibd->output();
  const json r = json::parse(out.substr(out.find('{')), nullptr, false);
  ASSERT_TRUE(r.is_object()) << out;
  const json& d = r["devices"][0];
  EXPECT_TRUE(d["written"].get<bool>()) << d.dump();
  EXPECT_TRUE(d["verified"].get<bool>()) << d.dump();
  EXPECT_TRUE(d["error"].is_null()) << d.dump();
  const json& res = d["result"];
  // The previous (factory) settings were archived in the store before the write.
  const auto archive = archived(dir, serials[0]);
  ASSERT_EQ(archive.size(), 1U);
  EXPECT_EQ(archive[0]["calibration"], cal_before) << archive[0].dump();
  expect_truth_within_4_sigma(res, json::parse(read_file(dir.path / "truth.json")));

  // On the device (its saved settings): M = K_g·diag(s)⁻¹, s = diag(K_g), b in g, as float.
  const json saved = settings_file(dir);
  ASSERT_TRUE(saved.is_object());
  for (std::size_t c = 0; c < 3; ++c) {
    const double s = res["matrix"][c][c].get<double>() * kCountsPerG / kG;
    EXPECT_NEAR(saved["accelerometer_sensitivity"][c].get<double>(), s, 1e-6 * s) << c;
    const double b = res["bias"][c].get<double>() / kCountsPerG;
    EXPECT_NEAR(saved["accelerometer_offset"][c].get<double>(), b, 1e-6 * std::abs(b) + 1e-9) << c;
    for (std::size_t row = 0; row < 3; ++row) {
      const double m = res["matrix"][row][c].get<double>() * kCountsPerG / kG / s;
      EXPECT_NEAR(saved["accelerometer_misalignment"][3 * row + c].get<double>(), m, 1e-6) << row << c;
    }
  }

  // Host-side: only the float rounding (no quadratic or temperature terms in an m9 fit).
  const json info = device_info_json(dir, serials[0], "after");
  const json& host = info["host_calibration"];
  ASSERT_TRUE(host.is_object()) << info.dump();
  EXPECT_EQ(host["session"], r["session"]);
  EXPECT_EQ(host["host_side"], "the float rounding of M, s and b");
  ASSERT_TRUE(host["on_device"].is_object());
  const json& rem = host["remainder"];
  double worst_k = 0.0;
  double worst_b = 0.0;
  for (std::size_t i = 0; i < 3; ++i) {
    for (std::size_t j = 0; j < 3; ++j) {
      worst_k = std::max(worst_k, std::abs(rem["matrix"][i][j].get<double>() - (i == j ? 1.0 : 0.0)));
    }
    worst_b = std::max(worst_b, std::abs(rem["bias"][i].get<double>()));
  }
  EXPECT_LT(worst_k, 1e-5) << rem.dump();
  EXPECT_LT(worst_b, 1e-5) << rem.dump();  // m/s²
  // The device's calibration as calibd reads it is the fit (within float).
  const json& cal = info["calibration"];
  ASSERT_TRUE(cal.is_object()) << info.dump();
  for (std::size_t i = 0; i < 3; ++i) {
    const double k = res["matrix"][i][i].get<double>();
    EXPECT_NEAR(cal["matrix"][i][i].get<double>(), k, 1e-6 * k) << i;
  }
  std::printf(
      "[ figures  ] x-imu3 factory session: verification |‖a‖ − g| = %.5f m/s² (tolerance %.5f); "
      "remainder |K_h − I| %.2g, |b_h| %.2g m/s²\n",
      std::abs(d.value("verify_error_mps2", json(0.0)).get<double>()),
      d.value("verify_tolerance_mps2", json(0.0)).get<double>(), worst_k, worst_b);
}

TEST(XImu3WriteSim, WithoutTheOptInWriteIsRefusedAndTheOperatorToldWhy) {
  TempDir dir;
  auto mock = start_ximu3(dir, {}, "mock.log");
  auto calibd = start_calibd(dir, {dir / "imu" + "?family=x-imu3"});
  auto serials = wait_devices(dir, 1);
  ASSERT_EQ(serials.size(), 1U) << calibd->output();
  const json before = settings_file(dir);
  auto [rc, out] = run_calibctl(dir,
                                {"calibrate", "--socket", dir / "calibd.sock", serials[0], "--plan", "12",
                                 "--collect-s", "0.5", "--rig", "unix:" + (dir / "rig.sock"), "--write", "--yes"},
                                60, "calibrate.out");
  EXPECT_NE(rc, 0) << out;
  EXPECT_NE(out.find("no flash calibration"), std::string::npos) << out;
  auto [trc, text] = run_calibctl(dir, {"device-info", "--socket", dir / "calibd.sock", serials[0]}, 20, "info.txt");
  EXPECT_EQ(trc, 0) << text;
  EXPECT_NE(text.find("warning: x-imu3: calibd writes nothing to this device"), std::string::npos) << text;
  EXPECT_NE(text.find("factory=1"), std::string::npos) << text;
  EXPECT_EQ(settings_file(dir), before);
  EXPECT_TRUE(ximu3_audit(dir).empty());
}

struct WriteFault {
  const char* name;
  std::vector<std::string> mock_args;
  const char* error;  // in the write's error
};

void PrintTo(const WriteFault& f, std::ostream* os) {
  *os << f.name;
}

class XImu3WriteFaultSim : public ::testing::TestWithParam<WriteFault> {};

TEST_P(XImu3WriteFaultSim, ThePreviousSettingsStayOnTheDevice) {
  if (::geteuid() != 0) GTEST_SKIP() << "write: true needs admin rights (root)";
  const WriteFault& f = GetParam();
  TempDir dir;
  auto mock = start_ximu3(dir, f.mock_args, "mock.log");
  auto calibd = start_calibd(dir, {dir / "imu" + "?family=x-imu3&factory=1"});
  auto serials = wait_devices(dir, 1);
  ASSERT_EQ(serials.size(), 1U) << calibd->output();
  const json before = settings_file(dir);
  const json cal_before = device_info_json(dir, serials[0], "before")["calibration"];
  ASSERT_TRUE(cal_before.is_object());
  std::ofstream(dir / "moved.json") << moved_solve(cal_before).dump();
  auto [rc, out] = run_calibctl(
      dir, {"write", "--socket", dir / "calibd.sock", serials[0], "--from", dir / "moved.json", "--yes", "--no-verify"},
      60, "write.out");
  EXPECT_NE(rc, 0) << out;
  EXPECT_NE(out.find(f.error), std::string::npos) << out << calibd->output();
  std::printf("[ figures  ] %s: %s", f.name, out.c_str());
  // The device (back, after a disconnect) holds and applies the previous settings.
  ASSERT_EQ(wait_devices(dir, 1, 20.0).size(), 1U) << calibd->output();
  EXPECT_EQ(settings_file(dir), before);
  EXPECT_EQ(device_info_json(dir, serials[0], "after")["calibration"], cal_before);
  const auto rows = ximu3_audit(dir);
  ASSERT_FALSE(rows.empty());
  EXPECT_NE(rows.back().find(f.error), std::string::npos) << joined_rows(rows);
  EXPECT_TRUE(device_info_json(dir, serials[0], "host")["host_calibration"].is_null());
  const auto archive = archived(dir, serials[0]);
  ASSERT_EQ(archive.size(), 1U);
  EXPECT_EQ(archive[0]["calibration"], cal_before) << archive[0].dump();
}

INSTANTIATE_TEST_SUITE_P(
    Faults, XImu3WriteFaultSim,
    ::testing::Values(
        // Writes 1-3 are the keys, 4 the save: its echo (and the retried save's) is lost.
        WriteFault{"LostSaveEcho",
                   {"--ximu3-lost-echoes-at-write", "4"},
                   "commit: timeout: save: no echo within 1000 ms; the previous settings were restored"},
        // The device resets (USB disconnect) at the second key: unsaved writes are lost.
        WriteFault{"DisconnectDuringTheWrite",
                   {"--reset-at-write", "2"},
                   "before the new settings were saved: it restarts with its previous (saved) settings"}),
    [](const ::testing::TestParamInfo<WriteFault>& info) { return std::string(info.param.name); });

}  // namespace
