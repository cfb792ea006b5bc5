// SPDX-License-Identifier: MIT
// Hostile and absurd device data at the driver boundary (issue 13, findings 9 and 10):
// identity strings cleaned before anyone prints them, implausible declarations refused,
// readings beyond the declared full range kept out of the ring, a too-fast stream flagged.
#include <gtest/gtest.h>
#include <unistd.h>

#include <limits>

#include "calib/drivers/device_strings.hpp"
#include "calib/drivers/plausibility.hpp"
#include "calib/drivers/streaming_device.hpp"

namespace calib::drivers {
namespace {

bool has_control_bytes(const std::string& s) {
  for (unsigned char c : s) {
    if (c < 0x20 || c == 0x7F) return true;
  }
  return false;
}

TEST(DeviceStrings, PrintableUtf8PassesUnchanged) {
  for (const std::string s : {"MOCK-IMU-1", "x-IMU3 \xC2\xB5-Gerät", "calibd", ""}) {
    const CleanString c = clean_device_string(s);
    EXPECT_EQ(c.text, s);
    EXPECT_FALSE(c.escaped || c.truncated);
  }
}

TEST(DeviceStrings, TerminalEscapesBellNewlineAndBadUtf8AreMadeVisible) {
  const CleanString c = clean_device_string("\x1B[2J\x07model\nnext\\ \xC2\x9B \xFF");
  EXPECT_TRUE(c.escaped);
  EXPECT_EQ(c.text, "\\x1B[2J\\x07model\\x0Anext\\\\ \\u{009B} \\xFF");
  EXPECT_FALSE(has_control_bytes(c.text));
  EXPECT_EQ(clean_device_string("a\xE2\x80\xAE"
                                "b")
                .text,
            "a\\u{202E}b");  // bidi override
}

TEST(DeviceStrings, LongStringsAreCutAtACodePointBoundary) {
  std::string s;
  for (int i = 0; i < 40; ++i) s += "\xC3\xA9";  // é, 2 bytes each
  const CleanString c = clean_device_string(s);
  EXPECT_TRUE(c.truncated);
  EXPECT_EQ(c.text.size(), kMaxDeviceStringBytes);
  EXPECT_EQ(c.text, s.substr(0, kMaxDeviceStringBytes));
  const CleanString odd = clean_device_string("x" + s);
  EXPECT_EQ(odd.text.size(), kMaxDeviceStringBytes - 1);  // never half an é
}

TEST(DeviceStrings, IdentityNoteNamesTheFields) {
  Identity id{"calibd-wire", "calibd", "\x1B]0;pwned\x07", "MK1", std::string(100, 'f')};
  const std::string note = clean_identity(id);
  EXPECT_NE(note.find("model: non-printable"), std::string::npos) << note;
  EXPECT_NE(note.find("firmware: truncated to 64 bytes"), std::string::npos) << note;
  EXPECT_EQ(note.find("serial"), std::string::npos) << note;
  EXPECT_FALSE(has_control_bytes(id.model));
  EXPECT_EQ(id.serial, "MK1");
}

Capabilities mock_caps() {
  Capabilities c;
  c.range_g = 16;
  c.counts_per_g = 2048.0;
  c.rates_hz = {25, 100, 8000};
  c.rate_hz = 100;
  return c;
}

TEST(DeviceLimits, ImplausibleDeclarationsAreRefusedWithTheValue) {
  EXPECT_TRUE(check_capabilities(mock_caps()));
  EXPECT_TRUE(check_capabilities(Capabilities{}));  // all unknown: a text stream
  Capabilities c = mock_caps();
  c.rate_hz = 4294967295U;
  auto r = check_capabilities(c);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("4294967295 Hz"), std::string::npos) << r.error().message;
  c = mock_caps();
  c.rates_hz.push_back(200000);
  EXPECT_FALSE(check_capabilities(c));
  c = mock_caps();
  c.counts_per_g = 1e-30;
  r = check_capabilities(c);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("1e-30 counts/g"), std::string::npos) << r.error().message;
  c.counts_per_g = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(check_capabilities(c));
  c = mock_caps();
  c.range_g = 400;
  c.counts_per_g = 1e7;  // 400 g × 1e7 counts does not fit an int32 sample
  EXPECT_FALSE(check_capabilities(c));
}

