// SPDX-License-Identifier: MIT
// Device specs that can never work (issue 12 finding 5), through the real calibd and calibctl:
// a text: spec with units=count (no such unit) and one without serial= are refused once at
// start with their reasons — in the daemon log, in ListDevices.refused and in `calibctl
// devices` — and never retried, while a spec whose port does not exist yet keeps being
// retried (docs/operations.md "Device specs").
#include <gtest/gtest.h>

#include "sim_harness.hpp"

using namespace calib::simtest;

namespace {

std::size_t count_of(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (auto at = text.find(what); at != std::string::npos; at = text.find(what, at + what.size())) ++n;
  return n;
}

}  // namespace

TEST(RefusedSpecs, SpecsThatCanNeverOpenAreRefusedOnceWithTheReasonOthersAreRetried) {
  TempDir dir;
  const std::string bad_unit = "text:" + (dir / "imu-a") + "?serial=A&units=count";
  const std::string no_serial = "text:" + (dir / "imu-b");
  const std::string later = dir / "imu-later";  // a calibd-wire port that is not there yet
  Process calibd({Binaries{}.calibd, "--socket", dir / "calibd.sock", "--db", dir / "calibd.db", "--no-discover",
                  "--device", bad_unit, "--device", no_serial, "--device", later},
                 dir / "calibd.log");
  ASSERT_TRUE(wait_for([&] { return Varlink(dir / "calibd.sock").ok(); }, 10.0)) << calibd.output();

  Varlink v(dir / "calibd.sock");
  const json r = v.call("io.calibd.ListDevices", json::object());
  ASSERT_TRUE(r.contains("parameters")) << r.dump();
  const json& refused = r["parameters"]["refused"];
  ASSERT_EQ(refused.size(), 2U) << r.dump();
  EXPECT_EQ(refused[0]["spec"], bad_unit);
  EXPECT_NE(refused[0]["reason"].get<std::string>().find("units=count"), std::string::npos) << refused.dump();
  EXPECT_NE(refused[0]["reason"].get<std::string>().find("counts"), std::string::npos) << "names the choices";
  EXPECT_EQ(refused[1]["spec"], no_serial);
  EXPECT_NE(refused[1]["reason"].get<std::string>().find("serial=..."), std::string::npos) << refused.dump();

  auto [rc, out] = run_calibctl(dir, {"devices", "--socket", dir / "calibd.sock"}, 10, "devices.out");
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("refused " + bad_unit + ": "), std::string::npos) << out;
  EXPECT_NE(out.find("refused " + no_serial + ": "), std::string::npos) << out;

  // Four reopen periods (500 ms) later: each refusal was logged once and nothing retried them;
  // the missing port is retried (and not refused).
  std::this_thread::sleep_for(std::chrono::seconds(2));
  const std::string log = calibd.output();
  EXPECT_EQ(count_of(log, bad_unit), 1U) << log;
  EXPECT_EQ(count_of(log, no_serial), 1U) << log;
  EXPECT_NE(log.find(bad_unit + ": refused"), std::string::npos) << log;
  EXPECT_NE(log.find("device " + later + ": "), std::string::npos) << log;
  EXPECT_NE(log.find("retrying every 500 ms"), std::string::npos) << log;
  EXPECT_TRUE(calibd.running()) << "a refused spec does not stop the daemon: " << log;
}
