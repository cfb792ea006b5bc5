// SPDX-License-Identifier: MIT
// Signals and time through the real binaries, issue 13 findings 3 and 5:
//  - SIGTERM during a flash write's verification pose: calibd waits for the flow, restores
//    the previous record, records both steps and the session's end, and exits 0;
//  - a device a dead daemon left on calibrated output is set to raw output when it is
//    attached, so the next session collects;
//  - steps of calibd's wall clock (an LD_PRELOAD shim shifts CLOCK_REALTIME of calibd only;
//    the machine's clock is not touched) move neither the pose timeout, nor the
//    verification window, nor a session's wall_s;
//  - SIGHUP (finding 6) re-reads the config file: sessions started after it get the new
//    session defaults, a broken file keeps the previous ones, and calibd keeps serving.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <cstdio>
#include <cstdlib>

#include "session_driver.hpp"
#include "sim_harness.hpp"
#include "sim_store.hpp"

using namespace calib::simtest;

namespace {

// Runs a write session to its verification pose, then keeps the fixture moving (so the
// verification cannot pass on its own) and returns the driver.
std::unique_ptr<InTestDriver> run_to_verification(const TempDir& dir, const std::vector<std::string>& serials) {
  auto started = start_detached_session(dir, serials, {{"write", true}});
  EXPECT_TRUE(started.contains("parameters")) << started.dump();
  auto drv = std::make_unique<InTestDriver>(dir, started["parameters"]["session"].get<std::string>());
  EXPECT_TRUE(drv->connect_rig());
  EXPECT_TRUE(drv->subscribe());
  EXPECT_TRUE(drv->run([](const json& ev) { return ev["type"] == "written"; }, 90)) << drv->tail();
  EXPECT_TRUE(drv->seen.back()["outcome"]["written"].get<bool>()) << drv->tail();
  drv->rig->move({1.0, 0.0, 0.0}, 8.0);
  return drv;
}

// calibd with the wall-clock shim; the shift in seconds is whatever `shift_file` holds.
std::unique_ptr<Process> start_shifted_calibd(const TempDir& dir, const std::string& shift_file) {
  ::setenv("LD_PRELOAD", CALIB_WALL_SHIFT_LIB, 1);
  ::setenv("CALIB_WALL_SHIFT_FILE", shift_file.c_str(), 1);
  const char* asan = std::getenv("ASAN_OPTIONS");
  const std::string saved_asan = asan != nullptr ? asan : "";
  ::setenv("ASAN_OPTIONS", (saved_asan + (saved_asan.empty() ? "" : ":") + "verify_asan_link_order=0").c_str(), 1);
  auto p = start_calibd(dir, {dir / "imu"});
  ::unsetenv("LD_PRELOAD");
  ::unsetenv("CALIB_WALL_SHIFT_FILE");
  if (asan != nullptr) {
    ::setenv("ASAN_OPTIONS", saved_asan.c_str(), 1);
  } else {
    ::unsetenv("ASAN_OPTIONS");
  }
  return p;
}

void set_shift(const std::string& file, double seconds) {
  std::ofstream(file + ".tmp") << seconds << "\n";
  std::filesystem::rename(file + ".tmp", file);
}

}  // namespace

// One device whose write session is held in its verification pose (the fixture keeps moving).
class ShutdownSim : public testing::Test {
 protected:
  void SetUp() override {
    mock = start_mock_device(dir, {}, "mock.log");
    calibd = start_calibd(dir, {dir / "imu"});
    serials = wait_devices(dir, 1);
    ASSERT_EQ(serials.size(), 1U) << calibd->output();
    drv = run_to_verification(dir, serials);
    ASSERT_FALSE(HasFailure());
  }

  TempDir dir;
  std::unique_ptr<Process> mock;
  std::unique_ptr<Process> calibd;
  std::vector<std::string> serials;
  std::unique_ptr<InTestDriver> drv;
};

// One device on a calibd whose wall clock is shifted by what dir/shift holds (0 at first).
class ClockSim : public testing::Test {
 protected:
  void SetUp() override {
    mock = start_mock_device(dir, {}, "mock.log");
    set_shift(shift, 0.0);
    calibd = start_shifted_calibd(dir, shift);
    serials = wait_devices(dir, 1);
    ASSERT_EQ(serials.size(), 1U) << calibd->output();
  }

