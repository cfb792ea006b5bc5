// SPDX-License-Identifier: MIT
// DeviceHistory from the store: a device's sessions (oldest first, its own outcome in each,
// other devices' sessions left out, at most `limit`), its flash writes, by id or serial, and
// an unknown device is "not found" (nullopt), never an empty history.
#include <gtest/gtest.h>

#include "calib/store/store.hpp"
#include "history_methods.hpp"

using namespace calib;
using nlohmann::json;

namespace {

store::SessionRow row(const std::string& id, double created, std::vector<std::string> serials) {
  store::SessionRow r;
  r.id = id;
  r.state = "done";
  r.options = {{"plan", "6"}, {"model", "m9"}, {"method", "autocal"}, {"uid", 1000}, {"g_mps2", 9.81}};
  r.serials = serials;
  r.ids = serials;
  r.created_s = created;
  return r;
}

}  // namespace

TEST(DeviceHistory, SessionsOldestFirstWithTheDevicesOutcomeAndItsFlashWrites) {
  auto st = store::Store::open(":memory:");
  ASSERT_TRUE(st);
  store::Store& s = **st;
  ASSERT_TRUE(s.upsert_device({"S1", "S1", "calibd-wire", "v", "m", "1.0", "pty"}, 1.0));
  ASSERT_TRUE(s.create_session(row("second", 200.0, {"S2", "S1"})));
  ASSERT_TRUE(s.create_session(row("first", 100.0, {"S1"})));
  ASSERT_TRUE(s.create_session(row("other", 150.0, {"S2"})));
  ASSERT_TRUE(s.put_result("second", "S1", {{"id", "S1"}, {"serial", "S1"}, {"generation", 3}}));
  ASSERT_TRUE(s.put_result("second", "S2", {{"id", "S2"}, {"serial", "S2"}, {"generation", 9}}));
  ASSERT_TRUE(s.add_flash_write({"second", "S1", 0, 210.0, 2, 3, ""}));
  ASSERT_TRUE(s.add_flash_write({"", "S1", 1000, 220.0, 3, std::nullopt, "verify failed"}));
  ASSERT_TRUE(s.add_flash_write({"other", "S2", 0, 160.0, 8, 9, ""}));

  auto h = service::device_history(s, nullptr, "S1", 1000);
  ASSERT_TRUE(h);
  ASSERT_TRUE(*h);
  const json& j = **h;
  EXPECT_EQ(j["device"], "S1");
  EXPECT_EQ(j["serial"], "S1");
  ASSERT_EQ(j["sessions"].size(), 2U) << j.dump();
  EXPECT_EQ(j["sessions"][0]["session"], "first");
  EXPECT_TRUE(j["sessions"][0]["outcome"].is_null());
  EXPECT_EQ(j["sessions"][1]["session"], "second");
  EXPECT_EQ(j["sessions"][1]["outcome"]["generation"], 3);  // S1's outcome, not S2's
  EXPECT_EQ(j["sessions"][1]["model"], "m9");
  EXPECT_EQ(j["sessions"][1]["owner_uid"], 1000);
  ASSERT_EQ(j["flash_writes"].size(), 2U);
  EXPECT_EQ(j["flash_writes"][0]["session"], "second");
  EXPECT_EQ(j["flash_writes"][0]["old_generation"], 2);
  EXPECT_EQ(j["flash_writes"][0]["new_generation"], 3);
  EXPECT_TRUE(j["flash_writes"][0]["error"].is_null());
  EXPECT_TRUE(j["flash_writes"][1]["session"].is_null());  // a direct WriteCalibration
  EXPECT_TRUE(j["flash_writes"][1]["new_generation"].is_null());
  EXPECT_EQ(j["flash_writes"][1]["error"], "verify failed");

  // limit keeps the newest sessions.
  auto newest = service::device_history(s, nullptr, "S1", 1);
  ASSERT_TRUE(newest && *newest);
  ASSERT_EQ((**newest)["sessions"].size(), 1U);
  EXPECT_EQ((**newest)["sessions"][0]["session"], "second");

  // A device only the sessions know (never upserted) is found through them.
  auto s2 = service::device_history(s, nullptr, "S2", 1000);
  ASSERT_TRUE(s2 && *s2);
  EXPECT_EQ((**s2)["sessions"].size(), 2U);
  EXPECT_EQ((**s2)["flash_writes"].size(), 1U);

  auto unknown = service::device_history(s, nullptr, "NOPE", 1000);
  ASSERT_TRUE(unknown);
  EXPECT_FALSE(*unknown);
}
