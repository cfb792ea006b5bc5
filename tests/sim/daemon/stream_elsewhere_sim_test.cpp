// SPDX-License-Identifier: MIT
// Samples going elsewhere, through the real binaries: while calibd streams a mock_device, a
// second reader opens the same pty without the lock (root ignores TIOCEXCL, as a serial
// monitor run with sudo would) and takes part of the frames. calibd sees the wire's sequence
// counter skip with no frame errors to explain it: ListDevices and `calibctl devices` show
// the warning, StartSession is refused (DeviceBusy with the reason) while it holds, and the
// warning clears once the second reader is gone.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <unistd.h>

#include <atomic>
#include <thread>

#include "sim_harness.hpp"

using namespace calib::simtest;

namespace {

// Reads `path` (no lock, no TIOCEXCL check) until destruction; counts the bytes it took.
class SecondReader {
 public:
  explicit SecondReader(const std::string& path) : fd_(::open(path.c_str(), O_RDONLY | O_NOCTTY | O_NONBLOCK)) {
    if (fd_ < 0) return;
    thread_ = std::thread([this] {
      char buf[256];
      while (!stop_) {
        pollfd p{fd_, POLLIN, 0};
        if (::poll(&p, 1, 50) > 0) {
          const ssize_t n = ::read(fd_, buf, sizeof buf);
          if (n > 0) bytes_ += static_cast<std::uint64_t>(n);
        }
      }
    });
  }
  ~SecondReader() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    if (fd_ >= 0) ::close(fd_);
  }
  SecondReader(const SecondReader&) = delete;
  SecondReader& operator=(const SecondReader&) = delete;
  bool ok() const { return fd_ >= 0; }
  std::uint64_t bytes() const { return bytes_; }

 private:
  int fd_;
  std::atomic<bool> stop_{false};
  std::atomic<std::uint64_t> bytes_{0};
  std::thread thread_;
};

std::string elsewhere_warning(const TempDir& dir) {
  Varlink v(dir / "calibd.sock");
  if (!v.ok()) return {};
  const json r = v.call("io.calibd.ListDevices", json::object());
  for (const auto& d : r["parameters"]["devices"]) {
    for (const auto& w : d.value("warnings", json::array())) {
      if (w.is_string() && w.get<std::string>().find("going elsewhere") != std::string::npos) return w;
    }
  }
  return {};
}

TEST(StreamElsewhereSim, ASecondReaderOnThePortIsDetectedAndBlocksASession) {
  if (::geteuid() != 0) GTEST_SKIP() << "a second open of the locked pty needs root (TIOCEXCL)";
  TempDir dir;
  auto st = start_one_device_station(dir);
  ASSERT_EQ(st.serials.size(), 1U) << st.calibd->output();
  // Healthy first: two full windows without a warning.
  std::this_thread::sleep_for(std::chrono::milliseconds(4500));
  EXPECT_EQ(elsewhere_warning(dir), "");
  std::string warning;
  {
    SecondReader other(dir / "imu");
    ASSERT_TRUE(other.ok()) << std::strerror(errno);
    ASSERT_TRUE(wait_for([&] { return !(warning = elsewhere_warning(dir)).empty(); }, 10.0)) << st.calibd->output();
    EXPECT_GT(other.bytes(), 0U);
    EXPECT_NE(warning.find("sequence counter skipped"), std::string::npos) << warning;
    auto [rc, out] = run_calibctl(dir, {"devices", "--socket", dir / "calibd.sock"}, 20, "devices.out");
    EXPECT_EQ(rc, 0) << out;
    EXPECT_NE(out.find("warning: samples are going elsewhere"), std::string::npos) << out;
    Varlink ctl(dir / "calibd.sock");
    const json r = ctl.call("io.calibd.StartSession", {{"devices", {st.serials[0]}}, {"plan", "12"}});
    EXPECT_EQ(r.value("error", std::string()), "io.calibd.DeviceBusy") << r.dump();
    EXPECT_NE(r["parameters"].value("reason", std::string()).find("going elsewhere"), std::string::npos) << r.dump();
    std::printf("[ figures  ] second reader took %llu bytes; calibd: %s\n",
                static_cast<unsigned long long>(other.bytes()), warning.c_str());
  }
  EXPECT_TRUE(wait_for([&] { return elsewhere_warning(dir).empty(); }, 10.0)) << elsewhere_warning(dir);
}

}  // namespace
