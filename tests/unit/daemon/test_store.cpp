// SPDX-License-Identifier: MIT
// Store: every table round-trips, and the data survives closing and reopening the file.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "calib/store/store.hpp"

using namespace calib;
using namespace calib::store;

namespace {
struct TempDir {
  std::filesystem::path path;
  TempDir() {
    char tmpl[] = "/tmp/calibd-store-XXXXXX";
    path = mkdtemp(tmpl);
  }
  ~TempDir() { std::filesystem::remove_all(path); }
};

SessionRow session_row(const std::string& id, double created) {
  SessionRow r;
  r.id = id;
  r.state = "waiting_still";
  r.options = {{"plan", "12"}, {"poses", nlohmann::json::array({{{"up", {0, 0, 1}}, {"label", "+Z up"}}})}};
  r.serials = {"S1", "S2"};
  r.ids = {"S1", "S2"};
  r.created_s = created;
  return r;
}
}  // namespace

TEST(Store, SessionsPosesEventsSurviveReopen) {
  TempDir dir;
  const std::string db = (dir.path / "calibd.db").string();
  solver::PoseWindow w;
  w.mean = Eigen::Vector3d(1.5, -2.25, 16384.125);
  w.cov = Eigen::Matrix3d::Identity() * 16.0;
  w.cov(0, 1) = w.cov(1, 0) = 0.5;
  w.n = 200;
  w.temp_c = std::numeric_limits<double>::quiet_NaN();
  w.t_start_s = 10.0;
  w.t_end_s = 12.0;
  w.gravity_dir = Eigen::Vector3d::UnitZ();
  {
    auto store = Store::open(db);
    ASSERT_TRUE(store) << store.error().message;
    ASSERT_TRUE((*store)->create_session(session_row("a", 100.0)));
    ASSERT_TRUE((*store)->create_session(session_row("b", 200.0)));
    ASSERT_TRUE((*store)->put_pose_window("a", "S1", 3, w));
    ASSERT_TRUE((*store)->put_pose_window("a", "S2", 3, w));
    ASSERT_TRUE((*store)->set_pose_status("a", 3, "done"));
    ASSERT_TRUE((*store)->set_pose_status("a", 4, "skipped"));
    for (std::uint64_t seq = 1; seq <= 5; ++seq) {
      ASSERT_TRUE((*store)->add_event("a", seq, {{"seq", seq}, {"type", "progress"}}));
    }
    ASSERT_TRUE((*store)->set_session_state("b", "done", 42.5));
    ASSERT_TRUE((*store)->put_result("b", "S2", {{"serial", "S2"}, {"written", true}}));
    ASSERT_TRUE((*store)->put_result("b", "S1", {{"serial", "S1"}, {"written", false}}));
    ASSERT_TRUE((*store)->add_flash_write({"b", "S1", 1000, 300.0, 4U, 5U, ""}));
    ASSERT_TRUE((*store)->add_flash_write({"", "S1", 0, 301.0, 5U, std::nullopt, "commit: NAK"}));
    ASSERT_TRUE((*store)->upsert_device({"S1", "S1", "calibd-wire", "v", "m", "1.0", "/dev/x"}, 1.0));
    ASSERT_TRUE((*store)->upsert_device({"S1", "S1", "calibd-wire", "v", "m", "1.1", "/dev/y"}, 2.0));
  }
  auto store = Store::open(db);
  ASSERT_TRUE(store);
  auto& s = **store;
  auto unfinished = s.unfinished_sessions();
  ASSERT_TRUE(unfinished);
  ASSERT_EQ(unfinished->size(), 1U);
  EXPECT_EQ((*unfinished)[0].id, "a");
  EXPECT_EQ((*unfinished)[0].serials, (std::vector<std::string>{"S1", "S2"}));
  EXPECT_EQ((*unfinished)[0].options["plan"], "12");

  auto windows = s.pose_windows("a");
  ASSERT_TRUE(windows);
  const auto& back = (*windows)["S2"][3];
  EXPECT_EQ(back.n, 200);
  EXPECT_EQ(back.mean, w.mean);
  EXPECT_EQ(back.cov, w.cov);
  EXPECT_TRUE(std::isnan(back.temp_c));
  ASSERT_TRUE(back.gravity_dir);
  EXPECT_EQ(*back.gravity_dir, Eigen::Vector3d::UnitZ());

  auto status = s.pose_status("a");
  ASSERT_TRUE(status);
  EXPECT_EQ((*status)[3], "done");
  EXPECT_EQ((*status)[4], "skipped");

  auto events = s.events("a", 2);
  ASSERT_TRUE(events);
  ASSERT_EQ(events->size(), 3U);
  EXPECT_EQ((*events)[0]["seq"], 3);
  EXPECT_EQ(*s.last_event_seq("a"), 5U);
  EXPECT_EQ(*s.last_event_seq("b"), 0U);

  auto all = s.sessions("", 10);
  ASSERT_TRUE(all);
  ASSERT_EQ(all->size(), 2U);
  EXPECT_EQ((*all)[0].id, "b");  // newest first
  ASSERT_TRUE((*all)[0].wall_s);
  EXPECT_DOUBLE_EQ(*(*all)[0].wall_s, 42.5);
  EXPECT_EQ(s.sessions("done", 10)->size(), 1U);

  auto results = s.results("b");
  ASSERT_TRUE(results);
  ASSERT_EQ(results->size(), 2U);
  EXPECT_EQ((*results)[0]["serial"], "S1");  // slot order

  auto writes = s.flash_writes("S1");
  ASSERT_TRUE(writes);
  ASSERT_EQ(writes->size(), 2U);
  EXPECT_EQ((*writes)[0].uid, 1000U);
  EXPECT_EQ((*writes)[0].old_generation, 4U);
  EXPECT_EQ((*writes)[0].new_generation, 5U);
  EXPECT_FALSE((*writes)[1].new_generation);
  EXPECT_EQ((*writes)[1].error, "commit: NAK");

  auto devices = s.devices();
  ASSERT_TRUE(devices);
  ASSERT_EQ(devices->size(), 1U);
  EXPECT_EQ((*devices)[0].firmware, "1.1");

  ASSERT_TRUE(s.delete_pose_windows("a", 3));
  EXPECT_TRUE(s.pose_windows("a")->empty());
}

