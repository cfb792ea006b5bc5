// SPDX-License-Identifier: MIT
// calibd end to end with the real binaries: mock_device on ptys with its rig socket, calibd
// on a Unix socket and SQLite file in a temp dir, calibctl (or an in-test varlink client) as
// the operator/rig. Acceptance of issue 6: accuracy against the mock's truth, flash write +
// verification, four devices with one refusing the write, wall time against the plan's
// still + move time, kill -9 and resume, unplug and re-plug.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "session_driver.hpp"
#include "sim_harness.hpp"

using namespace calib::simtest;

namespace {

// Every fitted m9 parameter within 4σ of the truth; every 1σ within a factor 2 of its CRLB.
void expect_matches_truth(const json& result, const json& truth, const std::string& serial) {
  ASSERT_TRUE(result.is_object()) << serial;
  EXPECT_TRUE(result.value("accepted", false)) << serial << " " << result.dump();
  const auto& m = result["matrix"];
  const auto& ms = result["matrix_std"];
  const auto& crlb = result["crlb"];
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j <= i; ++j) {
      const double est = m[i][j].get<double>();
      const double tru = truth["matrix"][i][j].get<double>();
      const double sd = ms[i][j].get<double>();
      const double bound = crlb["matrix"][i][j].get<double>();
      EXPECT_LE(std::abs(est - tru), 4 * sd) << serial << " K" << i << j << " est " << est << " truth " << tru;
      EXPECT_LE(sd, 2 * bound) << serial << " K" << i << j;
      EXPECT_GE(sd, 0.5 * bound) << serial << " K" << i << j;
    }
    const double est = result["bias"][i].get<double>();
    const double tru = truth["bias"][i].get<double>();
    const double sd = result["bias_std"][i].get<double>();
    const double bound = crlb["bias"][i].get<double>();
    EXPECT_LE(std::abs(est - tru), 4 * sd) << serial << " b" << i << " est " << est << " truth " << tru;
    EXPECT_LE(sd, 2 * bound) << serial << " b" << i;
    EXPECT_GE(sd, 0.5 * bound) << serial << " b" << i;
  }
}

json device_info(const TempDir& dir, const std::string& serial) {
  static int calls = 0;
  auto [rc, out] = run_calibctl(dir, {"device-info", "--socket", dir / "calibd.sock", serial, "--json"}, 20,
                                "device-info-" + serial + "-" + std::to_string(++calls) + ".out");
  EXPECT_EQ(rc, 0) << out;
  auto j = json::parse(out, nullptr, false);
  return j;
}

}  // namespace

TEST(DaemonSim, OneDeviceTwelvePosesRigWriteVerify) {
  TempDir dir;
  auto [mock, calibd, serials] = start_one_device_station(dir);
  ASSERT_EQ(serials.size(), 1U) << calibd->output();
  const json truth = json::parse(read_file(dir.path / "truth.json"));
  const std::string serial = truth["serial"];
  ASSERT_EQ(serials[0], serial);
  const json before = device_info(dir, serial);

  auto [rc, out] =
      run_calibctl(dir,
                   {"calibrate", "--socket", dir / "calibd.sock", serial, "--plan", "12", "--model", "m9", "--method",
                    "autocal", "--rig", "unix:" + (dir / "rig.sock"), "--write", "--yes", "--json"},
                   180, "calibrate.out");
  ASSERT_EQ(rc, 0) << out << calibd->output();
  const json r = json::parse(out.substr(out.find('{')));
  ASSERT_EQ(r["devices"].size(), 1U);
  const json& d = r["devices"][0];
  EXPECT_TRUE(d["error"].is_null()) << d["error"];
  EXPECT_TRUE(d["written"].get<bool>());
  EXPECT_TRUE(d["verified"].get<bool>());
  expect_matches_truth(d["result"], truth, serial);

  // The record is in the mock's flash: device-info reads it back from the device.
  const json after = device_info(dir, serial);
  ASSERT_TRUE(after["calibration"].is_object()) << after.dump();
  const int old_gen = before["calibration"].is_object() ? before["calibration"]["generation"].get<int>() : 0;
  EXPECT_EQ(after["calibration"]["generation"], d["generation"]);
  EXPECT_EQ(after["calibration"]["generation"].get<int>(), old_gen + 1);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(after["calibration"]["bias"][i].get<double>(), d["result"]["bias"][i].get<double>(), 1e-3);
  }

  // Wall time against what the plan needs: 12 × collect_s still plus the rig's move time.
  const double collect_s = 2.0;
  const double required_s = 12 * collect_s + r["rig_move_s"].get<double>();
  const double ratio = r["wall_s"].get<double>() / required_s;
  std::printf("[ figure ] wall %.2f s, required still+move %.2f s (move %.2f s), ratio %.3f\n",
              r["wall_s"].get<double>(), required_s, r["rig_move_s"].get<double>(), ratio);
  EXPECT_LE(ratio, 1.1);
}

