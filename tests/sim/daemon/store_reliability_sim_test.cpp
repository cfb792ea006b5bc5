// SPDX-License-Identifier: MIT
// The store under real faults, through the real binaries (mock_device on a pty, calibd on a
// Unix socket and an SQLite file in a temp dir), issue 13 findings 1, 2 and 11:
//  - disk full mid-session (RLIMIT_FSIZE lowered on the running calibd, SIGXFSZ ignored):
//    the session stops with store_failed and nothing is written to the device;
//  - the database deleted under a running daemon: calibd stops with a clear error;
//  - another process holding the write lock: no request waits more than the bounded busy
//    timeout, the session stops with store_failed;
//  - a damaged database: calibd refuses to start and names the recovery procedure;
//  - file rights: directory 0750, database and lock 0640;
//  - a second calibd on the same database (other socket, or the same one) exits 1 before
//    it touches the database or a device;
//  - progress events while a session waits: bytes stored per minute (figure printed).
#include <gtest/gtest.h>
#include <sqlite3.h>
#include <sys/resource.h>
#include <sys/stat.h>

#include <csignal>
#include <cstdio>

#include "session_driver.hpp"
#include "sim_harness.hpp"
#include "sim_store.hpp"

using namespace calib::simtest;

namespace {

std::unique_ptr<Process> start_daemon(const TempDir& dir, const std::string& socket, const std::string& db,
                                      const std::string& log) {
  return std::make_unique<Process>(
      std::vector<std::string>{Binaries{}.calibd, "--socket", socket, "--db", db, "--no-discover", "--device",
                               dir / "imu", "--log-level", "info"},
      dir / log);
}

unsigned mode_of(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 ? (st.st_mode & 07777) : 0U;
}

}  // namespace

TEST(StoreSim, DiskFullStopsTheSessionBeforeAnyFlashWrite) {
  std::signal(SIGXFSZ, SIG_IGN);  // inherited: calibd gets EFBIG instead of dying
  TempDir dir;
  auto [mock, calibd, serials] = start_one_device_station(dir);
  ASSERT_EQ(serials.size(), 1U) << calibd->output();
  auto started = start_detached_session(dir, serials, {{"write", true}});
  ASSERT_TRUE(started.contains("parameters")) << started.dump();
  InTestDriver drv(dir, started["parameters"]["session"].get<std::string>());
  ASSERT_TRUE(drv.connect_rig());
  ASSERT_TRUE(drv.subscribe());
  ASSERT_TRUE(drv.run([&](const json&) { return drv.pose_done >= 2; }, 60)) << drv.tail();

  // The disk is full from here on: no file of calibd may grow past 1 byte (the soft limit
  // only, so lifting it again needs no privilege).
  rlimit was{};
  ASSERT_EQ(::prlimit(calibd->pid(), RLIMIT_FSIZE, nullptr, &was), 0);
  const rlimit full{1, was.rlim_max};
  ASSERT_EQ(::prlimit(calibd->pid(), RLIMIT_FSIZE, &full, nullptr), 0);
  ASSERT_TRUE(drv.run([](const json&) { return false; }, 90)) << drv.tail();
  const json& last = drv.seen.back();
  EXPECT_EQ(last["type"], "finished");
  EXPECT_EQ(last["state"], "failed") << drv.tail();
  EXPECT_NE(last.value("message", "").find("store_failed"), std::string::npos) << last.dump();
  ASSERT_EQ(::prlimit(calibd->pid(), RLIMIT_FSIZE, &was, nullptr), 0);

  // Nothing reached the device, and the store holds no flash write.
  auto [rc, out] =
      run_calibctl(dir, {"device-info", "--socket", dir / "calibd.sock", serials[0], "--json"}, 20, "device-info.out");
  ASSERT_EQ(rc, 0) << out;
  EXPECT_TRUE(json::parse(out)["calibration"].is_null()) << out;
  calibd->kill(SIGTERM);
  EXPECT_TRUE(query_rows(dir / "calibd.db", "SELECT id FROM flash_writes").empty());
  EXPECT_NE(query_rows(dir / "calibd.db", "SELECT state FROM sessions"), std::vector<std::string>{"done"});
}

