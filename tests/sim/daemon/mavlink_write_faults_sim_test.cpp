// SPDX-License-Identifier: MIT
// MAVLink write-back faults through the real binaries (issue 11): a 12-pose rig session with
// --write against the ArduPilot / PX4 simulators when the board's PARAM_VALUE echo is lost
// (--lost-param-echo: the driver retries, fails, and sets back what it had set), when the
// board reboots in the middle of the PARAM_SET sequence (--reset-at-write: the USB port hangs
// up and comes back; a restore is pending until it does), and when the session is aborted
// during the verification pose. Each time the board ends with its old parameters, checked in
// the simulator's own parameter storage (--flash) against its truth file's old calibration.
#include <gtest/gtest.h>
#include <unistd.h>

#include "sim_harness.hpp"
#include "sim_store.hpp"

using namespace calib::simtest;

namespace {

struct Board {
  std::unique_ptr<Process> mock;
  std::unique_ptr<Process> calibd;
  std::vector<std::string> serials;
};

Board start_board(const TempDir& dir, const std::string& family, const std::vector<std::string>& faults) {
  std::vector<std::string> args = {Binaries{}.mock,   "--family", family, "--pty",   dir / "imu",         "--rig",
                                   dir / "rig.sock",  "--seed",   "7",    "--flash", dir / "params.json", "--truth-out",
                                   dir / "truth.json"};
  args.insert(args.end(), faults.begin(), faults.end());
  Board b;
  b.mock = std::make_unique<Process>(args, dir / "mock.log");
  if (!wait_for([&] { return b.mock->output().find("ready") != std::string::npos; }, 10.0)) return b;
  b.calibd = start_calibd(dir, {dir / "imu" + "?family=mavlink"});
  b.serials = wait_devices(dir, 1);
  return b;
}

// The board's stored offsets and scales equal its old calibration (the truth file's
// old_calibration; the board holds REAL32, so compared as float).
void expect_old_parameters(const TempDir& dir) {
  const json truth = json::parse(read_file(dir / "truth.json"), nullptr, false);
  const json stored = json::parse(read_file(dir / "params.json"), nullptr, false);
  ASSERT_TRUE(truth.is_object() && stored.is_object()) << read_file(dir / "params.json");
  const json& old = truth["family"]["old_calibration"];
  ASSERT_EQ(old.size(), 6U) << old.dump();
  for (const auto& [name, value] : old.items()) {
    ASSERT_TRUE(stored["params"].contains(name)) << name;
    EXPECT_EQ(static_cast<float>(stored["params"][name].get<double>()), static_cast<float>(value.get<double>()))
        << name << " stored " << stored["params"][name].get<double>() << " old " << value.get<double>();
  }
}

// A 12-pose --write session that fails: its device outcome's error.
std::string failed_write_error(const TempDir& dir, const Board& board) {
  const CalibrateRun run = run_rig_calibration(dir, board.serials[0], {"--write", "--yes"});
  EXPECT_NE(run.rc, 0) << run.out;
  if (!run.result.contains("devices")) {
    ADD_FAILURE() << run.out << board.calibd->output();
    return "";
  }
  const json& d = run.result["devices"][0];
  EXPECT_FALSE(d["verified"].get<bool>()) << d.dump();
  return d.value("error", std::string());
}

json session_state(const TempDir& dir, const std::string& id) {
  Varlink v(dir / "calibd.sock");
  auto r = v.call("io.calibd.ListSessions", json::object());
  for (const auto& s : r["parameters"]["sessions"]) {
    if (s["session"] == id) return s["state"];
  }
  return json();
}

}  // namespace

// The 3rd PARAM_SET (INS_ACCOFFS_Y) is applied but never echoed: 3 attempts, then the write
// fails; the driver sets the first three parameters back and reads them: the old ones.
TEST(MavlinkWriteFaultsSim, LostParamValueEchoRetriesThenFailsWithTheOldParameters) {
  if (::geteuid() != 0) GTEST_SKIP() << "write: true needs admin rights (root)";
  TempDir dir;
  auto board = start_board(dir, "mavlink-ardupilot", {"--lost-param-echo", "3"});
  ASSERT_EQ(board.serials.size(), 1U) << board.mock->output();
  const std::string error = failed_write_error(dir, board);
  EXPECT_NE(error.find("stage: timeout: INS_ACCOFFS_Y: no reply after 3 attempts"), std::string::npos) << error;
  EXPECT_NE(error.find("the board's previous parameters are set again"), std::string::npos) << error;
  expect_old_parameters(dir);
  EXPECT_TRUE(device_calibration(dir, board.serials[0], "after").is_object());
}

// The board reboots at the 3rd PARAM_SET: ArduPilot has saved the first two, PX4 nothing
// (autosave pending). The flow cannot read the board, so it records a restore pending
// (the board may apply new parameters) and restores the old ones when the board is back.
class MavlinkRebootSim : public ::testing::TestWithParam<const char*> {};

TEST_P(MavlinkRebootSim, RebootDuringWriteBackEndsWithTheOldParameters) {
  if (::geteuid() != 0) GTEST_SKIP() << "write: true needs admin rights (root)";
  TempDir dir;
  auto board = start_board(dir, GetParam(), {"--reset-at-write", "3"});
  ASSERT_EQ(board.serials.size(), 1U) << board.mock->output();
  const std::string error = failed_write_error(dir, board);
  EXPECT_NE(error.find("the board may apply new parameters"), std::string::npos) << error;
  EXPECT_NE(error.find("the previous calibration is active again"), std::string::npos) << error;
  const std::string log = board.calibd->output();
  EXPECT_NE(log.find("restore pending"), std::string::npos) << log;
  expect_old_parameters(dir);
}