TEST(DaemonSim, FourDevicesOneRefusesTheWrite) {
  TempDir dir;
  auto mock = start_mock_device(dir, {"--fixture", "4", "--fault-device", "3", "--nak-writes"}, "mock.log");
  auto calibd = start_calibd(dir, {dir / "imu0", dir / "imu1", dir / "imu2", dir / "imu3"});
  auto serials = wait_devices(dir, 4);
  ASSERT_EQ(serials.size(), 4U) << calibd->output();
  const json truth = json::parse(read_file(dir.path / "truth.json"));
  const std::string faulty = truth[3]["serial"];
  const json faulty_before = device_info(dir, faulty);

  std::vector<std::string> args = {"calibrate", "--socket", dir / "calibd.sock"};
  for (const auto& t : truth) args.push_back(t["serial"].get<std::string>());
  for (const auto* a : {"--plan", "12", "--model", "m9", "--method", "autocal", "--write", "--yes", "--json"}) {
    args.emplace_back(a);
  }
  args.push_back("--rig");
  args.push_back("unix:" + (dir / "rig.sock"));
  auto [rc, out] = run_calibctl(dir, args, 180, "calibrate.out");
  EXPECT_NE(rc, 0) << "one device failed, so calibctl reports failure";
  const json r = json::parse(out.substr(out.find('{')));
  EXPECT_EQ(r["state"], "done");
  ASSERT_EQ(r["devices"].size(), 4U);
  for (std::size_t i = 0; i < 4; ++i) {
    const json& d = r["devices"][i];
    ASSERT_EQ(d["serial"], truth[i]["serial"]);
    if (d["serial"] == faulty) {
      EXPECT_FALSE(d["written"].get<bool>());
      EXPECT_FALSE(d["verified"].get<bool>());
      EXPECT_TRUE(d["generation"].is_null());
      ASSERT_TRUE(d["error"].is_string());
      EXPECT_NE(d["error"].get<std::string>().find("write failed"), std::string::npos) << d["error"];
      EXPECT_TRUE(d["result"].is_object()) << "the solve itself succeeded";
    } else {
      EXPECT_TRUE(d["error"].is_null()) << d["error"];
      EXPECT_TRUE(d["written"].get<bool>());
      EXPECT_TRUE(d["verified"].get<bool>());
      EXPECT_EQ(d["generation"], 1);
      expect_matches_truth(d["result"], truth[i], d["serial"]);
    }
  }
  // The faulty device still runs what it had.
  const json faulty_after = device_info(dir, faulty);
  EXPECT_EQ(faulty_after["calibration"], faulty_before["calibration"]);
}

TEST(DaemonSim, KillNineMidSessionResumesWithCompletedPoses) {
  TempDir dir;
  auto [mock, calibd, serials] = start_one_device_station(dir);
  ASSERT_EQ(serials.size(), 1U);
  Varlink ctl(dir / "calibd.sock");
  // Detached: only a detached session outlives its owner's connection, which dies with calibd.
  auto started =
      ctl.call("io.calibd.StartSession",
               {{"devices", serials}, {"plan", "12"}, {"model", "m9"}, {"collect_s", 1.0}, {"detach", true}});
  ASSERT_TRUE(started.contains("parameters")) << started.dump();
  InTestDriver drv(dir, started["parameters"]["session"].get<std::string>());
  ASSERT_TRUE(drv.connect_rig());
  ASSERT_TRUE(drv.subscribe());
  ASSERT_TRUE(drv.run([&](const json&) { return drv.pose_done >= 4; }, 60)) << drv.tail();
  ASSERT_EQ(drv.pose_done, 4);

  calibd->kill(SIGKILL);
  calibd = start_calibd(dir, {dir / "imu"}, "calibd2.log");
  ASSERT_TRUE(drv.subscribe());
  ASSERT_TRUE(drv.run([](const json&) { return false; }, 90)) << calibd->output();
  EXPECT_EQ(drv.seen.back()["type"], "finished");
  EXPECT_EQ(drv.seen.back()["state"], "done");
  EXPECT_EQ(drv.pose_done, 12) << "the 4 poses from before the kill are not collected again";
  bool restored_log = false;
  for (const auto& ev : drv.seen) {
    if (ev["type"] == "log" && ev.value("message", "").find("with 4 completed poses") != std::string::npos) {
      restored_log = true;
    }
  }
  EXPECT_TRUE(restored_log);
  Varlink ctl2(dir / "calibd.sock");
  auto result = ctl2.call("io.calibd.GetResult", {{"session", drv.session}});
  ASSERT_TRUE(result.contains("parameters")) << result.dump();
  const json& d = result["parameters"]["devices"][0];
  EXPECT_TRUE(d["error"].is_null()) << d.dump();
  ASSERT_TRUE(d["result"].is_object());
  EXPECT_EQ(d["result"]["poses"].size(), 12U);
}