  TempDir dir;
  std::unique_ptr<Process> mock;
  const std::string shift = dir / "shift";
  std::unique_ptr<Process> calibd;
  std::vector<std::string> serials;
};

TEST_F(ShutdownSim, SigtermDuringVerificationRestoresRecordsItAndExitsCleanly) {
  calibd->kill(SIGTERM);  // kill() reaps: returns once calibd has exited
  const std::string log = calibd->output();
  EXPECT_NE(log.find("calibd stopped"), std::string::npos) << log;
  EXPECT_EQ(log.find("still running after"), std::string::npos) << log;
  // The store has the write and its removal, and the session's end.
  const auto writes = query_rows(dir / "calibd.db", "SELECT old_generation, new_generation, error FROM flash_writes");
  ASSERT_EQ(writes.size(), 2U) << joined_rows(writes);
  EXPECT_EQ(writes[0], "NULL|1|") << joined_rows(writes);
  EXPECT_NE(writes[1].find("restore after verify failure"), std::string::npos) << joined_rows(writes);
  EXPECT_EQ(query_rows(dir / "calibd.db", "SELECT state FROM sessions"), std::vector<std::string>{"failed"});
  const auto outcome = query_rows(dir / "calibd.db", "SELECT outcome FROM results");
  ASSERT_EQ(outcome.size(), 1U);
  const json o = json::parse(outcome[0]);
  EXPECT_EQ(o.value("verified", true), false) << o.dump();
  EXPECT_TRUE(o["generation"].is_null()) << "the previous (empty) state is active again: " << o.dump();
  EXPECT_NE(o.value("error", "").find("calibd is stopping"), std::string::npos) << o.dump();

  // The device holds no calibration again.
  calibd = start_calibd(dir, {dir / "imu"}, "calibd2.log");
  ASSERT_EQ(wait_devices(dir, 1).size(), 1U);
  EXPECT_TRUE(device_calibration(dir, serials[0], "after").is_null());
}

TEST_F(ShutdownSim, ADeviceLeftOnCalibratedOutputIsSetRawWhenAttached) {
  calibd->kill(SIGKILL);  // dies during the verification pose: the device stays on calibrated output
  // Only the device's state matters here: the dead daemon's session is closed in its store.
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open((dir / "calibd.db").c_str(), &db), SQLITE_OK);
  sqlite3_exec(db, "UPDATE sessions SET state='aborted'", nullptr, nullptr, nullptr);
  sqlite3_close(db);

  calibd = start_calibd(dir, {dir / "imu"}, "calibd2.log");
  ASSERT_EQ(wait_devices(dir, 1).size(), 1U) << calibd->output();
  auto started = start_detached_session(dir, serials, json::object());
  ASSERT_TRUE(started.contains("parameters")) << started.dump();
  InTestDriver next(dir, started["parameters"]["session"].get<std::string>());
  ASSERT_TRUE(next.connect_rig());
  ASSERT_TRUE(next.subscribe());
  EXPECT_TRUE(next.run([&](const json&) { return next.pose_done >= 2; }, 30))
      << "the next session never sees a raw still sample\n"
      << next.tail();
}

TEST_F(ClockSim, WallClockStepBackDoesNotStopThePoseTimeout) {
  Rig rig(dir / "rig.sock");
  ASSERT_TRUE(rig.ok());
  rig.move({0.577, 0.577, 0.577}, 0.2);  // off the plan: the prompt times out
  auto started = start_detached_session(dir, serials, {{"thresholds", {{"pose_timeout_s", 2.0}}}});
  ASSERT_TRUE(started.contains("parameters")) << started.dump();
  InTestDriver drv(dir, started["parameters"]["session"].get<std::string>());
  ASSERT_TRUE(drv.subscribe());
  ASSERT_TRUE(drv.run([](const json& ev) { return ev["type"] == "prompt"; }, 10)) << drv.tail();
  set_shift(shift, -3600.0);
  const auto t0 = Clock::now();
  const bool timed_out =
      drv.run([](const json& ev) { return ev["type"] == "retry" && ev["retry"]["reason"] == "not_still_timeout"; }, 10);
  EXPECT_TRUE(timed_out) << "no not_still_timeout after the wall clock went back an hour\n" << drv.tail();
  EXPECT_LT(std::chrono::duration<double>(Clock::now() - t0).count(), 4.0);
}

