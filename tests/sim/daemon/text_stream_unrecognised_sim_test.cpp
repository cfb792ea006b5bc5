// SPDX-License-Identifier: MIT
// A text-stream port calibd cannot parse shows up in `calibctl devices` (and ListDevices'
// `unrecognised`) with the reason instead of only in the daemon log: one pty prints garbage
// text (no known layout: the reason quotes a line), one prints raw MPU6050 counts without
// units=counts (the reason hints at units=counts counts_per_g=16384). A third pty prints
// labelled samples and is attached as a device with its recognised layout named.
#include <gtest/gtest.h>

#include "sim_harness.hpp"
#include "text_pty.hpp"

using namespace calib::simtest;

namespace {

std::string reason_of(const json& list, const std::string& spec) {
  for (const auto& u : list) {
    if (u.value("spec", std::string()) == spec) return u.value("reason", std::string());
  }
  return {};
}

TEST(TextStreamUnrecognisedSim, UnparsablePortsAreListedWithTheReason) {
  TempDir dir;
  TextPty garbage("!!~~ hello from a sketch that prints nonsense ~~!!\r\n");
  TextPty counts("296,-442,17344\r\n");
  TextPty labelled("ax:0.01 ay:-0.02 az:1.00\r\n");
  ASSERT_FALSE(garbage.path().empty());
  const std::string g_spec = "text:" + garbage.path() + "?serial=TXT-GARBAGE";
  const std::string c_spec = "text:" + counts.path() + "?serial=TXT-COUNTS";
  const std::string l_spec = "text:" + labelled.path() + "?serial=TXT-LABELS";
  auto calibd = start_calibd(dir, {g_spec, c_spec, l_spec});
  json reply;
  const bool listed = wait_for(
      [&] {
        Varlink v(dir / "calibd.sock");
        if (!v.ok()) return false;
        reply = v.call("io.calibd.ListDevices", json::object())["parameters"];
        const json u = reply.value("unrecognised", json::array());
        return !reason_of(u, g_spec).empty() && !reason_of(u, c_spec).empty() && reply["devices"].size() == 1U;
      },
      15.0);
  ASSERT_TRUE(listed) << reply.dump(2) << calibd->output();
  const json u = reply["unrecognised"];
  const std::string g = reason_of(u, g_spec);
  EXPECT_NE(g.find("no parsable sample line"), std::string::npos) << g;
  EXPECT_NE(g.find("none in a known layout"), std::string::npos) << g;
  EXPECT_NE(g.find("hello from a sketch"), std::string::npos) << g;
  const std::string c = reason_of(u, c_spec);
  EXPECT_NE(c.find("units=counts"), std::string::npos) << c;
  EXPECT_NE(c.find("16384"), std::string::npos) << c;
  EXPECT_TRUE(reason_of(u, l_spec).empty());
  const json& dev = reply["devices"][0];
  EXPECT_EQ(dev["serial"], "TXT-LABELS");
  EXPECT_NE(dev["model"].get<std::string>().find("labelled"), std::string::npos) << dev.dump();

  auto [rc, out] = run_calibctl(dir, {"devices", "--socket", dir / "calibd.sock"}, 20, "devices.out");
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("unrecognised " + g_spec + ": "), std::string::npos) << out;
  EXPECT_NE(out.find("unrecognised " + c_spec + ": "), std::string::npos) << out;
  EXPECT_NE(out.find("units=counts"), std::string::npos) << out;
  std::printf("[ figures  ] calibctl devices:\n%s", out.c_str());
}

}  // namespace