TEST(Store, DuplicateSessionIsAnErrorAndLeavesNoHalfRow) {
  auto store = Store::open(":memory:");
  ASSERT_TRUE(store);
  ASSERT_TRUE((*store)->create_session(session_row("a", 1.0)));
  auto again = (*store)->create_session(session_row("a", 2.0));
  EXPECT_FALSE(again);
  EXPECT_EQ((*store)->sessions("", 10)->size(), 1U);
}

TEST(Store, OpenFailureIsAValue) {
  auto store = Store::open("/nonexistent-dir/x/y.db");
  ASSERT_FALSE(store);
  EXPECT_EQ(store.error().code, ErrorCode::kIo);
}

TEST(Store, ProgressEventsCoalesceAndTheLastSeqIsKept) {
  StoreOptions opt;
  opt.progress_interval_s = 60.0;
  auto store = Store::open(":memory:", opt);
  ASSERT_TRUE(store);
  auto& s = **store;
  ASSERT_TRUE(s.create_session(session_row("a", 1.0)));
  ASSERT_TRUE(s.add_event("a", 1, {{"seq", 1}, {"type", "prompt"}}));
  for (std::uint64_t seq = 2; seq <= 6; ++seq) ASSERT_TRUE(s.add_event("a", seq, {{"seq", seq}, {"type", "progress"}}));
  ASSERT_TRUE(s.add_event("a", 7, {{"seq", 7}, {"type", "retry"}}));
  ASSERT_TRUE(s.add_event("a", 8, {{"seq", 8}, {"type", "progress"}}));
  auto events = s.events("a", 0);
  ASSERT_TRUE(events);
  std::vector<int> seqs;
  for (const auto& e : *events) seqs.push_back(e["seq"].get<int>());
  EXPECT_EQ(seqs, (std::vector<int>{1, 6, 7, 8})) << "progress 2..5 were replaced by 6; a retry closes the row";
  EXPECT_EQ(*s.last_event_seq("a"), 8U);
}

TEST(Store, FlashWriteIsBegunThenCompletedAndAnInterruptedOneIsSettled) {
  auto store = Store::open(":memory:");
  ASSERT_TRUE(store);
  auto& s = **store;
  ASSERT_TRUE(s.create_session(session_row("a", 1.0)));
  ASSERT_TRUE(s.begin_flash_write("a", "S1", 1000, 10.0));
  ASSERT_TRUE(s.begin_flash_write("", "S2", 0, 11.0));
  ASSERT_EQ(s.flash_writes("S1")->size(), 1U);
  EXPECT_EQ((*s.flash_writes("S1"))[0].error, kFlashWriteInProgress);
  ASSERT_TRUE(s.add_flash_write({"a", "S1", 1000, 12.0, std::nullopt, 1U, ""}));         // completes the begun row
  ASSERT_TRUE(s.add_flash_write({"a", "S1", 1000, 13.0, 1U, std::nullopt, "restore"}));  // a new row
  auto w1 = s.flash_writes("S1");
  ASSERT_EQ(w1->size(), 2U);
  EXPECT_EQ((*w1)[0].new_generation, 1U);
  EXPECT_EQ((*w1)[0].error, "");
  EXPECT_EQ((*w1)[1].error, "restore");
  // S2's write never completed (the daemon died): settled at the next start.
  auto settled = s.settle_interrupted_flash_writes();
  ASSERT_TRUE(settled);
  EXPECT_EQ(*settled, 1);
  EXPECT_NE((*s.flash_writes("S2"))[0].error.find("interrupted"), std::string::npos);
  EXPECT_FALSE(s.halt_reason());
}

