// SPDX-License-Identifier: MIT
// text-stream family: the pure line parser (separators, units, comments, junk) and the
// device over a socketpair (probe, streaming with host sequence numbers, rejected lines,
// unsupported calibration write, EOF → gone).
#include "calib/drivers/text_stream.hpp"

#include <gtest/gtest.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <string>
#include <thread>

namespace calib::drivers {
namespace {

TEST(TextParser, AcceptsEverySeparator) {
  for (const char* line :
       {"0.1,0.2,1.0", "0.1 0.2 1.0", "0.1\t0.2\t1.0", "0.1;0.2;1.0", "  0.1 ,  0.2 ,1.0 \r", "+0.1,0.2,1e0"}) {
    auto r = parse_text_line(line);
    ASSERT_TRUE(r) << line;
    EXPECT_FALSE(r->t);
    EXPECT_DOUBLE_EQ(r->accel[0], 0.1) << line;
    EXPECT_DOUBLE_EQ(r->accel[2], 1.0) << line;
  }
}

TEST(TextParser, FourFieldsCarryTime) {
  auto r = parse_text_line("12.5,-1,2,3");
  ASSERT_TRUE(r);
  ASSERT_TRUE(r->t);
  EXPECT_DOUBLE_EQ(*r->t, 12.5);
  EXPECT_DOUBLE_EQ(r->accel[0], -1.0);
  TextFormat fmt;
  EXPECT_EQ(text_time_to_us(*r, fmt), 12'500'000U);
  fmt.time_units = TextTimeUnits::kMillis;
  EXPECT_EQ(text_time_to_us(*r, fmt), 12'500U);
}

TEST(TextParser, RejectsJunkAndSkipsComments) {
  EXPECT_EQ(parse_text_line("").error().code, ErrorCode::kNotFound);
  EXPECT_EQ(parse_text_line("# header").error().code, ErrorCode::kNotFound);
  EXPECT_EQ(parse_text_line("ax,ay,az").error().code, ErrorCode::kProtocol);
  EXPECT_EQ(parse_text_line("1,2").error().code, ErrorCode::kProtocol);
  EXPECT_EQ(parse_text_line("1,2,3,4,5").error().code, ErrorCode::kProtocol);
  EXPECT_EQ(parse_text_line("1,2x,3").error().code, ErrorCode::kProtocol);
  EXPECT_EQ(parse_text_line("1,nan,3").error().code, ErrorCode::kProtocol);
  EXPECT_EQ(parse_text_line("1,inf,3").error().code, ErrorCode::kProtocol);
}

TEST(TextParser, ConvertsUnitsToFixedPoint) {
  TextLine line;
  line.accel = {1.0, -0.5, 9.80665};
  TextFormat g;
  auto a = text_accel_to_fixed(line, g);
  ASSERT_TRUE(a);
  EXPECT_EQ((*a)[0], 1'000'000);
  EXPECT_EQ((*a)[1], -500'000);
  TextFormat mps2{TextUnits::kMps2, TextTimeUnits::kSeconds, 0.0};
  auto b = text_accel_to_fixed(line, mps2);
  ASSERT_TRUE(b);
  EXPECT_EQ((*b)[2], 1'000'000);
  EXPECT_EQ(text_counts_per_g(mps2), kTextFixedCountsPerG);
  TextFormat counts{TextUnits::kCounts, TextTimeUnits::kSeconds, 2048.0};
  line.accel = {2048.4, -7.6, 0};
  auto c = text_accel_to_fixed(line, counts);
  ASSERT_TRUE(c);
  EXPECT_EQ((*c)[0], 2048);
  EXPECT_EQ((*c)[1], -8);
  EXPECT_EQ(text_counts_per_g(counts), 2048.0);
  line.accel = {3000.0, 0, 0};  // 3000 g does not fit 1e6 counts/g in int32
  EXPECT_FALSE(text_accel_to_fixed(line, g));
}

struct TextRig {
  int peer = -1;
  Result<std::unique_ptr<Device>> dev = fail(ErrorCode::kInternal, "unset");
  TextRig(const std::string& first, TextStreamOptions opt) {
    int sv[2];
    if (::socketpair(AF_UNIX, SOCK_STREAM, 0, sv) != 0) return;
    peer = sv[1];
    send(first);
    dev = open_text_stream_device(make_fd_transport(sv[0], "text"), std::move(opt));
  }
  ~TextRig() {
    if (peer >= 0) ::close(peer);
  }
  void send(const std::string& s) const { [[maybe_unused]] auto w = ::write(peer, s.data(), s.size()); }
};

TextStreamOptions opts() {
  TextStreamOptions o;
  o.serial = "TXT-42";
  o.probe_timeout_ms = 2000;
  return o;
}

TEST(TextStreamDevice, StreamsParsedSamplesAndCountsJunk) {
  TextRig rig("garbage-half-line\n0,0,1\n", opts());
  ASSERT_TRUE(rig.dev) << rig.dev.error().message;
  Device& d = **rig.dev;
  EXPECT_EQ(d.identity().serial, "TXT-42");
  EXPECT_EQ(d.identity().family, "text-stream");
  EXPECT_EQ(d.capabilities().counts_per_g, 1e6);
  EXPECT_FALSE(d.capabilities().flash_calibration);
  SampleRing ring(64);
  ASSERT_TRUE(d.start_stream(ring));
  rig.send("1.0,0.5,-0.25,0.0\r\n1,2x,3\n# comment\nax,ay,az\n2.0;0;0;1\n");
  std::vector<Sample> got;
  for (int i = 0; i < 200 && got.size() < 2; ++i) {
    Sample s;
    while (ring.try_pop(s)) got.push_back(s);
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_EQ(got.size(), 2U);
  EXPECT_EQ(got[0].seq + 1, got[1].seq);
  EXPECT_EQ(got[0].t_us, 1'000'000U);
  EXPECT_EQ(got[0].accel[0], 500'000);
  EXPECT_EQ(got[0].accel[1], -250'000);
  EXPECT_EQ(got[1].accel[2], 1'000'000);
  EXPECT_EQ(d.stats().frames_rejected, 2U);  // "garbage-half-line" and "1,2x,3" (the header line is skipped)
  EXPECT_EQ(d.stats().sequence_gaps, 0U);
  ASSERT_TRUE(d.stop_stream());
}

TEST(TextStreamDevice, CalibrationIsHostSide) {
  TextRig rig("0,0,1\n", opts());
  ASSERT_TRUE(rig.dev);
  EXPECT_EQ((*rig.dev)->write_calibration(Calibration{}, 1).error().code, ErrorCode::kUnsupported);
  EXPECT_EQ((*rig.dev)->read_calibration().error().code, ErrorCode::kUnsupported);
  EXPECT_EQ((*rig.dev)->set_rate(100).error().code, ErrorCode::kUnsupported);
  EXPECT_TRUE((*rig.dev)->set_output_mode(OutputMode::kRaw));
}

TEST(TextStreamDevice, OverlongLineIsDiscarded) {
  TextRig rig("0,0,1\n", opts());
  ASSERT_TRUE(rig.dev);
  rig.send(std::string(1000, '1') + "\n");
  for (int i = 0; i < 200 && (*rig.dev)->stats().frames_rejected == 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  EXPECT_EQ((*rig.dev)->stats().frames_rejected, 1U);
  EXPECT_EQ((*rig.dev)->stats().bytes_discarded, 1001U);
}

TEST(TextStreamDevice, RequiresSerialAndTimesOutWithoutSamples) {
  TextStreamOptions no_serial = opts();
  no_serial.serial.clear();
  TextRig a("0,0,1\n", no_serial);
  ASSERT_FALSE(a.dev);
  EXPECT_EQ(a.dev.error().code, ErrorCode::kInvalidArgument);
  TextStreamOptions quick = opts();
  quick.probe_timeout_ms = 50;
  TextRig b("hello\n", quick);
  ASSERT_FALSE(b.dev);
  EXPECT_EQ(b.dev.error().code, ErrorCode::kTimeout);
}

TEST(TextStreamDevice, EofIsGone) {
  TextRig rig("0,0,1\n", opts());
  ASSERT_TRUE(rig.dev);
  ::close(rig.peer);
  rig.peer = -1;
  for (int i = 0; i < 200 && !(*rig.dev)->gone(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  EXPECT_TRUE((*rig.dev)->gone());
  SampleRing ring(8);
  EXPECT_EQ((*rig.dev)->start_stream(ring).error().code, ErrorCode::kDeviceGone);
}

}  // namespace
}  // namespace calib::drivers
