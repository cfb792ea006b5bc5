// SPDX-License-Identifier: MIT
// The flash commit flow through the real binaries (mock_device, calibd, calibctl): for a
// failure at every step — stage (--nak-writes), readback, commit, confirm, calibrated output
// (--fail-cal-step) and the verification pose (a matrix a tenth of the true scale, or a
// device that applies its record wrongly) — `calibctl write` / `calibrate --write` exit
// non-zero, `device-info` shows exactly the calibration that was active before (none on a
// fresh device), and the store's flash audit trail says what happened.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <cstdio>

#include "sim_harness.hpp"

using namespace calib::simtest;

namespace {

// A calibctl-solve-shaped calibration from the mock's truth, its matrix scaled by `scale`.
std::string write_solve_file(const TempDir& dir, double scale, const std::string& name) {
  const json truth = json::parse(read_file(dir.path / "truth.json"));
  json m = truth["matrix"];
  for (auto& row : m) {
    for (auto& v : row) v = v.get<double>() * scale;
  }
  const json solve = {
      {"model", "m9"},    {"method", "autocal"},         {"matrix", m}, {"bias", truth["bias"]}, {"g_mps2", 9.80665},
      {"accepted", true}, {"rms_norm_error_after", 5e-4}};
  std::ofstream(dir / name) << solve.dump();
  return dir / name;
}

struct AuditRow {
  std::optional<int> old_generation;
  std::optional<int> new_generation;
  std::string text;
};

std::vector<AuditRow> audit_trail(const TempDir& dir) {
  std::vector<AuditRow> rows;
  sqlite3* db = nullptr;
  if (sqlite3_open_v2((dir / "calibd.db").c_str(), &db, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) return rows;
  sqlite3_busy_timeout(db, 2000);
  sqlite3_stmt* st = nullptr;
  sqlite3_prepare_v2(db, "SELECT old_generation, new_generation, error FROM flash_writes ORDER BY rowid", -1, &st,
                     nullptr);
  while (st != nullptr && sqlite3_step(st) == SQLITE_ROW) {
    AuditRow r;
    if (sqlite3_column_type(st, 0) != SQLITE_NULL) r.old_generation = sqlite3_column_int(st, 0);
    if (sqlite3_column_type(st, 1) != SQLITE_NULL) r.new_generation = sqlite3_column_int(st, 1);
    if (const auto* t = sqlite3_column_text(st, 2)) r.text = reinterpret_cast<const char*>(t);
    rows.push_back(r);
  }
  sqlite3_finalize(st);
  sqlite3_close(db);
  return rows;
}

std::string dump(const std::vector<AuditRow>& rows) {
  std::string s;
  for (const auto& r : rows) {
    s += (r.old_generation ? std::to_string(*r.old_generation) : "none") + " -> " +
         (r.new_generation ? std::to_string(*r.new_generation) : "none") + " '" + r.text + "'\n";
  }
  return s;
}

std::pair<int, std::string> calibctl_write(const TempDir& dir, const std::string& serial, const std::string& file,
                                           const std::string& tag) {
  return run_calibctl(dir, {"write", "--socket", dir / "calibd.sock", serial, "--from", file, "--yes"}, 60,
                      "write-" + tag + ".out");
}

struct Step {
  std::string name;               // audit step
  std::vector<std::string> mock;  // mock_device fault options
  double scale = 1.0;             // matrix scale of the written calibration
  bool restores = false;          // the record was committed and must be removed again
};

const std::vector<Step> kSteps = {
    {"stage", {"--nak-writes"}, 1.0, false},
    {"readback", {"--fail-cal-step", "readback"}, 1.0, false},
    {"commit", {"--fail-cal-step", "commit"}, 1.0, false},
    {"confirm", {"--fail-cal-step", "confirm"}, 1.0, true},
    {"output", {"--fail-cal-step", "output"}, 1.0, true},
    {"verify", {}, 0.1, true},
};

// One failing write on a device whose active calibration is `before`: non-zero exit, the
// same calibration afterwards, two audit rows when a record had been committed, else one.
void expect_failed_write_keeps(const TempDir& dir, const std::string& serial, const Step& step, const json& before,
                               const std::string& tag) {
  const std::size_t rows_before = audit_trail(dir).size();
  const auto file = write_solve_file(dir, step.scale, "solve-" + tag + ".json");
  auto [rc, out] = calibctl_write(dir, serial, file, tag);
  EXPECT_NE(rc, 0) << tag << ": " << out;
  EXPECT_EQ(out.find("?"), std::string::npos) << tag << ": " << out;
  if (step.name == "verify") {
    EXPECT_NE(out.find("exceeds the tolerance ±0."), std::string::npos) << out;
  } else {
    EXPECT_NE(out.find("failed at " + step.name), std::string::npos) << tag << ": " << out;
  }
  EXPECT_EQ(device_calibration(dir, serial, tag), before) << tag;
  const auto rows = audit_trail(dir);
  ASSERT_EQ(rows.size(), rows_before + (step.restores ? 2U : 1U)) << tag << "\n" << dump(rows);
  const auto& attempt = rows[rows_before];
  const std::optional<int> before_gen =
      before.is_object() ? std::optional<int>(before["generation"].get<int>()) : std::nullopt;
  EXPECT_EQ(attempt.old_generation, before_gen) << tag;
  if (step.restores) {
    const auto& restore = rows.back();
    EXPECT_EQ(restore.old_generation, attempt.new_generation) << tag << "\n" << dump(rows);
    EXPECT_EQ(restore.new_generation, before_gen) << tag << "\n" << dump(rows);
    EXPECT_EQ(restore.text.rfind("restore after " + step.name + " failure (revert)", 0), 0U) << restore.text;
  } else {
    EXPECT_EQ(attempt.text.rfind(step.name + ":", 0), 0U) << attempt.text;
    EXPECT_FALSE(attempt.new_generation) << tag;
  }
}

}  // namespace

TEST(FlashCommitSim, EveryFailingStepLeavesTheEmptyStateOnAFreshDevice) {
  TempDir dir;
  auto calibd = start_calibd(dir, {dir / "imu"});
  for (const auto& step : kSteps) {
    auto mock = start_mock_device_on_flash(dir, "flash-" + step.name + ".bin", step.mock, "mock-" + step.name + ".log");
    auto serials = wait_devices(dir, 1);
    ASSERT_EQ(serials.size(), 1U) << calibd->output();
    expect_failed_write_keeps(dir, serials[0], step, json(nullptr), "fresh-" + step.name);
    mock->kill(SIGTERM);
    wait_for([&] { return wait_devices(dir, 1, 0.1).empty(); }, 10.0);
  }
}

TEST(FlashCommitSim, EveryFailingStepLeavesThePreviousGeneration) {
  TempDir dir;
  auto calibd = start_calibd(dir, {dir / "imu"});
  std::string serial;
  {
    auto mock = start_mock_device_on_flash(dir, "flash.bin", {}, "mock-good.log");
    auto serials = wait_devices(dir, 1);
    ASSERT_EQ(serials.size(), 1U) << calibd->output();
    serial = serials[0];
    auto [rc, out] = calibctl_write(dir, serial, write_solve_file(dir, 1.0, "good.json"), "good");
    ASSERT_EQ(rc, 0) << out << calibd->output();
    mock->kill(SIGTERM);
    wait_for([&] { return wait_devices(dir, 1, 0.1).empty(); }, 10.0);
  }
  for (const auto& step : kSteps) {
    auto mock = start_mock_device_on_flash(dir, "flash.bin", step.mock, "mock-" + step.name + ".log");
    ASSERT_EQ(wait_devices(dir, 1).size(), 1U) << calibd->output();
    const json before = device_calibration(dir, serial, "before-" + step.name);
    ASSERT_TRUE(before.is_object());
    EXPECT_EQ(before["generation"], 1);
    expect_failed_write_keeps(dir, serial, step, before, "kept-" + step.name);
    mock->kill(SIGTERM);
    wait_for([&] { return wait_devices(dir, 1, 0.1).empty(); }, 10.0);
  }
}

TEST(FlashCommitSim, CalibrateWriteWithAFailedVerificationKeepsThePreviousState) {
  TempDir dir;
  auto mock = start_mock_device_on_flash(dir, "flash.bin", {"--fail-cal-step", "apply"}, "mock.log");
  auto calibd = start_calibd(dir, {dir / "imu"});
  auto serials = wait_devices(dir, 1);
  ASSERT_EQ(serials.size(), 1U) << calibd->output();
  const CalibrateRun run = run_rig_calibration(dir, serials[0], {"--write", "--yes"});
  EXPECT_NE(run.rc, 0) << run.out;
  ASSERT_TRUE(run.result.contains("devices")) << run.out;
  const json& d = run.result["devices"][0];
  EXPECT_TRUE(d["written"].get<bool>());
  EXPECT_FALSE(d["verified"].get<bool>());
  EXPECT_TRUE(d["generation"].is_null()) << d.dump();
  ASSERT_TRUE(d["error"].is_string());
  EXPECT_NE(d["error"].get<std::string>().find("exceeds the tolerance"), std::string::npos) << d["error"];
  EXPECT_TRUE(device_calibration(dir, serials[0], "after").is_null());
  const auto rows = audit_trail(dir);
  ASSERT_EQ(rows.size(), 2U) << dump(rows);
  EXPECT_EQ(rows[0].new_generation, 1);
  EXPECT_EQ(rows[1].text.rfind("restore after verify failure (revert)", 0), 0U) << rows[1].text;
  EXPECT_FALSE(rows[1].new_generation);
}
