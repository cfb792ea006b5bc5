// CSV recording reader: header-named columns, optional temperature, clear errors.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <unistd.h>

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
