// SPDX-License-Identifier: MIT
// text-stream hobby layouts (issue 11 item 4): six columns, i2cdevlib MPU6050_raw "a/g:"
// lines, labelled "ax:296 ay:-442 az:17344", header lines, the layout name, and the units
// hint; the classic 3/4-number lines still parse as before.
#include <gtest/gtest.h>

#include "calib/drivers/text_stream.hpp"

namespace calib::drivers {
namespace {

TEST(TextLayouts, SixAndSevenColumns) {
  auto r = recognise_text_line("296,-442,17344,-12,5,-30\r");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->layout, TextLayout::kSixAxis);
  EXPECT_EQ(text_layout_name(r->layout), "ax,ay,az,gx,gy,gz");
  EXPECT_EQ(r->line.accel, (std::array<double, 3>{296, -442, 17344}));
  ASSERT_TRUE(r->gyro);
  EXPECT_EQ(*r->gyro, (std::array<double, 3>{-12, 5, -30}));
  EXPECT_FALSE(r->line.t);
  auto t = recognise_text_line("1234 0.01 0.02 0.98 0.1 0.2 0.3");
  ASSERT_TRUE(t);
  EXPECT_EQ(t->layout, TextLayout::kTimeSixAxis);
  EXPECT_EQ(t->line.t, 1234.0);
  EXPECT_EQ(t->line.accel[2], 0.98);
}

TEST(TextLayouts, I2cdevlibMpu6050Raw) {
  auto r = recognise_text_line("a/g:\t296\t-442\t17344\t-12\t5\t-30");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->layout, TextLayout::kI2cdevlibAg);
  EXPECT_EQ(r->line.accel, (std::array<double, 3>{296, -442, 17344}));
  EXPECT_EQ((*r->gyro)[2], -30);
  EXPECT_EQ(recognise_text_line("a/g:\t296\t-442\t17344").error().code, ErrorCode::kProtocol);
  // The sketch's start-up chatter is not a sample (counted as junk by the device).
  EXPECT_EQ(recognise_text_line("Initializing I2C devices...").error().code, ErrorCode::kProtocol);
}

TEST(TextLayouts, LabelledInAnyOrderAndStyle) {
  for (const char* line : {"ax:296 ay:-442 az:17344", "az:17344,ax:296,ay:-442", "AX=296\tAY=-442\tAZ=17344",
                           "ax: 296, ay: -442, az: 17344", "temp:25.1 ax:296 ay:-442 az:17344"}) {
    auto r = recognise_text_line(line);
    ASSERT_TRUE(r) << line << ": " << r.error().message;
    EXPECT_EQ(r->layout, TextLayout::kLabelled);
    EXPECT_EQ(r->line.accel, (std::array<double, 3>{296, -442, 17344})) << line;
    EXPECT_FALSE(r->gyro);
  }
  auto g = recognise_text_line("t:12 ax:1 ay:2 az:3 gx:4 gy:5 gz:6");
  ASSERT_TRUE(g);
  EXPECT_EQ(g->line.t, 12.0);
  ASSERT_TRUE(g->gyro);
  EXPECT_EQ((*g->gyro)[0], 4.0);
  EXPECT_FALSE(recognise_text_line("ax:296 ay:-442"));
  EXPECT_FALSE(recognise_text_line("ax:296 ay:x az:1"));
  EXPECT_FALSE(recognise_text_line("ax:296 ay:1 az:"));
}

TEST(TextLayouts, HeadersCommentsAndJunk) {
  EXPECT_EQ(recognise_text_line("ax,ay,az,gx,gy,gz").error().code, ErrorCode::kNotFound);
  EXPECT_EQ(recognise_text_line("# comment").error().code, ErrorCode::kNotFound);
  EXPECT_EQ(recognise_text_line("").error().code, ErrorCode::kNotFound);
  EXPECT_EQ(recognise_text_line("1,2").error().code, ErrorCode::kProtocol);
  EXPECT_EQ(recognise_text_line("1,2,3,4,5").error().code, ErrorCode::kProtocol);
  EXPECT_EQ(recognise_text_line("1,2,3,4,5,6,7,8").error().code, ErrorCode::kProtocol);
  EXPECT_EQ(recognise_text_line("1,nan,3").error().code, ErrorCode::kProtocol);
}

TEST(TextLayouts, ClassicLinesAreUnchanged) {
  for (const char* line : {"0.1,0.2,1.0", "12.5,-1,2,3", "  0.1 ;  0.2 ;1.0 \r"}) {
    auto old = parse_text_line(line);
    auto now = recognise_text_line(line);
    ASSERT_TRUE(old);
    ASSERT_TRUE(now);
    EXPECT_EQ(old->accel, now->line.accel);
    EXPECT_EQ(old->t, now->line.t);
    EXPECT_EQ(now->layout, old->t ? TextLayout::kTimeXyz : TextLayout::kXyz);
  }
  // parse_text_line keeps its contract: six columns are still not a 3/4-number line.
  EXPECT_FALSE(parse_text_line("296,-442,17344,-12,5,-30"));
}

TEST(TextUnitsHint, CountsWithoutUnitsCountsAndSwappedUnits) {
  TextFormat g;  // default units g
  auto h = text_units_hint({296, -442, 17344}, g);
  ASSERT_TRUE(h);
  EXPECT_NE(h->find("units=counts counts_per_g=16384"), std::string::npos) << *h;
  EXPECT_NE(text_units_hint({0, 0, 2048}, g)->find("counts_per_g=2048"), std::string::npos);
  EXPECT_FALSE(text_units_hint({0.01, 0.0, 0.998}, g));
  EXPECT_NE(text_units_hint({0.1, 0.0, 9.79}, g)->find("units=mps2"), std::string::npos);
  TextFormat mps2{TextUnits::kMps2};
  EXPECT_FALSE(text_units_hint({0.1, 0.0, 9.79}, mps2));
  EXPECT_NE(text_units_hint({0.0, 0.0, 1.0}, mps2)->find("units=g"), std::string::npos);
  EXPECT_TRUE(text_units_hint({0.0, 0.0, 16384}, mps2));
  TextFormat counts{TextUnits::kCounts, TextTimeUnits::kSeconds, 16384.0};
  EXPECT_FALSE(text_units_hint({296, -442, 17344}, counts));
  counts.counts_per_g = 2048.0;
  EXPECT_TRUE(text_units_hint({296, -442, 17344}, counts));
  EXPECT_TRUE(text_units_hint({0.0, 0.0, 1.0}, counts));
}

}  // namespace
}  // namespace calib::drivers