TEST(Store, ADeletedDatabaseFailsEveryWriteAndHalts) {
  TempDir dir;
  const std::string db = (dir.path / "calibd.db").string();
  auto store = Store::open(db);
  ASSERT_TRUE(store);
  auto& s = **store;
  ASSERT_TRUE(s.create_session(session_row("a", 1.0)));
  std::filesystem::remove(db);
  auto w = s.set_pose_status("a", 0, "done");
  ASSERT_FALSE(w);
  EXPECT_NE(w.error().message.find("was deleted"), std::string::npos) << w.error().message;
  ASSERT_TRUE(s.halt_reason());
  std::ofstream(db) << "";  // a new file at the path is not the database either
  EXPECT_FALSE(s.set_pose_status("a", 0, "done"));
}

TEST(Store, APendingRestoreSurvivesAReopenUntilCleared) {
  TempDir dir;
  const std::string db = (dir.path / "calibd.db").string();
  {
    auto store = Store::open(db);
    ASSERT_TRUE(store);
    ASSERT_TRUE((*store)->put_pending_restore({"S1", "a", 1000, 5.0, 2U, 1U, "unverified generation 2 active"}));
    ASSERT_TRUE((*store)->put_pending_restore({"S2", "", 0, 6.0, 1U, std::nullopt, "unverified generation 1 active"}));
    // A second loss of the same device replaces its row.
    ASSERT_TRUE((*store)->put_pending_restore({"S1", "b", 1000, 7.0, 3U, 1U, "unverified generation 3 active"}));
  }
  auto store = Store::open(db);
  ASSERT_TRUE(store);
  auto& s = **store;
  auto r1 = s.pending_restore("S1");
  ASSERT_TRUE(r1 && *r1);
  EXPECT_EQ((*r1)->session, "b");
  EXPECT_EQ((*r1)->unverified_generation, 3U);
  EXPECT_EQ((*r1)->previous_generation, 1U);
  EXPECT_EQ((*r1)->text, "unverified generation 3 active");
  auto r2 = s.pending_restore("S2");
  ASSERT_TRUE(r2 && *r2);
  EXPECT_TRUE((*r2)->session.empty());
  EXPECT_FALSE((*r2)->previous_generation);
  ASSERT_TRUE(s.clear_pending_restore("S1"));
  auto gone = s.pending_restore("S1");
  ASSERT_TRUE(gone);
  EXPECT_FALSE(*gone);
  EXPECT_FALSE(s.halt_reason());
  // Not recorded: the daemon must stop (the device applies a record nobody will restore).
  std::filesystem::remove(db);
  EXPECT_FALSE(s.put_pending_restore({"S3", "", 0, 8.0, 1U, std::nullopt, "unverified generation 1 active"}));
  ASSERT_TRUE(s.halt_reason());
}

TEST(Store, ADamagedFileIsRefusedAtOpen) {
  TempDir dir;
  const std::string db = (dir.path / "calibd.db").string();
  std::ofstream(db) << std::string(8192, 'x');
  auto store = Store::open(db);
  ASSERT_FALSE(store);
  EXPECT_EQ(store.error().code, ErrorCode::kCorrupt);
  EXPECT_NE(store.error().message.find("docs/operations.md"), std::string::npos) << store.error().message;
}

TEST(Store, PoseSamplesRoundTripAndGoWithARedonePose) {
  auto store = Store::open(":memory:");
  ASSERT_TRUE(store);
  ASSERT_TRUE((*store)->create_session(session_row("a", 1.0)));
  const nlohmann::json rows = {{1000, 1, -2, 16384, 24.5}, {2000, 3, -4, 16383, nullptr}};
  ASSERT_TRUE((*store)->put_pose_samples("a", "S1", 3, rows));
  ASSERT_TRUE((*store)->put_pose_samples("a", "S1", 4, rows));
  auto got = (*store)->pose_samples("a");
  ASSERT_TRUE(got);
  EXPECT_EQ((*got)["S1"][3], rows);
  EXPECT_EQ((*got)["S1"].size(), 2U);
  ASSERT_TRUE((*store)->delete_pose_windows("a", 3));
  got = (*store)->pose_samples("a");
  ASSERT_TRUE(got);
  EXPECT_FALSE((*got)["S1"].contains(3));
  EXPECT_TRUE((*got)["S1"].contains(4));
}
