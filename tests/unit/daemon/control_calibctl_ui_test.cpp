// SPDX-License-Identifier: MIT
// Unit tests of calibctl's pure UI pieces: pose picture, progress bar, outcome table,
// --plan / --rig parsing, the write-consent rule, and the event printer's plain mode.
#include <gtest/gtest.h>

#include <cstdio>

#include "daemon_rig.hpp"
#include "ui_args.hpp"
#include "ui_events.hpp"
#include "ui_render.hpp"

namespace calib::calibctl {
namespace {

using nlohmann::json;

TEST(PosePicture, FaceUpAndLeanFollowTheTargetDirection) {
  const std::string z = render_pose_picture({0, 0, 1}, "+Z up", 0, 6);
  EXPECT_NE(z.find("Pose 1 of 6: +Z up"), std::string::npos);
  EXPECT_NE(z.find("▲  UP"), std::string::npos);
  EXPECT_NE(z.find("+Z face up"), std::string::npos);
  EXPECT_NE(z.find("level"), std::string::npos);
  const std::string xd = render_pose_picture({-1, 0, 0}, "X down", 3, 6);
  EXPECT_NE(xd.find("-X face up"), std::string::npos);
  // An edge pose: 45° between -Z and +Y; the major axis is the first of equals (Y here).
  const std::string edge = render_pose_picture({0, 0.7071, -0.7071}, "edge", 7, 18);
  EXPECT_NE(edge.find("tilted toward"), std::string::npos);
  EXPECT_NE(edge.find("45°"), std::string::npos);
  // Non-unit input is normalised.
  EXPECT_NE(render_pose_picture({0, 0, 9.8}, "+Z up", 0, 6).find("[+0.000 +0.000 +1.000]"), std::string::npos);
}

TEST(ProgressBar, ClampsAndFills) {
  EXPECT_EQ(render_bar(0.0, 4), "[░░░░]   0%");
  EXPECT_EQ(render_bar(0.5, 4), "[██░░]  50%");
  EXPECT_EQ(render_bar(2.0, 4), "[████] 100%");
  EXPECT_EQ(render_bar(std::nan(""), 4), "[░░░░]   0%");
}

TEST(OutcomeTable, ShowsParametersWithSigmaVerdictAndError) {
  json o{{"id", "d1"},
         {"serial", "S1"},
         {"written", false},
         {"verified", false},
         {"generation", nullptr},
         {"error", "flash write failed at commit"},
         {"result",
          {{"model", "m9"},
           {"method", "mle"},
           {"matrix", {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}},
           {"matrix_std", {{0.01, 0, 0}, {0, 0.01, 0}, {0, 0, 0.01}}},
           {"bias", {1, 2, 3}},
           {"bias_std", {0.5, 0.5, 0.5}},
           {"accepted", false},
           {"reasons", {{{"code", "residual_rms_high"}, {"detail", "0.02 > 0.01"}}}}}}};
  const std::string t = render_outcome(o);
  EXPECT_NE(t.find("± 1.0e-02"), std::string::npos) << t;
  EXPECT_NE(t.find("REJECTED"), std::string::npos);
  EXPECT_NE(t.find("residual_rms_high"), std::string::npos);
  EXPECT_NE(t.find("ERROR: flash write failed at commit"), std::string::npos);
  EXPECT_NE(render_outcome({{"id", "d2"}}).find("no result"), std::string::npos);
}

TEST(PlanArgument, StandardPlansAndFiles) {
  EXPECT_EQ(parse_plan_argument("12").value(), json({{"plan", "12"}}));
  EXPECT_FALSE(parse_plan_argument("7"));  // not a plan and no such file
  auto j = parse_plan_text(R"([{"gravity":[0,0,2],"label":"+Z up"},{"gravity":[1,1,0]}])");
  ASSERT_TRUE(j) << j.error().message;
  EXPECT_EQ((*j)["plan"], "custom");
  EXPECT_EQ((*j)["poses"][0]["gravity"], json({0.0, 0.0, 1.0}));
  EXPECT_EQ((*j)["poses"][1]["label"], "pose 2");
  EXPECT_NEAR((*j)["poses"][1]["gravity"][0].get<double>(), std::sqrt(0.5), 1e-12);
  auto text = parse_plan_text("# x y z label\n0 0 1 +Z up\n\n-1 0 0 X down  \n");
  ASSERT_TRUE(text);
  EXPECT_EQ((*text)["poses"].size(), 2u);
  EXPECT_EQ((*text)["poses"][1]["label"], "X down");
  EXPECT_FALSE(parse_plan_text("0 0\n"));
  EXPECT_FALSE(parse_plan_text("0 0 0 zero\n"));
  EXPECT_FALSE(parse_plan_text(R"({"poses":[{"gravity":[1,"a",0]}]})"));
  EXPECT_FALSE(parse_plan_text("[]"));
}

TEST(RigSpec, OnlyUnixPaths) {
  EXPECT_EQ(parse_rig_spec("unix:/tmp/rig.sock").value(), "/tmp/rig.sock");
  EXPECT_FALSE(parse_rig_spec("/tmp/rig.sock"));
  EXPECT_FALSE(parse_rig_spec("unix:"));
  EXPECT_FALSE(parse_rig_spec("tcp:1.2.3.4:5"));
}

TEST(WriteConsent, YesTtyAndNoTty) {
  int asked = 0;
  auto ask = [&](const std::string&) {
    ++asked;
    return std::string("y\n");
  };
  auto no = [&](const std::string&) {
    ++asked;
    return std::string("");
  };
  EXPECT_EQ(confirm_write(true, false, "q", ask), WriteConsent::kGranted);
  EXPECT_EQ(confirm_write(false, false, "q", ask), WriteConsent::kNoTty);
  EXPECT_EQ(asked, 0);
  EXPECT_EQ(confirm_write(false, true, "q", ask), WriteConsent::kGranted);
  EXPECT_EQ(confirm_write(false, true, "q", no), WriteConsent::kDeclined);
  EXPECT_EQ(asked, 2);
}

TEST(RigMove, DurationScalesWithAngle) {
  EXPECT_DOUBLE_EQ(rig_move_duration_s(90, 90, 0.2), 1.0);
  EXPECT_DOUBLE_EQ(rig_move_duration_s(1, 90, 0.2), 0.2);
  EXPECT_DOUBLE_EQ(rig_move_duration_s(180, 0, 0.5), 0.5);
}

TEST(EventPrinter, PlainModeRateLimitsProgressAndExplainsRetries) {
  char* buf = nullptr;
  size_t len = 0;
  FILE* mem = ::open_memstream(&buf, &len);
  ASSERT_NE(mem, nullptr);
  {
    EventPrinter p(mem, /*tty=*/false);
    json prompt{{"pose_index", 0},
                {"pose_count", 6},
                {"target_gravity", {0, 0, 1}},
                {"label", "+Z up"},
                {"pending", {0, 1, 2, 3, 4, 5}},
                {"stillness", 0.0},
                {"progress", 0.0}};
    p.on_event({{"type", "prompt"}, {"state", "waiting_still"}, {"prompt", prompt}});
    for (int i = 1; i <= 100; ++i) {
      prompt["stillness"] = i / 100.0;
      p.on_event({{"type", "progress"}, {"state", "waiting_still"}, {"prompt", prompt}});
    }
    p.on_event(
        {{"type", "retry"},
         {"state", "collecting"},
         {"retry",
          {{"reason", "moved_during_collection"}, {"detail", "the fixture moved during collection; hold it still"}}}});
    p.on_event({{"type", "retry"}, {"state", "waiting_still"}, {"retry", {{"reason", "too_noisy"}}}});
    p.on_event({{"type", "device_done"}, {"device", "d1"}, {"outcome", {{"id", "d1"}, {"error", nullptr}}}});
    EXPECT_EQ(p.outcomes().size(), 1u);
  }
  std::fclose(mem);
  const std::string out(buf, len);
  std::free(buf);
  std::size_t bars = 0;
  for (std::size_t pos = 0; (pos = out.find("still [", pos)) != std::string::npos; ++pos) ++bars;
  EXPECT_GE(bars, 4u);
  EXPECT_LE(bars, 6u) << "plain mode must not print a line per progress event";
  EXPECT_EQ(out.find('\r'), std::string::npos) << "no in-place redraw without a tty";
  // The daemon's detail alone (not the generic description too); the description without one.
  EXPECT_NE(out.find("retry: the fixture moved during collection; hold it still\n"), std::string::npos) << out;
  EXPECT_EQ(out.find("the fixture moved while collecting"), std::string::npos) << out;
  EXPECT_NE(out.find("retry: still, but vibrating"), std::string::npos) << out;
  EXPECT_NE(out.find("any pending pose is accepted: 6 left"), std::string::npos);
}

// Issue 13, finding 9: nothing a device or the daemon sends can act on the operator's terminal.
TEST(TerminalSafe, ControlsBecomeVisibleEscapesAndPrintableUtf8Stays) {
  EXPECT_EQ(terminal_safe("MOCK-IMU-1 ✓ Gerät"), "MOCK-IMU-1 ✓ Gerät");
  EXPECT_EQ(terminal_safe("\x1B[2J\x07model\nx\r\t\x7F"), "\\x1B[2J\\x07model\\x0Ax\\x0D\\x09\\x7F");
  EXPECT_EQ(terminal_safe("a\xC2\x9B"
                          "1m\xE2\x80\xAE"
                          "b\xFF"),
            "a\\u{009B}1m\\u{202E}b\\xFF");
}

TEST(TerminalSafe, EventLinesAndOutcomeTablesCarryNoRawControlBytes) {
  char* buf = nullptr;
  size_t len = 0;
  FILE* mem = ::open_memstream(&buf, &len);
  ASSERT_NE(mem, nullptr);
  {
    EventPrinter p(mem, /*tty=*/false);
    p.on_event({{"type", "device_paused"}, {"state", "paused"}, {"device", "calibd-wire:\x1B]0;pwned\x07"}});
    p.on_event({{"type", "log"}, {"state", "collecting"}, {"message", "line one\nline two \x1B[2J"}});
    p.on_event({{"type", "device_done"},
                {"device", "d1"},
                {"outcome", {{"id", "d1\x1B[31m"}, {"error", "write: \x07 refused\n"}}}});
  }
  std::fclose(mem);
  std::string out(buf, len);
  std::free(buf);
  out += render_outcome({{"id", "d\x1B[2J"}, {"serial", "S\n1"}, {"error", "bad\x07"}});
  for (unsigned char c : out) EXPECT_TRUE(c >= 0x20 || c == '\n') << "raw control byte " << int(c) << " in " << out;
  EXPECT_NE(out.find("calibd-wire:\\x1B]0;pwned\\x07 paused"), std::string::npos) << out;
  EXPECT_NE(out.find("line one\\x0Aline two"), std::string::npos) << out;
  EXPECT_NE(out.find("Device d\\x1B[2J (serial S\\x0A1)"), std::string::npos) << out;
}

}  // namespace
}  // namespace calib::calibctl