TEST_F(ClockSim, WallClockStepForwardDoesNotFailVerificationOrStretchWallTime) {
  auto started = start_detached_session(dir, serials, {{"write", true}});
  ASSERT_TRUE(started.contains("parameters")) << started.dump();
  InTestDriver drv(dir, started["parameters"]["session"].get<std::string>());
  ASSERT_TRUE(drv.connect_rig());
  ASSERT_TRUE(drv.subscribe());
  ASSERT_TRUE(drv.run([&](const json&) { return drv.pose_done >= 6; }, 60)) << drv.tail();
  set_shift(shift, 1800.0);
  ASSERT_TRUE(drv.run([](const json& ev) { return ev["type"] == "written"; }, 60)) << drv.tail();
  set_shift(shift, 3600.0);  // during the verification pose
  ASSERT_TRUE(drv.run([](const json&) { return false; }, 60)) << drv.tail();
  EXPECT_EQ(drv.seen.back()["state"], "done") << drv.tail();

  Varlink v(dir / "calibd.sock");
  auto result = v.call("io.calibd.GetResult", {{"session", drv.session}});
  ASSERT_TRUE(result.contains("parameters")) << result.dump();
  const json& d = result["parameters"]["devices"][0];
  EXPECT_TRUE(d["verified"].get<bool>()) << d.dump();
  const double wall_s = result["parameters"]["wall_s"].get<double>();
  std::printf("[ figure ] wall_s %.1f s across wall-clock steps of +1800 s and +3600 s\n", wall_s);
  EXPECT_GT(wall_s, 0.0);
  EXPECT_LT(wall_s, 300.0);
}

namespace {

// The defaults a session started now gets, as StartSession's reply states them (idle_timeout_s
// comes from the config's "session" object when the call does not give one); the session is
// aborted again so the device is free for the next one.
double idle_timeout_of_a_new_session(const TempDir& dir, const std::vector<std::string>& serials) {
  Varlink ctl(dir / "calibd.sock");
  const json started =
      ctl.call("io.calibd.StartSession", {{"devices", serials}, {"plan", "6"}, {"model", "m6"}, {"detach", true}});
  if (!started.contains("parameters")) {
    ADD_FAILURE() << started.dump();
    return -1.0;
  }
  const json& p = started["parameters"];
  ctl.call("io.calibd.Abort", {{"session", p["session"]}});
  return p.value("idle_timeout_s", -1.0);
}

void write_config(const TempDir& dir, const std::string& text) {
  std::ofstream(dir / "calibd.json.tmp") << text;
  std::filesystem::rename(dir / "calibd.json.tmp", dir / "calibd.json");
}

}  // namespace

TEST(SighupSim, ReloadsTheSessionDefaultsAndKeepsThemWhenTheNewFileIsBroken) {
  TempDir dir;
  auto mock = start_mock_device(dir, {}, "mock.log");
  write_config(dir, R"({"log_level": "info", "session": {"idle_timeout_s": 120}})");
  auto calibd = start_calibd_args(dir,
                                  {"--config", dir / "calibd.json", "--socket", dir / "calibd.sock", "--db",
                                   dir / "calibd.db", "--no-discover", "--device", dir / "imu"},
                                  "calibd.log");
  const auto serials = wait_devices(dir, 1);
  ASSERT_EQ(serials.size(), 1U) << calibd->output();
  EXPECT_EQ(idle_timeout_of_a_new_session(dir, serials), 120.0);

  write_config(dir, R"({"log_level": "info", "session": {"idle_timeout_s": 240}})");
  calibd->signal(SIGHUP);
  ASSERT_TRUE(wait_for([&] { return calibd->output().find("SIGHUP: reloaded") != std::string::npos; }, 10.0))
      << calibd->output();
  EXPECT_EQ(idle_timeout_of_a_new_session(dir, serials), 240.0);

  write_config(dir, R"({"session": {"idle_timeout_s": "soon"}})");
  calibd->signal(SIGHUP);
  ASSERT_TRUE(wait_for([&] { return calibd->output().find("not reloaded") != std::string::npos; }, 10.0))
      << calibd->output();
  EXPECT_EQ(idle_timeout_of_a_new_session(dir, serials), 240.0) << "a broken file keeps the previous defaults";
  EXPECT_TRUE(calibd->running()) << calibd->output();
  EXPECT_EQ(wait_devices(dir, 1), serials) << "the device stays attached across both reloads";
}