TEST(StoreSim, DeletedDatabaseStopsTheDaemonWithAClearError) {
  TempDir dir;
  auto mock = start_mock_device(dir, {}, "mock.log");
  auto calibd = start_calibd(dir, {dir / "imu"});
  ASSERT_EQ(wait_devices(dir, 1).size(), 1U) << calibd->output();
  for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(dir / ("calibd.db" + std::string(suffix)));
  EXPECT_EQ(calibd->wait(10), 1) << "calibd goes on without its database";
  EXPECT_NE(calibd->output().find("calibd.db was deleted while calibd was running"), std::string::npos)
      << calibd->output();
}

TEST(StoreSim, ALockHeldByAnotherProcessStallsNothingAndStopsTheSession) {
  TempDir dir;
  auto [mock, calibd, serials] = start_one_device_station(dir);
  ASSERT_EQ(serials.size(), 1U) << calibd->output();
  auto started = start_detached_session(dir, serials, json::object());
  ASSERT_TRUE(started.contains("parameters")) << started.dump();
  InTestDriver drv(dir, started["parameters"]["session"].get<std::string>());
  ASSERT_TRUE(drv.subscribe());
  ASSERT_TRUE(drv.run([](const json& ev) { return ev["type"] == "prompt"; }, 10)) << drv.tail();

  // Another process takes the write lock and keeps it for 3 s; the session's events keep coming.
  sqlite3* other = nullptr;
  ASSERT_EQ(sqlite3_open((dir / "calibd.db").c_str(), &other), SQLITE_OK);
  sqlite3_busy_timeout(other, 2000);
  ASSERT_EQ(sqlite3_exec(other, "BEGIN IMMEDIATE", nullptr, nullptr, nullptr), SQLITE_OK);
  double worst_s = 0.0;
  const auto until = Clock::now() + std::chrono::seconds(3);
  while (Clock::now() < until) {
    Varlink v(dir / "calibd.sock");
    const auto t0 = Clock::now();
    auto r = v.call("io.calibd.ListDevices", json::object(), 30);
    worst_s = std::max(worst_s, std::chrono::duration<double>(Clock::now() - t0).count());
    EXPECT_TRUE(r.contains("parameters")) << r.dump();
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  sqlite3_exec(other, "COMMIT", nullptr, nullptr, nullptr);
  sqlite3_close(other);
  std::printf("[ figure ] slowest ListDevices while another process held the lock: %.3f s\n", worst_s);
  // One failing write waits the busy timeout (200 ms); for a second after it the store gives
  // up at once, so stopping the session costs nothing more. Before: 2 s per write, 19 s seen.
  EXPECT_LT(worst_s, 1.0);
  ASSERT_TRUE(drv.run([](const json&) { return false; }, 10)) << drv.tail();
  EXPECT_EQ(drv.seen.back()["state"], "failed");
  EXPECT_NE(drv.seen.back().value("message", "").find("store_failed"), std::string::npos) << drv.tail();
}

TEST(StoreSim, DamagedDatabaseIsRefusedAtStart) {
  TempDir dir;
  auto mock = start_mock_device(dir, {}, "mock.log");
  {
    auto calibd = start_calibd(dir, {dir / "imu"});
    ASSERT_EQ(wait_devices(dir, 1).size(), 1U) << calibd->output();
    ASSERT_TRUE(start_detached_session(dir, wait_devices(dir, 1), json::object()).contains("parameters"));
    std::this_thread::sleep_for(std::chrono::seconds(1));
    calibd->kill(SIGTERM);  // a clean stop folds the WAL into the database file
  }
  const auto root = query_rows(dir / "calibd.db", "SELECT rootpage FROM sqlite_master WHERE name='events'");
  const auto page_size = query_rows(dir / "calibd.db", "PRAGMA page_size");
  ASSERT_EQ(root.size(), 1U);
  ASSERT_EQ(page_size.size(), 1U);
  {
    std::fstream f(dir / "calibd.db", std::ios::in | std::ios::out | std::ios::binary);
    f.seekp((std::stol(root[0]) - 1) * std::stol(page_size[0]));
    const std::string garbage(64, '\x5a');
    f.write(garbage.data(), static_cast<std::streamsize>(garbage.size()));
  }
  auto calibd = start_daemon(dir, dir / "calibd.sock", dir / "calibd.db", "calibd2.log");
  EXPECT_EQ(calibd->wait(10), 1) << "calibd starts on a damaged database";
  const std::string log = calibd->output();
  EXPECT_NE(log.find("is damaged"), std::string::npos) << log;
  EXPECT_NE(log.find("docs/operations.md"), std::string::npos) << log;
  EXPECT_FALSE(std::filesystem::exists(dir / "calibd.sock")) << "refused before it served anything";
}

TEST(StoreSim, StateFilesAreReadableByTheDaemonsUserAndGroupOnly) {
  TempDir dir;
  auto mock = start_mock_device(dir, {}, "mock.log");
  const std::string db = dir / "state/calibd/calibd.db";
  auto calibd = start_daemon(dir, dir / "calibd.sock", db, "calibd.log");
  ASSERT_TRUE(wait_for([&] { return Varlink(dir / "calibd.sock").ok(); }, 10)) << calibd->output();
  EXPECT_EQ(mode_of(dir / "state"), 0750U);
  EXPECT_EQ(mode_of(dir / "state/calibd"), 0750U);
  EXPECT_EQ(mode_of(db), 0640U);
  EXPECT_EQ(mode_of(db + ".lock"), 0640U);
  EXPECT_EQ(mode_of(db + "-wal"), 0640U);
}

TEST(StoreSim, SecondDaemonOnTheSameDatabaseIsRefusedBeforeTouchingAnything) {
  TempDir dir;
  auto mock = start_mock_device(dir, {}, "mock.log");
  auto first = start_calibd(dir, {dir / "imu"});
  auto serials = wait_devices(dir, 1);
  ASSERT_EQ(serials.size(), 1U) << first->output();
  auto started = start_detached_session(dir, serials, json::object());
  ASSERT_TRUE(started.contains("parameters")) << started.dump();
  const std::string id = started["parameters"]["session"];
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const auto events_before = query_rows(dir / "calibd.db", "SELECT COUNT(*) FROM events WHERE event LIKE '%restored%'");

  // Another socket, the same database and device.
  auto second = start_daemon(dir, dir / "other.sock", dir / "calibd.db", "second.log");
  EXPECT_EQ(second->wait(10), 1) << second->output();
  EXPECT_NE(second->output().find("is in use by another calibd (pid " + std::to_string(first->pid()) + ")"),
            std::string::npos)
      << second->output();
  EXPECT_FALSE(std::filesystem::exists(dir / "other.sock"));
  // The same socket too: refused for the database, before the socket is looked at.
  auto third = start_daemon(dir, dir / "calibd.sock", dir / "calibd.db", "third.log");
  EXPECT_EQ(third->wait(10), 1) << third->output();
  EXPECT_NE(third->output().find("is in use by another calibd"), std::string::npos) << third->output();

  // The first daemon's session went on undisturbed: nobody restored it, no sequence gaps.
  EXPECT_EQ(query_rows(dir / "calibd.db", "SELECT COUNT(*) FROM events WHERE event LIKE '%restored%'"), events_before);
  Varlink v(dir / "calibd.sock");
  auto list = v.call("io.calibd.ListDevices", json::object());
  ASSERT_EQ(list["parameters"]["devices"].size(), 1U) << list.dump();
  EXPECT_EQ(list["parameters"]["devices"][0]["stats"]["sequence_gaps"], 0) << list.dump();
  auto sessions = v.call("io.calibd.ListSessions", json::object());
  ASSERT_EQ(sessions["parameters"]["sessions"].size(), 1U);
  EXPECT_EQ(sessions["parameters"]["sessions"][0]["session"], id);
  EXPECT_NE(sessions["parameters"]["sessions"][0]["state"], "failed");
}

namespace {

struct WaitingFigures {
  double bytes_per_min = 0.0;
  double progress_rows_per_min = 0.0;
  double live_progress_per_min = 0.0;
};

// One device, one session waiting at an orientation no pose of the plan matches, for 10 s:
// what the store takes in per minute. `config` (may be empty) is calibd's --config.
WaitingFigures measure_waiting(const TempDir& dir, const std::string& config, const std::string& tag) {
  WaitingFigures f;
  std::vector<std::string> args = {Binaries{}.calibd, "--socket",      dir / "calibd.sock", "--db",
                                   dir / "calibd.db", "--no-discover", "--device",          dir / "imu"};
  if (!config.empty()) {
    args.push_back("--config");
    args.push_back(config);
  }
  Process calibd(args, dir / ("calibd-" + tag + ".log"));
  auto serials = wait_devices(dir, 1);
  EXPECT_EQ(serials.size(), 1U) << calibd.output();
  if (serials.empty()) return f;
  Rig rig(dir / "rig.sock");
  EXPECT_TRUE(rig.ok());
  rig.move({0.577, 0.577, 0.577}, 0.2);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  auto started = start_detached_session(dir, serials, json::object());
  EXPECT_TRUE(started.contains("parameters")) << started.dump();
  const std::string id = started["parameters"]["session"];
  InTestDriver drv(dir, id);
  EXPECT_TRUE(drv.subscribe());
  EXPECT_TRUE(drv.run([](const json& ev) { return ev["type"] == "retry"; }, 10)) << drv.tail();  // off_plan
  const std::string bytes_sql = "SELECT COALESCE(SUM(LENGTH(event)),0) FROM events WHERE session='" + id + "'";
  const std::string rows_sql =
      "SELECT COUNT(*) FROM events WHERE session='" + id + "' AND json_extract(event,'$.type')='progress'";
  const double b0 = std::stod(query_rows(dir / "calibd.db", bytes_sql).at(0));
  const int r0 = std::stoi(query_rows(dir / "calibd.db", rows_sql).at(0));
  const auto t0 = Clock::now();
  int live = 0;
  drv.run(
      [&](const json& ev) {
        live += ev["type"] == "progress" ? 1 : 0;
        return false;
      },
      10);
  const double b1 = std::stod(query_rows(dir / "calibd.db", bytes_sql).at(0));
  const int r1 = std::stoi(query_rows(dir / "calibd.db", rows_sql).at(0));
  const double minutes = std::chrono::duration<double>(Clock::now() - t0).count() / 60.0;
  f.bytes_per_min = (b1 - b0) / minutes;
  f.progress_rows_per_min = (r1 - r0) / minutes;
  f.live_progress_per_min = live / minutes;
  Varlink(dir / "calibd.sock").call("io.calibd.Abort", {{"session", id}});
  return f;
}

}  // namespace

TEST(StoreSim, ProgressEventsWhileASessionWaitsAreCoalesced) {
  TempDir dir;
  auto mock = start_mock_device(dir, {}, "mock.log");
  // Before: every progress event stored (what calibd did before coalescing).
  std::ofstream(dir / "keep-all.json") << R"({"stored_progress_interval_s": 0})";
  const auto before = measure_waiting(dir, dir / "keep-all.json", "before");
  const auto after = measure_waiting(dir, "", "after");
  std::printf(
      "[ figure ] waiting session, stored per minute: before %.0f bytes (%.0f progress rows), after %.0f bytes "
      "(%.0f progress rows); progress sent live %.0f / %.0f per minute\n",
      before.bytes_per_min, before.progress_rows_per_min, after.bytes_per_min, after.progress_rows_per_min,
      before.live_progress_per_min, after.live_progress_per_min);
  EXPECT_GT(after.live_progress_per_min, 120.0) << "subscribers still get every progress event";
  EXPECT_LE(after.progress_rows_per_min, 66.0) << "at most one stored progress row per second (+10 %)";
  EXPECT_LT(after.bytes_per_min, 0.5 * before.bytes_per_min);
}
