// SPDX-License-Identifier: MIT
// CSV recording reader: header-named columns, optional temperature, clear errors.
#include <gtest/gtest.h>
#include <unistd.h>

#include <charconv>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "calib/solver_io/csv_recording.hpp"

namespace calib::solver_io {
namespace {

TEST(CsvRecording, ReadsNamedColumnsInAnyOrder) {
  auto r = parse_csv_recording("az,t,ax,temp_c,ay,gx\r\n3,0.0,1,25.5,2,9\r\n6,0.01,4,25.6,5,9\n\n");
  ASSERT_TRUE(r.has_value()) << r.error().message;
  ASSERT_EQ(r->accel.size(), 2u);
  EXPECT_EQ(r->accel[1], Eigen::Vector3d(4, 5, 6));
  EXPECT_DOUBLE_EQ(r->t_s[1], 0.01);
  EXPECT_DOUBLE_EQ(r->temp_c[0], 25.5);
}

TEST(CsvRecording, ClearErrors) {
  EXPECT_EQ(parse_csv_recording("").error().code, ErrorCode::kInsufficientData);
  EXPECT_EQ(parse_csv_recording("t_seconds,ax,ay,az\n").error().code, ErrorCode::kInsufficientData);
  EXPECT_EQ(parse_csv_recording("t,ax,ay\n0,1,2\n").error().code, ErrorCode::kInvalidArgument);
  auto bad = parse_csv_recording("t,ax,ay,az\n0,1,2,3\n0.1,1,x,3\n");
  ASSERT_FALSE(bad.has_value());
  EXPECT_NE(bad.error().message.find("line 3"), std::string::npos);
  EXPECT_FALSE(parse_csv_recording("t,ax,ay,az\n0,1,2\n").has_value());
  auto nan = parse_csv_recording("t,ax,ay,az\n0,nan,2,3\n");
  ASSERT_TRUE(nan.has_value());
  EXPECT_TRUE(std::isnan(nan->accel[0](0)));
  EXPECT_EQ(read_csv_recording("/nonexistent/x.csv").error().code, ErrorCode::kNotFound);
}

// read_csv maps a regular file; the result must be what parse_csv makes of the same bytes
// (BOM, CRLF, a trailing blank line, a last line without its line end), and an empty file is
// still "empty".
TEST(CsvRecording, MappedFileReadsLikeItsText) {
  const auto dir = std::filesystem::temp_directory_path() / ("calib_csv_map_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto path = (dir / "rec.csv").string();
  const std::string text = "\xEF\xBB\xBFtime;accX;accY;accZ\r\n0;1.5;-2;3\r\n0.01;1.25;-2;4\r\n\r\n0.02;1;2;3";
  {
    std::ofstream f(path, std::ios::binary);
    f << text;
  }
  auto mapped = read_csv(path);
  auto parsed = parse_csv(text);
  { std::ofstream f(path, std::ios::binary | std::ios::trunc); }
  auto empty = read_csv(path);
  std::filesystem::remove_all(dir);
  ASSERT_TRUE(mapped.has_value()) << mapped.error().message;
  ASSERT_TRUE(parsed.has_value());
  EXPECT_EQ(mapped->rec.t_s, parsed->rec.t_s);
  EXPECT_EQ(mapped->rec.accel, parsed->rec.accel);
  EXPECT_EQ(mapped->info.columns, parsed->info.columns);
  EXPECT_EQ(mapped->rec.accel.size(), 3u);
  ASSERT_FALSE(empty.has_value());
  EXPECT_NE(empty.error().message.find("empty"), std::string::npos) << empty.error().message;
}

// Plain decimals are converted without from_chars (csv_recording.cpp): the double must be the
// very one from_chars gives, bit for bit, for signs, zeros, every fraction length up to 15
// digits, and the forms that fall back to from_chars (more digits, exponents).
TEST(CsvFormats, DecimalsReadBitExactly) {
  const std::vector<std::string> values = {"0",
                                           "-0",
                                           "7",
                                           "-812",
                                           "33108",
                                           "0.029840",
                                           "511.718",
                                           "0.1",
                                           "0.3",
                                           "-0.000001",
                                           "000123.4500",
                                           "123456789012345",
                                           "1234567.89012345",
                                           "0.000000000000001",
                                           "9.99999999999999",
                                           "9007199254740993",
                                           "0.30000000000000004",
                                           "1e-3",
                                           "-2.5E+2"};
  std::string text = "t,ax,ay,az\n";
  for (std::size_t i = 0; i < values.size(); ++i)
    text += std::to_string(i) + "," + values[i] + "," + values[i] + ",+" + values[i] + "\n";
  auto r = parse_csv(text);
  ASSERT_TRUE(r.has_value()) << r.error().message;
  ASSERT_EQ(r->rec.accel.size(), values.size());
  for (std::size_t i = 0; i < values.size(); ++i) {
    double expected = 0.0;
    const std::string& v = values[i];
    ASSERT_EQ(std::from_chars(v.data(), v.data() + v.size(), expected).ec, std::errc()) << v;
    for (int axis = 0; axis < 3; ++axis) {
      const double got = r->rec.accel[i](axis);
      EXPECT_EQ(std::memcmp(&got, &expected, sizeof got), 0) << v << " read as " << got;
    }
  }
}

TEST(CsvRecording, ReadsAFile) {
  const auto dir = std::filesystem::temp_directory_path() / ("calib_csv_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto path = (dir / "rec.csv").string();
  {
    std::ofstream f(path);
    f << "t_seconds,ax,ay,az\n0,1,2,3\n0.01,1,2,4\n";
  }
  auto r = read_csv_recording(path);
  std::filesystem::remove_all(dir);
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->accel.size(), 2u);
}

}  // namespace
}  // namespace calib::solver_io

namespace calib::solver_io {
namespace {

TEST(CsvFormats, SeparatorsBomAndHeaderSpellings) {
  const char* files[] = {
      "\xEF\xBB\xBFtime;x;y;z\r\n0;1;2;3\r\n0.01;4;5;6\r\n\r\n",
      "timestamp\taccelX\taccelY\taccelZ\n0\t1\t2\t3\n0.01\t4\t5\t6\n",
      "\"T\",\"AccX\",\"AccY\",\"AccZ\"\n0,1,2,3\n0.01,4,5,6\n   \n",
      "t  acc_x  acc_y  acc_z\n0 1 2 3\n0.01   4 5 6\n",
      "Fs,100\nLogging Type,0\nax,ay,az,gx,gy,gz\n1,2,3,0,0,0\n4,5,6,0,0,0\n",
  };
  for (const char* text : files) {
    auto r = parse_csv(text);
    ASSERT_TRUE(r.has_value()) << text << ": " << r.error().message;
    ASSERT_EQ(r->rec.accel.size(), 2u) << text;
    EXPECT_EQ(r->rec.accel[1], Eigen::Vector3d(4, 5, 6)) << text;
    EXPECT_NEAR(r->rec.t_s[1], 0.01, 1e-12) << text;
  }
  EXPECT_EQ(parse_csv(files[0])->info.separator, ';');
  EXPECT_EQ(parse_csv(files[1])->info.separator, '\t');
  EXPECT_EQ(parse_csv(files[3])->info.separator, ' ');
  EXPECT_EQ(parse_csv(files[4])->info.time_unit_source, "rate");  // Fs metadata line
  EXPECT_EQ(parse_csv(files[4])->info.metadata_lines, 2);
}

TEST(CsvFormats, UnitsFromTheHeaderAndInferredTime) {
  auto g = parse_csv("t (ms),ax (g),ay (g),az (g)\n0,0,0,1\n10,0,0,1\n20,0,0,1\n");
  ASSERT_TRUE(g.has_value()) << g.error().message;
  EXPECT_EQ(g->info.accel_unit, "g");
  EXPECT_EQ(g->info.time_unit, "ms");
  EXPECT_EQ(g->info.time_unit_source, "header");
  EXPECT_NEAR(g->rec.t_s[2], 0.02, 1e-12);
  auto m = parse_csv("time_s,acc_x_mps2,acc_y_mps2,acc_z_mps2\n0,0,0,9.8\n0.01,0,0,9.8\n");
  ASSERT_TRUE(m.has_value()) << m.error().message;
  EXPECT_EQ(m->info.accel_unit, "mps2");
  auto mg = parse_csv("t,x [mg],y [mg],z [mg]\n0,0,0,1000\n0.01,0,0,1000\n");
  ASSERT_TRUE(mg.has_value());
  EXPECT_TRUE(mg->info.accel_from_mg);
  EXPECT_DOUBLE_EQ(mg->rec.accel[0](2), 1.0);
  // A time column in milliseconds without a unit: 10 ms spacing is inferred, not 10 s.
  auto ms = parse_csv("t,ax,ay,az\n0,1,2,3\n10,1,2,3\n20,1,2,3\n30,1,2,3\n");
  ASSERT_TRUE(ms.has_value());
  EXPECT_EQ(ms->info.time_unit, "ms");
  EXPECT_EQ(ms->info.time_unit_source, "inferred");
  EXPECT_NEAR(ms->rec.t_s[3], 0.03, 1e-12);
  auto us = parse_csv("t,ax,ay,az\n1000000,1,2,3\n1002500,1,2,3\n1005000,1,2,3\n");
  EXPECT_EQ(us->info.time_unit, "us");
}

TEST(CsvFormats, NoHeaderNoTime) {
  auto four = parse_csv("0 1 2 3\n0.01 4 5 6\n");
  ASSERT_TRUE(four.has_value());
  EXPECT_FALSE(four->info.has_header);
  EXPECT_EQ(four->rec.accel[1], Eigen::Vector3d(4, 5, 6));
  EXPECT_FALSE(parse_csv("1,2,3\n4,5,6\n").has_value());  // no time, no rate
  CsvOptions o;
  o.rate_hz = 50;
  auto three = parse_csv("1,2,3\n4,5,6\n", o);
  ASSERT_TRUE(three.has_value());
  EXPECT_FALSE(three->info.has_time);
  EXPECT_DOUBLE_EQ(three->rec.t_s[1], 0.02);
  EXPECT_FALSE(parse_csv("1,2,3,4,5\n").has_value());  // 5 columns need a header
}

TEST(CsvFormats, ErrorsNameLineColumnAndName) {
  auto bad = parse_csv("t;ax;ay;az\n0;1;2;3\n0.01;1;oops;3\n");
  ASSERT_FALSE(bad.has_value());
  EXPECT_NE(bad.error().message.find("line 3, column 3 ('ay'): 'oops'"), std::string::npos) << bad.error().message;
  auto partial = parse_csv("t,ax,ay\n0,1,2\n");
  ASSERT_FALSE(partial.has_value());
  EXPECT_NE(partial.error().message.find("not all of ax, ay, az"), std::string::npos);
}

// Found by fuzz_csv (tests/fuzz/corpus/fuzz_csv/regress_time_backwards): a time stamp below
// the previous one was accepted although the reader documents it as an error.
TEST(CsvFormats, TimeGoingBackwardsIsAnErrorNamingTheLine) {
  auto bad = parse_csv("t_seconds,ax,ay,az\n0.01,1,2,3\n0.12,1,2,3\n0.08,1,2,3\n");
  ASSERT_FALSE(bad.has_value());
  EXPECT_EQ(bad.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(bad.error().message.find("line 4, column 1 ('t_seconds'): time 0.08 goes backwards"), std::string::npos)
      << bad.error().message;
  auto equal = parse_csv("t,ax,ay,az\n0.01,1,2,3\n0.01,1,2,3\n");  // bursty host stamps stay accepted
  EXPECT_TRUE(equal.has_value());
}

}  // namespace
}  // namespace calib::solver_io
