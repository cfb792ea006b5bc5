// SPDX-License-Identifier: MIT
// The test-only "test-line" family end to end: registered with one line (kFamilies below),
// found by discovery through its probe on a real pty with no family named, and streaming
// into a ring with contiguous sequence numbers.
#include <gtest/gtest.h>
#include <poll.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <string>
#include <thread>

#include "calib/drivers/discovery.hpp"
#include "calib/drivers/registry.hpp"
#include "test_util.hpp"

namespace calib::drivers {
namespace test_line {
extern const FamilyDescriptor kFamily;
}
namespace {

namespace fs = std::filesystem;

// The one line that registers the family (ahead of the built-in ones).
const auto kFamilies = with_families({&test_line::kFamily});

// The simulated device on the pty master: answers ID?, streams "D" lines between START and STOP.
class LinePeer {
 public:
  explicit LinePeer(int fd) : fd_(fd), thread_([this] { run(); }) {}
  ~LinePeer() {
    stop_.store(true);
    thread_.join();
  }
  int queries() const { return queries_.load(); }

 private:
  void say(const std::string& s) { [[maybe_unused]] auto w = ::write(fd_, s.data(), s.size()); }
  void run() {
    std::string line;
    while (!stop_.load()) {
      pollfd pfd{fd_, POLLIN, 0};
      if (::poll(&pfd, 1, streaming_ ? 1 : 20) > 0 && (pfd.revents & POLLIN) != 0) {
        char buf[256];
        const ssize_t n = ::read(fd_, buf, sizeof buf);
        for (ssize_t i = 0; i < n; ++i) {
          if (buf[i] != '\n') {
            line.push_back(buf[i]);
            continue;
          }
          if (line == "ID?") {
            queries_.fetch_add(1);
            say("LINEDEV SN-LINE-1\n");
          } else if (line == "START") {
            streaming_ = true;
          } else if (line == "STOP") {
            streaming_ = false;
          }
          line.clear();
        }
      }
      if (streaming_) {
        say("D " + std::to_string(seq_) + " 10 -20 1000\n");
        ++seq_;
      }
    }
  }
  int fd_;
  std::atomic<bool> stop_{false};
  std::atomic<int> queries_{0};
  bool streaming_ = false;
  std::uint32_t seq_ = 0;
  std::thread thread_;
};

TEST(TestLineFamily, FoundByDiscoveryThroughItsProbeAndStreams) {
  testing::TempDir dir;
  testing::Pty pty;
  LinePeer peer(pty.master);
  HotplugOptions opt;
  opt.dirs = {{dir.path, "imu", false, ""}};
  opt.rescan_interval_ms = 200;
  auto disc = DeviceDiscovery::create(opt, {}, kFamilies);
  ASSERT_TRUE(disc);
  fs::create_symlink(pty.slave_path, dir.path / "imu0");

  std::vector<DeviceEvent> ev;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (ev.empty() && std::chrono::steady_clock::now() < deadline) {
    pollfd pfd{(*disc)->fd(), POLLIN, 0};
    ::poll(&pfd, 1, 50);
    for (auto& e : (*disc)->drain()) ev.push_back(std::move(e));
  }
  ASSERT_EQ(ev.size(), 1U);
  ASSERT_EQ(ev[0].kind, DeviceEventKind::kAttached) << ev[0].error;
  EXPECT_EQ(ev[0].family, "test-line");
  EXPECT_EQ(ev[0].serial, "SN-LINE-1");
  std::shared_ptr<Device> dev = ev[0].device;
  ASSERT_NE(dev, nullptr);
  EXPECT_EQ(dev->identity().family, "test-line");
  EXPECT_EQ(peer.queries(), 2);  // the chain's probe, then the family's own open

  SampleRing ring(4096);
  ASSERT_TRUE(dev->start_stream(ring));
  std::vector<Sample> got;
  std::array<Sample, 256> buf{};
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (got.size() < 100 && std::chrono::steady_clock::now() < until) {
    const std::size_t n = ring.pop_bulk(std::span<Sample>(buf));
    got.insert(got.end(), buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n));
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_TRUE(dev->stop_stream());
  ASSERT_GE(got.size(), 100U);
  for (std::size_t i = 1; i < got.size(); ++i) ASSERT_EQ(got[i].seq, got[i - 1].seq + 1);
  EXPECT_EQ(got[0].accel, (std::array<std::int32_t, 3>{10, -20, 1000}));
  const StreamStats s = dev->stats();
  EXPECT_EQ(s.sequence_gaps, 0U);
  EXPECT_GE(s.samples_received, got.size());
  // The base supplies what the family does not do.
  EXPECT_EQ(dev->read_calibration().error().code, ErrorCode::kUnsupported);
  EXPECT_FALSE(dev->plan_storage(Calibration{}).complete);
  dev.reset();
  disc->reset();
}

TEST(TestLineFamily, SpecNamingTheFamilyOpensItAndItsOptionsAreValidated) {
  testing::Pty pty;
  LinePeer peer(pty.master);
  auto spec = parse_device_spec(pty.slave_path + "?family=test-line&probe_ms=800", kFamilies);
  ASSERT_TRUE(spec) << spec.error().message;
  auto dev = open_device(*spec, kFamilies);
  ASSERT_TRUE(dev) << dev.error().message;
  EXPECT_EQ((*dev)->identity().serial, "SN-LINE-1");
  auto bad = parse_device_spec(pty.slave_path + "?family=test-line&units=g", kFamilies);
  ASSERT_TRUE(bad);  // a key some family declares parses; the named family refuses it
  auto refused = open_device(*bad, kFamilies);
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.error().message.find("unknown option 'units'"), std::string::npos) << refused.error().message;
}

}  // namespace
}  // namespace calib::drivers
