// SPDX-License-Identifier: MIT
// The text-stream device with the hobby layouts over a real pty, opened through the probe
// chain with no family named: each layout (six columns, i2cdevlib a/g, labelled) is
// recognised, named in the identity and streamed; raw counts sent without units=counts give
// an error that names the layout and the units hint.
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <string>
#include <thread>

#include "calib/drivers/registry.hpp"
#include "test_util.hpp"

namespace calib::drivers {
namespace {

using namespace std::chrono_literals;

// Writes `line` (plus LF) to the pty master every 5 ms until destroyed.
class LineSender {
 public:
  LineSender(int fd, std::string line) : fd_(fd), line_(std::move(line) + "\n"), thread_([this] { run(); }) {}
  ~LineSender() {
    stop_.store(true);
    thread_.join();
  }

 private:
  void run() {
    while (!stop_.load()) {
      [[maybe_unused]] auto n = ::write(fd_, line_.data(), line_.size());
      std::this_thread::sleep_for(5ms);
    }
  }
  int fd_;
  std::string line_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

Result<std::unique_ptr<Device>> open_on(const testing::Pty& pty, const std::string& opts) {
  auto spec = parse_device_spec("tty:" + pty.slave_path + "?family=auto&serial=HOBBY-1" + opts);
  if (!spec) return std::unexpected(spec.error());
  return open_device(*spec);
}

struct LayoutCase {
  const char* line;
  const char* opts;
  const char* model;
  std::array<std::int32_t, 3> accel;
};

TEST(TextStreamPty, HobbyLayoutsAreRecognisedNamedAndStreamed) {
  const LayoutCase cases[] = {
      {"0.01,-0.02,0.98,1.5,-2.5,0.25", "", "text-stream (ax,ay,az,gx,gy,gz)", {10'000, -20'000, 980'000}},
      {"a/g:\t296\t-442\t17344\t-12\t7\t3",
       "&units=counts&counts_per_g=16384",
       "text-stream (i2cdevlib a/g)",
       {296, -442, 17344}},
      {"ax:296 ay:-442 az:17344 gx:1 gy:2 gz:3",
       "&units=counts&counts_per_g=16384",
       "text-stream (labelled ax:/ay:/az:)",
       {296, -442, 17344}},
  };
  for (const auto& c : cases) {
    testing::Pty pty;
    LineSender sender(pty.master, c.line);
    auto dev = open_on(pty, c.opts);
    ASSERT_TRUE(dev) << c.line << ": " << dev.error().message;
    EXPECT_EQ((*dev)->identity().family, "text-stream");
    EXPECT_EQ((*dev)->identity().model, c.model);
    SampleRing ring(1024);
    ASSERT_TRUE((*dev)->start_stream(ring));
    std::vector<Sample> got;
    for (int i = 0; i < 400 && got.size() < 20; ++i) {
      Sample s;
      while (ring.try_pop(s)) got.push_back(s);
      std::this_thread::sleep_for(5ms);
    }
    ASSERT_TRUE((*dev)->stop_stream());
    ASSERT_GE(got.size(), 20U) << c.line;
    EXPECT_EQ(got.back().accel, c.accel) << c.line;
    EXPECT_EQ((*dev)->stats().sequence_gaps, 0U);
  }
}

TEST(TextStreamPty, CountsWithoutUnitsGiveTheLayoutAndAUnitsHint) {
  testing::Pty pty;
  LineSender sender(pty.master, "a/g:\t-400\t300\t16300\t-12\t7\t3");
  auto dev = open_on(pty, "&probe_ms=300");
  ASSERT_FALSE(dev);
  const std::string& why = dev.error().message;
  EXPECT_NE(why.find("no parsable sample line"), std::string::npos) << why;
  EXPECT_NE(why.find("i2cdevlib a/g line(s) recognised"), std::string::npos) << why;
  EXPECT_NE(why.find("set units=counts counts_per_g=16384"), std::string::npos) << why;
}

}  // namespace
}  // namespace calib::drivers