TEST(DaemonSim, UnplugPausesAndReplugResumes) {
  TempDir dir;
  auto [mock, calibd, serials] = start_one_device_station(dir);
  ASSERT_EQ(serials.size(), 1U);
  Varlink ctl(dir / "calibd.sock");
  auto started =
      ctl.call("io.calibd.StartSession", {{"devices", serials}, {"plan", "12"}, {"model", "m9"}, {"collect_s", 1.0}});
  ASSERT_TRUE(started.contains("parameters")) << started.dump();
  InTestDriver drv(dir, started["parameters"]["session"].get<std::string>());
  ASSERT_TRUE(drv.connect_rig());
  ASSERT_TRUE(drv.subscribe());
  ASSERT_TRUE(drv.run([&](const json&) { return drv.pose_done >= 3; }, 60)) << drv.tail();

  mock->kill(SIGKILL);  // the device vanishes (its pty closes)
  ASSERT_TRUE(drv.run([](const json& ev) { return ev["type"] == "device_paused"; }, 20));
  ASSERT_TRUE(drv.run([](const json& ev) { return ev["state"] == "paused"; }, 5));
  {
    Varlink v(dir / "calibd.sock");
    auto list = v.call("io.calibd.ListDevices", json::object());
    ASSERT_EQ(list["parameters"]["devices"].size(), 1U);
    EXPECT_EQ(list["parameters"]["devices"][0]["state"], "paused");
    auto describe = v.call("io.calibd.DescribeDevice", {{"id", serials[0]}});
    EXPECT_EQ(describe.value("error", ""), "io.calibd.DeviceGone") << describe.dump();
  }
  std::filesystem::remove(dir.path / "imu");
  mock = start_mock_device(dir, {}, "mock2.log");  // same seed: same serial
  ASSERT_TRUE(drv.connect_rig());
  ASSERT_TRUE(drv.run([](const json& ev) { return ev["type"] == "device_resumed"; }, 20));
  ASSERT_TRUE(drv.run([](const json&) { return false; }, 90)) << calibd->output();
  EXPECT_EQ(drv.seen.back()["state"], "done");
  EXPECT_EQ(drv.pose_done, 12);
}

TEST(DaemonSim, WriteFromSolveJsonVerifiesAndExportWorks) {
  TempDir dir;
  auto [mock, calibd, serials] = start_one_device_station(dir);
  ASSERT_EQ(serials.size(), 1U);
  const std::string serial = serials[0];
  // A session without write: the device keeps its factory state.
  auto [rc, out] = run_calibctl(dir,
                                {"calibrate", "--socket", dir / "calibd.sock", serial, "--plan", "12", "--collect-s",
                                 "0.5", "--rig", "unix:" + (dir / "rig.sock"), "--json"},
                                120, "calibrate.out");
  ASSERT_EQ(rc, 0) << out;
  const json r = json::parse(out.substr(out.find('{')));
  const json& d = r["devices"][0];
  EXPECT_FALSE(d["written"].get<bool>());
  EXPECT_TRUE(d["generation"].is_null());
  {
    std::ofstream f(dir / "solve.json");
    f << d["result"].dump();
  }
  // calibctl write --from: stage/commit/confirm, then the verification pose in place.
  auto [wrc, wout] = run_calibctl(
      dir, {"write", "--socket", dir / "calibd.sock", serial, "--from", dir / "solve.json", "--yes", "--json"}, 60,
      "write.out");
  ASSERT_EQ(wrc, 0) << wout << calibd->output();
  const json w = json::parse(wout.substr(wout.find('{')));
  EXPECT_EQ(w["generation"], 1);
  EXPECT_TRUE(w["previous_generation"].is_null());
  EXPECT_TRUE(w["verified"].get<bool>());
  const json info = device_info(dir, serial);
  ASSERT_TRUE(info["calibration"].is_object());
  EXPECT_EQ(info["calibration"]["generation"], 1);
  EXPECT_EQ(info["calibration"]["model"], "m9");

  // Export: one CSV row per pose window.
  Varlink v(dir / "calibd.sock");
  auto csv = v.call("io.calibd.Export", {{"session", r["session"]}, {"format", "csv"}});
  ASSERT_TRUE(csv.contains("parameters")) << csv.dump();
  const std::string content = csv["parameters"]["content"];
  EXPECT_EQ(std::count(content.begin(), content.end(), '\n'), 13) << content;
  auto js = v.call("io.calibd.Export", {{"session", r["session"]}, {"format", "json"}});
  const json doc = json::parse(js["parameters"]["content"].get<std::string>());
  EXPECT_EQ(doc["poses"].size(), 12U);
  EXPECT_EQ(doc["results"].size(), 1U);
  auto sessions = v.call("io.calibd.ListSessions", json::object());
  ASSERT_EQ(sessions["parameters"]["sessions"].size(), 1U);
  EXPECT_EQ(sessions["parameters"]["sessions"][0]["poses_done"], 12);
  EXPECT_EQ(sessions["parameters"]["sessions"][0]["state"], "done");
}