INSTANTIATE_TEST_SUITE_P(Boards, MavlinkRebootSim, ::testing::Values("mavlink-ardupilot", "mavlink-px4"),
                         [](const ::testing::TestParamInfo<const char*>& info) {
                           return std::string(info.param) == "mavlink-px4" ? std::string("Px4")
                                                                           : std::string("ArduPilot");
                         });

// Aborted while the new parameters are on the board and the verification pose runs (30 s
// here): the flight controller gets its old parameters back.
TEST(MavlinkWriteFaultsSim, AbortDuringVerificationRestoresTheOldParameters) {
  if (::geteuid() != 0) GTEST_SKIP() << "write: true needs admin rights (root)";
  TempDir dir;
  auto board = start_board(dir, "mavlink-ardupilot", {});
  ASSERT_EQ(board.serials.size(), 1U) << board.mock->output();
  const json started =
      start_detached_session(dir, board.serials, {{"write", true}, {"verify_s", 30.0}, {"verify_timeout_s", 60.0}});
  ASSERT_TRUE(started.contains("parameters")) << started.dump();
  const std::string id = started["parameters"]["session"];
  Process driver({Binaries{}.calibctl, "attach", "--socket", dir / "calibd.sock", id, "--rig",
                  "unix:" + (dir / "rig.sock"), "--json"},
                 dir / "attach.out");
  ASSERT_TRUE(wait_for([&] { return session_state(dir, id) == "verifying"; }, 120))
      << session_state(dir, id) << board.calibd->output();
  const json stored = json::parse(read_file(dir / "params.json"), nullptr, false);
  const json old = json::parse(read_file(dir / "truth.json"), nullptr, false)["family"]["old_calibration"];
  EXPECT_NE(static_cast<float>(stored["params"]["INS_ACCOFFS_X"].get<double>()),
            static_cast<float>(old["INS_ACCOFFS_X"].get<double>()))
      << "the new parameters are on the board while it verifies";
  auto [rc, out] = run_calibctl(dir, {"abort", "--socket", dir / "calibd.sock", id}, 20, "abort.out");
  EXPECT_EQ(rc, 0) << out;
  EXPECT_TRUE(wait_for([&] { return session_state(dir, id) == "aborted"; }, 20)) << session_state(dir, id);
  driver.wait(20);
  // The restore runs on the device's lane after the abort: wait for the board to hold it.
  EXPECT_TRUE(wait_for(
      [&] {
        const json p = json::parse(read_file(dir / "params.json"), nullptr, false);
        return p.is_object() && static_cast<float>(p["params"]["INS_ACCSCAL_Z"].get<double>()) ==
                                    static_cast<float>(old["INS_ACCSCAL_Z"].get<double>());
      },
      20))
      << board.calibd->output();
  expect_old_parameters(dir);
}

// The board reboots at the 3rd PARAM_SET and the whole bench loses power before it is back
// (board and calibd killed): ArduPilot kept the first two new offsets. The next calibd finds
// the restore pending in its store and the board's old parameters only in the archive row
// written before the write; with them it puts the old parameters back.
TEST(MavlinkWriteFaultsSim, RebootWithTheDaemonDownIsRestoredFromTheArchiveAfterARestart) {
  if (::geteuid() != 0) GTEST_SKIP() << "write: true needs admin rights (root)";
  TempDir dir;
  auto board = start_board(dir, "mavlink-ardupilot", {"--reset-at-write", "3"});
  ASSERT_EQ(board.serials.size(), 1U) << board.mock->output();
  const json started = start_detached_session(dir, board.serials, {{"write", true}});
  ASSERT_TRUE(started.contains("parameters")) << started.dump();
  Process driver({Binaries{}.calibctl, "attach", "--socket", dir / "calibd.sock",
                  started["parameters"]["session"].get<std::string>(), "--rig", "unix:" + (dir / "rig.sock")},
                 dir / "attach.out");
  const std::string db = dir / "calibd.db";
  // The board is away for 1.5 s after the reset: the power cut comes inside that window.
  ASSERT_TRUE(wait_for([&] { return !query_rows(db, "SELECT serial FROM pending_restores").empty(); }, 120))
      << board.calibd->output();
  board.mock->kill(SIGKILL);
  board.calibd->kill(SIGKILL);
  driver.kill(SIGKILL);
  const json stored = json::parse(read_file(dir / "params.json"), nullptr, false);
  const json old = json::parse(read_file(dir / "truth.json"), nullptr, false)["family"]["old_calibration"];
  ASSERT_TRUE(stored.is_object() && old.is_object());
  EXPECT_NE(static_cast<float>(stored["params"]["INS_ACCOFFS_X"].get<double>()),
            static_cast<float>(old["INS_ACCOFFS_X"].get<double>()))
      << "the board kept a new offset over its reboot";

  Process mock({Binaries{}.mock, "--family", "mavlink-ardupilot", "--pty", dir / "imu", "--rig", dir / "rig.sock",
                "--seed", "7", "--flash", dir / "params.json", "--truth-out", dir / "truth-after.json"},
               dir / "mock-after.log");
  ASSERT_TRUE(wait_for([&] { return mock.output().find("ready") != std::string::npos; }, 10.0)) << mock.output();
  auto calibd = start_calibd(dir, {dir / "imu" + "?family=mavlink"}, "calibd-after.log");
  ASSERT_TRUE(wait_for([&] { return query_rows(db, "SELECT serial FROM pending_restores").empty(); }, 30))
      << calibd->output();
  const std::string log = calibd->output();
  EXPECT_NE(log.find("rewrite of the previous parameters"), std::string::npos) << log;
  expect_old_parameters(dir);
}
