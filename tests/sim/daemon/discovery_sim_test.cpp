// SPDX-License-Identifier: MIT
// Discovery through the real binaries (issue 11 §6): calibd watching a directory
// (--discover-dir) finds the mock's calibd-wire device by its probe and lists a port that no
// family recognises (a pty printing nonsense) as unrecognised with the probe chain's
// reason, in ListDevices and `calibctl devices`; once the port is gone it is no longer listed.
#include <gtest/gtest.h>

#include <filesystem>

#include "sim_harness.hpp"
#include "text_pty.hpp"

using namespace calib::simtest;

namespace {

std::string unrecognised_reason(const json& list_devices, const std::string& spec) {
  for (const auto& u : list_devices["parameters"].value("unrecognised", json::array())) {
    if (u.value("spec", std::string()) == spec) return u.value("reason", std::string());
  }
  return {};
}

TEST(DiscoverySim, AnUnidentifiedPortIsListedWithTheProbesReasonBesideTheDiscoveredDevice) {
  TempDir dir;
  const std::filesystem::path ports = dir.path / "ports";
  std::filesystem::create_directory(ports);
  Process mock({Binaries{}.mock, "--pty", (ports / "imu0").string(), "--rig", dir / "rig.sock", "--seed", "7"},
               dir / "mock.log");
  ASSERT_TRUE(wait_for([&] { return mock.output().find("ready") != std::string::npos; }, 10.0)) << mock.output();
  TextPty nonsense("!!~~ a sketch that prints nonsense ~~!!\r\n");
  ASSERT_FALSE(nonsense.path().empty());
  const std::filesystem::path odd = ports / "odd0";
  std::filesystem::create_symlink(nonsense.path(), odd);

  auto calibd = start_calibd_args(
      dir, {"--socket", dir / "calibd.sock", "--db", dir / "calibd.db", "--discover-dir", ports, "--log-level", "info"},
      "calibd.log");
  ASSERT_EQ(wait_devices(dir, 1).size(), 1U) << calibd->output();
  json reply;
  const bool listed = wait_for(
      [&] {
        reply = Varlink(dir / "calibd.sock").call("io.calibd.ListDevices", json::object());
        return !unrecognised_reason(reply, odd.string()).empty();
      },
      15.0);
  ASSERT_TRUE(listed) << reply.dump() << calibd->output();
  const std::string reason = unrecognised_reason(reply, odd.string());
  EXPECT_NE(reason.find("unidentified device"), std::string::npos) << reason;
  EXPECT_TRUE(unrecognised_reason(reply, (ports / "imu0").string()).empty()) << reply.dump();

  auto [rc, out] = run_calibctl(dir, {"devices", "--socket", dir / "calibd.sock"}, 20, "devices.out");
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("unrecognised " + odd.string() + ": "), std::string::npos) << out;
  EXPECT_NE(out.find("MOCK-7-0"), std::string::npos) << out;

  std::filesystem::remove(odd);
  EXPECT_TRUE(wait_for(
      [&] {
        reply = Varlink(dir / "calibd.sock").call("io.calibd.ListDevices", json::object());
        return unrecognised_reason(reply, odd.string()).empty();
      },
      5.0))
      << reply.dump();
}

}  // namespace
