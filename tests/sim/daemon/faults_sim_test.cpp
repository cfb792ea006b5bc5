// SPDX-License-Identifier: MIT
// Environment faults through the real binaries (mock_device, calibd, calibctl), issue 13:
//  - finding 4: a device killed during the verification pose of a session's write. Back on
//    the same pty with the same flash file and serial, the daemon restores the previous
//    record (or the empty state) before anything else and the session reports it; a device
//    that does not return within device_return_wait_s ends the session failed, the store
//    holds exactly which record is believed active (pending_restores, the audit trail) and
//    the restore happens at the next attach after a daemon restart.
//  - finding 7: 20 DescribeDevice calls queued on a device that never answers CAL_READ
//    (--silent-cal-read) delay only that device: another device's DescribeDevice and an
//    admin's flash write to it are answered as fast as without them (the latencies are
//    printed); the silent device's callers get an answer within the request deadline; one
//    uid's queued calls are capped (TooManyRequests).
// CALIB_SIM_CALIBD=PATH runs the same tests against another calibd build (e.g. main's, for
// the before figures).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <thread>

#include "session_driver.hpp"
#include "sim_harness.hpp"
#include "sim_store.hpp"

using namespace calib::simtest;

namespace {

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

std::string calibd_binary() {
  const char* other = std::getenv("CALIB_SIM_CALIBD");
  return other != nullptr && *other != '\0' ? std::string(other) : Binaries{}.calibd;
}

std::unique_ptr<Process> start_daemon(const TempDir& dir, const std::vector<std::string>& specs, const json& config,
                                      const std::string& log) {
  std::ofstream(dir / "calibd.json") << config.dump();
  std::vector<std::string> args = {"--socket", dir / "calibd.sock", "--db", dir / "calibd.db", "--no-discover",
                                   "--config", dir / "calibd.json"};
  for (const auto& s : specs) {
    args.push_back("--device");
    args.push_back(s);
  }
  return start_calibd_args(dir, std::move(args), log, calibd_binary());
}

std::vector<std::string> audit_rows(const TempDir& dir) {
  return query_rows(dir / "calibd.db", "SELECT old_generation, new_generation, error FROM flash_writes ORDER BY id");
}

// The mock's true calibration (device `index` of its truth file) in the calibctl solve shape.
json truth_solve(const TempDir& dir, std::size_t index = 0) {
  json truth = json::parse(read_file(dir.path / "truth.json"));
  if (truth.is_array()) truth = truth[index];
  return {{"model", "m9"},     {"method", "autocal"}, {"matrix", truth["matrix"]},   {"bias", truth["bias"]},
          {"g_mps2", 9.80665}, {"accepted", true},    {"rms_norm_error_after", 5e-4}};
}

// ---------------------------------------------------------------- finding 4

// Config of the lost-device tests: a 30 s verification window leaves time to kill the mock.
json lost_device_config(double return_wait_s) {
  return {{"log_level", "info"},
          {"device_return_wait_s", return_wait_s},
          {"session", {{"verify_s", 30.0}, {"verify_timeout_s", 60.0}}}};
}

// The mock (log mock-1.log) and a calibd with lost_device_config(`return_wait_s`) on it, once
// its device streams.
SimStation start_lost_device_station(const TempDir& dir, double return_wait_s, const std::string& calibd_log) {
  SimStation st;
  st.mock = start_mock_device(dir, {}, "mock-1.log");
  st.calibd = start_daemon(dir, {dir / "imu"}, lost_device_config(return_wait_s), calibd_log);
  st.serials = wait_devices(dir, 1);
  return st;
}

// Starts a detached writing session and drives it until its verification pose; the driver
// stays subscribed.
std::unique_ptr<InTestDriver> session_until_verifying(const TempDir& dir, const std::string& serial,
                                                      std::string& session) {
  const json r = start_detached_session(dir, {serial}, {{"write", true}});
  EXPECT_FALSE(r.contains("error")) << r.dump();
  session = r["parameters"].value("session", "");
  auto driver = std::make_unique<InTestDriver>(dir, session);
  EXPECT_TRUE(driver->subscribe());
  EXPECT_TRUE(driver->connect_rig());
  const bool verifying = driver->run([](const json& ev) { return ev.value("state", "") == "verifying"; }, 120.0);
  EXPECT_TRUE(verifying) << driver->tail();
  EXPECT_EQ(driver->seen.back().value("state", ""), "verifying") << driver->tail();
  return driver;
}

std::string message_of(const json& ev) {
  return ev.contains("message") && ev["message"].is_string() ? ev["message"].get<std::string>() : std::string();
}

bool saw_message(const InTestDriver& d, const std::string& needle) {
  for (const auto& ev : d.seen) {
    if (message_of(ev).find(needle) != std::string::npos) return true;
  }
  return false;
}

json final_outcome(const InTestDriver& d) {
  for (auto it = d.seen.rbegin(); it != d.seen.rend(); ++it) {
    if (it->value("type", "") == "device_done") return (*it)["outcome"];
  }
  return json();
}

TEST(FaultsSim, DeviceLostDuringVerificationGetsItsPreviousRecordBackOnReturn) {
  TempDir dir;
  auto [mock, calibd, serials] = start_lost_device_station(dir, 60.0, "calibd.log");
  ASSERT_EQ(serials.size(), 1U) << calibd->output();
  const std::string serial = serials[0];
  std::ofstream(dir / "good.json") << truth_solve(dir).dump();
  auto [rc, out] = run_calibctl(
      dir, {"write", "--socket", dir / "calibd.sock", serial, "--from", dir / "good.json", "--yes", "--no-verify"}, 30,
      "write-good.out");
  ASSERT_EQ(rc, 0) << out << calibd->output();
  ASSERT_EQ(device_calibration(dir, serial, "before")["generation"], 1);

  std::string session;
  auto driver = session_until_verifying(dir, serial, session);
  ASSERT_FALSE(session.empty());
  mock->kill(SIGKILL);  // gone mid-verification, generation 2 committed and unverified
  ASSERT_TRUE(driver->run([](const json& ev) { return message_of(ev).find("lost before") != std::string::npos; }, 20.0))
      << driver->tail() << calibd->output();
  EXPECT_TRUE(saw_message(*driver, "unverified generation 2 is active")) << driver->tail();
  const auto pending = query_rows(
      dir / "calibd.db", "SELECT serial, unverified_generation, previous_generation, session FROM pending_restores");
  ASSERT_EQ(pending.size(), 1U) << joined_rows(pending);
  EXPECT_EQ(pending[0], serial + "|2|1|" + session);

  // Back on the same pty, same flash (generation 2 active on it) and serial.
  mock = start_mock_device(dir, {}, "mock-2.log");
  ASSERT_TRUE(driver->run([](const json&) { return false; }, 30.0)) << driver->tail() << calibd->output();
  EXPECT_EQ(driver->seen.back().value("state", ""), "failed") << driver->tail();
  const json outcome = final_outcome(*driver);
  ASSERT_TRUE(outcome.is_object()) << driver->tail();
  EXPECT_TRUE(outcome["written"].get<bool>());
  EXPECT_FALSE(outcome["verified"].get<bool>());
  EXPECT_EQ(outcome["generation"], 1) << outcome.dump();
  EXPECT_NE(outcome["error"].get<std::string>().find("the previous calibration is active again (generation 1)"),
            std::string::npos)
      << outcome.dump();
  EXPECT_EQ(device_calibration(dir, serial, "after")["generation"], 1);

  const auto rows = audit_rows(dir);
  ASSERT_EQ(rows.size(), 4U) << joined_rows(rows);
  EXPECT_EQ(rows[1], "1|2|");  // the session's write, confirmed
  EXPECT_EQ(rows[2],
            "2|2|verify: device lost during the verification pose: unverified generation 2 active, restore pending "
            "(to generation 1)");
  EXPECT_EQ(rows[3], "2|1|restore at re-attach (revert): generation 1 active");
  EXPECT_TRUE(query_rows(dir / "calibd.db", "SELECT serial FROM pending_restores").empty());
  const auto stored = query_rows(dir / "calibd.db", "SELECT outcome FROM results WHERE session='" + session + "'");
  ASSERT_EQ(stored.size(), 1U);
  const json stored_outcome = json::parse(stored[0], nullptr, false);
  EXPECT_EQ(stored_outcome["generation"], 1) << stored[0];
  EXPECT_NE(calibd->output().find("restoring before anything else"), std::string::npos) << calibd->output();
}

TEST(FaultsSim, DeviceThatNeverReturnsIsRestoredAtItsNextAttachAfterARestart) {
  TempDir dir;
  auto [mock, calibd, serials] = start_lost_device_station(dir, 2.0, "calibd-1.log");
  ASSERT_EQ(serials.size(), 1U) << calibd->output();
  const std::string serial = serials[0];
  std::string session;
  auto driver = session_until_verifying(dir, serial, session);  // a fresh device: generation 1
  ASSERT_FALSE(session.empty());
  mock->kill(SIGKILL);
  ASSERT_TRUE(driver->run([](const json&) { return false; }, 30.0)) << driver->tail() << calibd->output();
  EXPECT_EQ(driver->seen.back().value("state", ""), "failed") << driver->tail();
  const json outcome = final_outcome(*driver);
  ASSERT_TRUE(outcome.is_object()) << driver->tail();
  EXPECT_EQ(outcome["generation"], 1) << outcome.dump();
  const std::string believed = "unverified generation 1 active, restore pending (to the empty state (no calibration))";
  EXPECT_NE(outcome["error"].get<std::string>().find(believed + ": the device did not return within 2 s"),
            std::string::npos)
      << outcome.dump();
  const auto pending =
      query_rows(dir / "calibd.db", "SELECT unverified_generation, previous_generation, text FROM pending_restores");
  ASSERT_EQ(pending.size(), 1U);
  EXPECT_EQ(pending[0], "1|NULL|" + believed);
  calibd->kill(SIGTERM);

  // The next daemon run: the device is back and gets the empty state before anything else.
  mock = start_mock_device(dir, {}, "mock-2.log");
  calibd = start_daemon(dir, {dir / "imu"}, lost_device_config(2.0), "calibd-2.log");
  ASSERT_TRUE(
      wait_for([&] { return query_rows(dir / "calibd.db", "SELECT serial FROM pending_restores").empty(); }, 15.0))
      << calibd->output();
  EXPECT_TRUE(device_calibration(dir, serial, "after").is_null());
  const auto rows = audit_rows(dir);
  ASSERT_EQ(rows.size(), 3U) << joined_rows(rows);
  EXPECT_EQ(rows[0], "NULL|1|");
  EXPECT_EQ(rows[1], "1|1|verify: device lost during the verification pose: " + believed);
  EXPECT_EQ(rows[2], "1|NULL|restore at re-attach (revert): the empty state (no calibration) active");
}

// A direct WriteCalibration: its reply waits for the device's return and reports the restore.
TEST(FaultsSim, ADirectWriteWhoseDeviceIsLostRepliesAfterTheRestore) {
  TempDir dir;
  auto [mock, calibd, serials] = start_lost_device_station(dir, 60.0, "calibd.log");
  ASSERT_EQ(serials.size(), 1U) << calibd->output();
  Varlink writer(dir / "calibd.sock");
  ASSERT_TRUE(writer.send("io.calibd.WriteCalibration", {{"device", serials[0]}, {"calibration", truth_solve(dir)}}));
  // Generation 1 confirmed: the 30 s verification pose runs.
  ASSERT_TRUE(wait_for([&] { return audit_rows(dir) == std::vector<std::string>{"NULL|1|"}; }, 15.0))
      << joined_rows(audit_rows(dir));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  mock->kill(SIGKILL);
  ASSERT_TRUE(
      wait_for([&] { return !query_rows(dir / "calibd.db", "SELECT serial FROM pending_restores").empty(); }, 10.0));
  EXPECT_FALSE(writer.receive(0.5)) << "the reply waits for the device";
  mock = start_mock_device(dir, {}, "mock-2.log");
  const auto reply = writer.receive(30.0);
  ASSERT_TRUE(reply) << calibd->output();
  EXPECT_EQ((*reply)["error"], "io.calibd.Timeout") << reply->dump();
  EXPECT_NE((*reply)["parameters"]["step"].get<std::string>().find(
                "device lost during the verification pose; the previous calibration is active again (the empty state"),
            std::string::npos)
      << reply->dump();
  EXPECT_TRUE(device_calibration(dir, serials[0], "after").is_null());
  const auto rows = audit_rows(dir);
  ASSERT_EQ(rows.size(), 3U) << joined_rows(rows);
  EXPECT_EQ(rows[2], "1|NULL|restore at re-attach (revert): the empty state (no calibration) active");
  EXPECT_TRUE(query_rows(dir / "calibd.db", "SELECT serial FROM pending_restores").empty());
}

// ---------------------------------------------------------------- finding 7

struct Timed {
  double seconds = 0.0;
  json reply;
};

Timed timed_call(const TempDir& dir, const std::string& method, const json& params, double timeout_s = 60.0) {
  Varlink v(dir / "calibd.sock");
  const auto t0 = Clock::now();
  Timed t;
  t.reply = v.call(method, params, timeout_s);
  t.seconds = seconds_since(t0);
  return t;
}

TEST(FaultsSim, ASilentDeviceDelaysOnlyItself) {
  TempDir dir;
  auto mock = start_mock_device(dir, {"--fixture", "2", "--fault-device", "1", "--silent-cal-read"}, "mock.log");
  auto calibd = start_daemon(dir, {dir / "imu0", dir / "imu1"}, {{"max_queued_requests_per_uid", 64}}, "calibd.log");
  auto serials = wait_devices(dir, 2);
  ASSERT_EQ(serials.size(), 2U) << calibd->output();
  const std::string& fast = serials[0];  // MOCK-7-0
  const std::string& silent = serials[1];
  ASSERT_EQ(silent, "MOCK-7-1");
  const json write = {{"device", fast}, {"calibration", truth_solve(dir, 0)}};

  const Timed describe_idle = timed_call(dir, "io.calibd.DescribeDevice", {{"id", fast}});
  ASSERT_FALSE(describe_idle.reply.contains("error")) << describe_idle.reply.dump();
  const Timed write_idle = timed_call(dir, "io.calibd.WriteCalibration", write);
  ASSERT_FALSE(write_idle.reply.contains("error")) << write_idle.reply.dump() << calibd->output();

  // 20 callers of the silent device, each on its own connection.
  std::vector<std::unique_ptr<Varlink>> queued;
  const auto sent = Clock::now();
  for (int i = 0; i < 20; ++i) {
    queued.push_back(std::make_unique<Varlink>(dir / "calibd.sock"));
    ASSERT_TRUE(queued.back()->send("io.calibd.DescribeDevice", {{"id", silent}}));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // the first read is in flight
  // All three at once, each on its own connection, while the silent device's queue is full.
  Timed describe_busy;
  Timed read_busy;
  Timed write_busy;
  {
    std::thread d([&] { describe_busy = timed_call(dir, "io.calibd.DescribeDevice", {{"id", fast}}); });
    std::thread r([&] { read_busy = timed_call(dir, "io.calibd.ReadCalibration", {{"device", fast}}); });
    std::thread w([&] { write_busy = timed_call(dir, "io.calibd.WriteCalibration", write); });
    d.join();
    r.join();
    w.join();
  }
  ASSERT_FALSE(describe_busy.reply.contains("error")) << describe_busy.reply.dump();
  ASSERT_FALSE(read_busy.reply.contains("error")) << read_busy.reply.dump();
  ASSERT_FALSE(write_busy.reply.contains("error")) << write_busy.reply.dump();

  int answered = 0;
  int queued_out = 0;
  double last_s = 0.0;
  for (auto& v : queued) {
    auto r = v->receive(30.0);
    ASSERT_TRUE(r) << "every caller of the silent device gets an answer";
    last_s = std::max(last_s, seconds_since(sent));
    if (r->contains("error")) {
      EXPECT_EQ((*r)["error"], "io.calibd.Timeout") << r->dump();
      EXPECT_EQ((*r)["parameters"]["step"], "queued") << r->dump();
      ++queued_out;
    } else {
      EXPECT_TRUE((*r)["parameters"]["calibration"].is_null()) << r->dump();  // the read timed out
      ++answered;
    }
  }
  std::printf(
      "[ figures ] other device while 20 DescribeDevice wait on the silent one: DescribeDevice %.3f s "
      "(idle %.3f s), ReadCalibration %.3f s, WriteCalibration %.3f s (idle %.3f s); silent device: %d read, "
      "%d answered Timeout(queued), last answer after %.2f s\n",
      describe_busy.seconds, describe_idle.seconds, read_busy.seconds, write_busy.seconds, write_idle.seconds, answered,
      queued_out, last_s);
  EXPECT_LT(describe_busy.seconds, 0.5);
  EXPECT_LT(read_busy.seconds, 0.5);
  EXPECT_LT(write_busy.seconds, write_idle.seconds + 1.5);
  EXPECT_EQ(answered + queued_out, 20);
  EXPECT_GE(queued_out, 10) << "past the 5 s deadline, queued calls are answered without a device round trip";
  EXPECT_LT(last_s, 7.5) << "the request deadline (5 s) plus the one read in flight (1 s)";
}

TEST(FaultsSim, QueuedDeviceRequestsOfOneUidAreCapped) {
  TempDir dir;
  auto mock = start_mock_device(dir, {"--silent-cal-read"}, "mock.log");
  auto calibd = start_daemon(dir, {dir / "imu"},
                             {{"max_queued_requests_per_uid", 4}, {"device_request_deadline_s", 3.0}}, "calibd.log");
  auto serials = wait_devices(dir, 1);
  ASSERT_EQ(serials.size(), 1U) << calibd->output();
  std::vector<std::unique_ptr<Varlink>> callers;
  for (int i = 0; i < 6; ++i) {
    callers.push_back(std::make_unique<Varlink>(dir / "calibd.sock"));
    ASSERT_TRUE(callers.back()->send("io.calibd.ReadCalibration", {{"device", serials[0]}}));
  }
  // The two past the cap are refused at once; the four others wait for the device.
  std::vector<std::optional<json>> replies(callers.size());
  const auto t0 = Clock::now();
  for (std::size_t i = 0; i < callers.size(); ++i) replies[i] = callers[i]->receive(0.1);
  int refused_at_once = 0;
  for (const auto& r : replies) refused_at_once += r && (*r)["error"] == "io.calibd.TooManyRequests" ? 1 : 0;
  EXPECT_EQ(refused_at_once, 2) << "within " << seconds_since(t0) << " s";
  int refused = 0;
  int timed_out = 0;
  for (std::size_t i = 0; i < callers.size(); ++i) {
    if (!replies[i]) replies[i] = callers[i]->receive(10.0);
    ASSERT_TRUE(replies[i]) << i;
    const json& r = *replies[i];
    if (r["error"] == "io.calibd.TooManyRequests") {
      EXPECT_EQ(r["parameters"]["limit"], 4) << r.dump();
      ++refused;
    } else {
      EXPECT_EQ(r["error"], "io.calibd.Timeout") << r.dump();
      ++timed_out;
    }
  }
  EXPECT_EQ(refused, 2);
  EXPECT_EQ(timed_out, 4);
  // Answered calls no longer count.
  const Timed again = timed_call(dir, "io.calibd.ReadCalibration", {{"device", serials[0]}}, 10.0);
  EXPECT_EQ(again.reply["error"], "io.calibd.Timeout") << again.reply.dump();
  EXPECT_EQ(again.reply["parameters"]["step"], "read") << again.reply.dump();
}

}  // namespace