TEST(DeviceLimits, RateMonitorFlagsTwiceTheDeclaredRate) {
  RateMonitor m;
  std::uint64_t t = 1'000'000;
  bool flagged = false;
  for (int i = 0; i <= 100; ++i, t += 10'000) flagged = m.observe(10, t, 100) || flagged;  // 1000 Hz, 1 s
  EXPECT_FALSE(flagged) << "one fast window may be a stalled reader catching up";
  for (int i = 0; i <= 100; ++i, t += 10'000) flagged = m.observe(10, t, 100) || flagged;  // a second second
  EXPECT_TRUE(flagged);
  EXPECT_GE(m.excess_windows(), 1U);
  EXPECT_NEAR(m.last_excess_hz(), 1000.0, 50.0);
  RateMonitor ok;
  t = 1'000'000;
  for (int i = 0; i <= 300; ++i, t += 10'000) EXPECT_FALSE(ok.observe(1, t, 100));  // 100 Hz as declared
  RateMonitor unknown;
  t = 1'000'000;
  for (int i = 0; i <= 300; ++i, t += 10'000) EXPECT_FALSE(unknown.observe(100, t, 0));
}

// A StreamingDevice whose samples the test pushes itself (no reader thread).
class PushDevice final : public StreamingDevice {
 public:
  explicit PushDevice(int fd) : StreamingDevice(make_fd_transport(fd, "push"), "test-push") { caps_ = mock_caps(); }
  using StreamingDevice::push_sample;
  using StreamingDevice::set_identity;

 private:
  void on_bytes(std::span<const std::uint8_t>) override {}
};

class PushDeviceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_EQ(::pipe(fds_), 0);
    dev_ = std::make_unique<PushDevice>(fds_[0]);
    ::close(fds_[1]);
  }
  int fds_[2]{-1, -1};
  std::unique_ptr<PushDevice> dev_;
};

TEST_F(PushDeviceTest, ReadingBeyondTheFullRangeNeverReachesTheRing) {
  SampleRing ring(64);
  ASSERT_TRUE(dev_->start_stream(ring));
  Sample s;
  s.seq = 1;
  s.accel = {0, 0, 2048};
  dev_->push_sample(s);
  s.seq = 2;
  s.accel = {std::numeric_limits<std::int32_t>::max(), 0, 2048};  // the "2^31-count" reading
  dev_->push_sample(s);
  s.seq = 3;
  s.accel = {0, -41000, 2048};  // beyond 1.25 × 16 g × 2048
  dev_->push_sample(s);
  s.seq = 4;
  s.accel = {32767, -32768, 2048};  // saturated but within the range
  dev_->push_sample(s);
  std::vector<std::uint32_t> seen;
  Sample out;
  while (ring.try_pop(out)) seen.push_back(out.seq);
  EXPECT_EQ(seen, (std::vector<std::uint32_t>{1, 4}));
  const StreamStats st = dev_->stats();
  EXPECT_EQ(st.samples_received, 4U);
  EXPECT_EQ(st.samples_out_of_range, 2U);
  EXPECT_EQ(st.frames_rejected, 2U);
  EXPECT_EQ(st.sequence_gaps, 0U) << "a dropped implausible sample is not a lost one";
  const auto w = dev_->warnings();
  ASSERT_EQ(w.size(), 1U);
  EXPECT_NE(w[0].find("2 samples beyond the declared full range"), std::string::npos) << w[0];
  ASSERT_TRUE(dev_->stop_stream());
}

TEST_F(PushDeviceTest, IdentityIsCleanedAndTheNoteIsAWarning) {
  dev_->set_identity(Identity{"test-push", "v", "\x1B[2J\x07M\nX", "S1", "1.0"});
  EXPECT_EQ(dev_->identity().model, "\\x1B[2J\\x07M\\x0AX");
  const auto w = dev_->warnings();
  ASSERT_EQ(w.size(), 1U);
  EXPECT_NE(w[0].find("model"), std::string::npos);
}

}  // namespace
}  // namespace calib::drivers
