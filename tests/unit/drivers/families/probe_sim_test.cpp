// SPDX-License-Identifier: MIT
// The three passive probe classifiers against what each simulator sends unasked (nothing is
// written to the port): each family is identified by its own probe and rejected by the
// others within their byte budgets, and a silent port gives no verdict at all (the caller's
// time budget decides). Measures the time to the right verdict.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <stdlib.h>
#include <unistd.h>

#include <chrono>
#include <random>

#include "mavlink/probe.hpp"
#include "raw_port.hpp"
#include "sim_process.hpp"
#include "witmotion/probe.hpp"
#include "x_imu3/probe.hpp"

namespace calib::drivers {
namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

struct Verdicts {
  mavlink::ProbeVerdict mav = mavlink::ProbeVerdict::kNeedMore;
  ximu3::ProbeVerdict xio = ximu3::ProbeVerdict::kNeedMore;
  witmotion::ProbeVerdict wit = witmotion::ProbeVerdict::kNeedMore;
  std::array<double, 3> ms{-1, -1, -1};  // time to each final verdict
};

// Small budgets so a 10 Hz WitMotion stream (~330 B/s) exhausts them in the window.
Verdicts listen(test::RawPort& port, std::chrono::milliseconds window) {
  mavlink::Probe mp(512);
  ximu3::Probe xp(512);
  witmotion::Probe wp(512);
  Verdicts v;
  const auto t0 = Clock::now();
  auto stamp = [&](std::size_t i) {
    if (v.ms[i] < 0) v.ms[i] = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  };
  port.read_until(window, [&](std::span<const std::uint8_t> b) {
    v.mav = mp.feed(b).verdict;
    if (v.mav != mavlink::ProbeVerdict::kNeedMore) stamp(0);
    v.xio = xp.feed(b).verdict;
    if (v.xio != ximu3::ProbeVerdict::kNeedMore) stamp(1);
    v.wit = wp.feed(b).verdict;
    if (v.wit != witmotion::ProbeVerdict::kNeedMore) stamp(2);
    return v.ms[0] >= 0 && v.ms[1] >= 0 && v.ms[2] >= 0;
  });
  return v;
}

TEST(FamilyProbes, EachSimulatorIsToldApartPassively) {
  for (const std::string family : {"mavlink-ardupilot", "mavlink-px4", "x-imu3", "witmotion"}) {
    test::FamilyProcess sim(family);
    ASSERT_TRUE(sim.proc->wait_ready(5s));
    test::RawPort port(sim.path("pty"));
    ASSERT_TRUE(port.ok());
    const Verdicts v = listen(port, 3000ms);
    const bool mav = family.starts_with("mavlink");
    EXPECT_EQ(v.mav, family == "mavlink-ardupilot" ? mavlink::ProbeVerdict::kArduPilot
                     : family == "mavlink-px4"     ? mavlink::ProbeVerdict::kPx4
                                                   : mavlink::ProbeVerdict::kNotMavlink)
        << family;
    if (mav) {
      // A flight controller sends heartbeats only (~20 B/s): the other probes stay undecided
      // within 3 s, which the probe chain's time budget turns into "not this family".
      EXPECT_NE(v.xio, ximu3::ProbeVerdict::kXImu3) << family;
      EXPECT_NE(v.wit, witmotion::ProbeVerdict::kWitMotion) << family;
    } else {
      EXPECT_EQ(v.xio, family == "x-imu3" ? ximu3::ProbeVerdict::kXImu3 : ximu3::ProbeVerdict::kNotXImu3) << family;
      EXPECT_EQ(v.wit,
                family == "witmotion" ? witmotion::ProbeVerdict::kWitMotion : witmotion::ProbeVerdict::kNotWitMotion)
          << family;
    }
    std::printf("[ figures  ] %-18s verdict ms: mavlink %.0f, x-imu3 %.0f, witmotion %.0f\n", family.c_str(), v.ms[0],
                v.ms[1], v.ms[2]);
  }
}

TEST(FamilyProbes, SilentPortStaysUndecidedAndGarbageIsRejected) {
  const int master = ::posix_openpt(O_RDWR | O_NOCTTY | O_CLOEXEC);
  ASSERT_GE(master, 0);
  ASSERT_EQ(::grantpt(master), 0);
  ASSERT_EQ(::unlockpt(master), 0);
  test::RawPort port(::ptsname(master));
  ASSERT_TRUE(port.ok());
  Verdicts v = listen(port, 500ms);
  EXPECT_EQ(v.mav, mavlink::ProbeVerdict::kNeedMore);
  EXPECT_EQ(v.xio, ximu3::ProbeVerdict::kNeedMore);
  EXPECT_EQ(v.wit, witmotion::ProbeVerdict::kNeedMore);
  std::mt19937 rng(17);
  std::vector<std::uint8_t> junk(2048);
  for (auto& b : junk) b = static_cast<std::uint8_t>(rng());
  ASSERT_EQ(::write(master, junk.data(), junk.size()), static_cast<ssize_t>(junk.size()));
  v = listen(port, 1000ms);
  EXPECT_EQ(v.mav, mavlink::ProbeVerdict::kNotMavlink);
  EXPECT_EQ(v.xio, ximu3::ProbeVerdict::kNotXImu3);
  EXPECT_EQ(v.wit, witmotion::ProbeVerdict::kNotWitMotion);
  ::close(master);
}

}  // namespace
}  // namespace calib::drivers
