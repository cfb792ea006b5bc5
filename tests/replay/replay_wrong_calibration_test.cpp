// SPDX-License-Identifier: MIT
// Issue 10's acceptance on the real recordings (tests/fixtures/real): on each of them a correct
// calibration is accepted, and a wrong one is rejected with the right reason —
//  * a scale off by 2 % (a calibration applied to the recording: verify_calibration and
//    `calibctl check`) → calibration_mismatch;
//  * a mislabelled pose (a known-orientation fit whose label for one pose is another pose's
//    direction; the labels stand in for a fixture's and come from the accepted autocal fit)
//    → pose_outlier on exactly that pose;
//  * a saturated axis (the axis clipped just below one pose's reading, as a range too small for
//    1 g does it) → pose_saturated from the detector's dropped interval (`calibctl solve`, `check`).
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "calib/solver/result_json.hpp"
#include "calib/solver/solve.hpp"
#include "calib/solver/verify.hpp"
#include "calib/solver_io/csv_recording.hpp"
#include "run_calibctl.hpp"
#include "test_paths.hpp"

namespace calib::solver {
namespace {

struct RealCase {
  std::string file;      // under tests/fixtures/real
  SolveOptions options;  // the correct solve of this recording
  std::string cli;       // the same for calibctl solve
};

std::vector<RealCase> real_cases() {
  SolveOptions xsens;
  xsens.model = Model::kM9;
  xsens.g_mps2 = 9.81744;
  xsens.g_source = "given";
  xsens.quantum_units = 1.0;
  SolveOptions mpu;
  mpu.model = Model::kM6;
  mpu.quantum_units = 1.0;
  mpu.nominal_units_per_g = 16384;
  mpu.range_units = 32768;
  return {{"xsens-mti/xsens_mti.csv", xsens, "--model m9 --units counts --g 9.81744"},
          {"mpu6050-uncuyo/mpu6050_uncuyo.csv", mpu, "--model m6 --units counts --nominal 16384 --range 32768"}};
}

std::string fixture(const RealCase& c) {
  return calib::test::source_dir() + "/tests/fixtures/real/" + c.file;
}

struct Detected {
  Recording rec;
  DetectionReport report;
};

Detected read_and_detect(const RealCase& c, const StaticDetectorOptions& det = {}) {
  Detected d;
  auto rec = solver_io::read_csv_recording(fixture(c));
  EXPECT_TRUE(rec.has_value()) << (rec ? "" : rec.error().message);
  if (!rec) return d;
  d.rec = std::move(*rec);
  auto rep = detect_static(d.rec, det);
  EXPECT_TRUE(rep.has_value());
  if (rep) d.report = std::move(*rep);
  return d;
}

bool has_reason(const std::vector<Reason>& rs, const std::string& code) {
  for (const auto& r : rs)
    if (r.code == code) return true;
  return false;
}

std::string first_detail(const std::vector<Reason>& rs) {
  return rs.empty() ? "" : rs.front().code + ": " + rs.front().detail;
}

// A scratch directory for the files the calibctl runs read.
std::string scratch_dir() {
  const auto dir = std::filesystem::path(::testing::TempDir()) /
                   ("calib_wrong_cal_" + std::to_string(static_cast<long>(::getpid())));
  std::filesystem::create_directories(dir);
  return dir.string();
}

void write_text(const std::string& path, const std::string& text) {
  std::ofstream f(path);
  f << text;
}

// The axis j clipped at `level` over the whole recording (every sample above it reads `level`).
Recording clipped(Recording rec, int j, double level) {
  for (auto& u : rec.accel) u(j) = std::min(u(j), level);
  return rec;
}

void write_csv(const std::string& path, const Recording& rec) {
  std::string s = "t_seconds,ax,ay,az\n";
  for (std::size_t i = 0; i < rec.accel.size(); ++i)
    s += std::to_string(rec.t_s[i]) + "," + std::to_string(rec.accel[i](0)) + "," + std::to_string(rec.accel[i](1)) +
         "," + std::to_string(rec.accel[i](2)) + "\n";
  write_text(path, s);
}

// The pose with the largest reading on axis j and a clip level `sigmas` of its noise below it
// (6: every sample of that pose is at the clip; 1: 84 % are, the rest below).
std::pair<std::size_t, double> clip_below_pose(const std::vector<PoseWindow>& poses, int j, double sigmas = 6.0) {
  std::size_t best = 0;
  for (std::size_t i = 1; i < poses.size(); ++i)
    if (poses[i].mean(j) > poses[best].mean(j)) best = i;
  return {best, poses[best].mean(j) - sigmas * std::sqrt(poses[best].cov(j, j)) - 1.0};
}

TEST(ReplayWrongCalibration, CorrectCalibrationIsAcceptedAndFitsItsPoses) {
  for (const RealCase& c : real_cases()) {
    const Detected d = read_and_detect(c);
    auto r = solve(d.report.poses, c.options);
    ASSERT_TRUE(r.has_value()) << c.file;
    EXPECT_TRUE(r->accepted) << c.file << " " << first_detail(r->reasons);
    auto v = verify_calibration(*r, d.report.poses, c.options.g_mps2, kDefaultToleranceMg);
    ASSERT_TRUE(v.has_value());
    EXPECT_TRUE(v->accepted) << c.file << " " << first_detail(v->reasons);
    EXPECT_LT(v->max_abs_mg, 3.0) << c.file;
    EXPECT_TRUE(saturation_reasons(d.report).empty()) << c.file;
  }
}

TEST(ReplayWrongCalibration, ScaleOffByTwoPercentIsACalibrationMismatch) {
  for (const RealCase& c : real_cases()) {
    const Detected d = read_and_detect(c);
    auto r = solve(d.report.poses, c.options);
    ASSERT_TRUE(r.has_value()) << c.file;
    for (int j = 0; j < 3; ++j)
      for (double f : {1.02, 0.98}) {
        CalibrationResult wrong = *r;
        wrong.matrix.row(j) *= f;
        auto v = verify_calibration(wrong, d.report.poses, c.options.g_mps2, kDefaultToleranceMg);
        ASSERT_TRUE(v.has_value());
        EXPECT_FALSE(v->accepted) << c.file << " axis " << j << " x" << f;
        EXPECT_TRUE(has_reason(v->reasons, "calibration_mismatch")) << c.file;
        EXPECT_GT(v->max_abs_mg, 15.0) << c.file << " axis " << j;
      }
  }
}

TEST(ReplayWrongCalibration, GravityTwoPercentOffIsRefused) {
  // A fit against the wrong reference g would scale the calibration by 2 %: refused up front.
  for (const RealCase& c : real_cases()) {
    const Detected d = read_and_detect(c);
    for (double f : {1.02, 0.98}) {
      SolveOptions o = c.options;
      o.g_mps2 = 9.81744 * f;
      auto r = solve(d.report.poses, o);
      ASSERT_FALSE(r.has_value()) << c.file << " g x" << f;
      EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
    }
  }
}

TEST(ReplayWrongCalibration, MislabelledPoseIsThatPosesOutlier) {
  for (const RealCase& c : real_cases()) {
    const Detected d = read_and_detect(c);
    auto self = solve(d.report.poses, c.options);
    ASSERT_TRUE(self.has_value() && self->accepted) << c.file;
    // A fixture's labels: each pose's direction from the accepted self-calibration.
    std::vector<PoseWindow> labelled = d.report.poses;
    std::vector<Eigen::Vector3d> dirs;
    for (auto& p : labelled) {
      dirs.push_back((self->matrix * (p.mean - self->bias)).normalized());
      p.gravity_dir = dirs.back();
    }
    SolveOptions known = c.options;
    known.method = Method::kKnown;
    auto good = solve(labelled, known);
    ASSERT_TRUE(good.has_value()) << c.file << " " << good.error().message;
    EXPECT_TRUE(good->accepted) << c.file << " " << first_detail(good->reasons);
    // Pose 3 confirmed with the label of a pose at least 60° away.
    const std::size_t bad = 3;
    std::size_t other = bad;
    for (std::size_t i = 0; i < dirs.size() && other == bad; ++i)
      if (dirs[i].dot(dirs[bad]) < 0.5) other = i;
    ASSERT_NE(other, bad);
    labelled[bad].gravity_dir = dirs[other];
    auto r = solve(labelled, known);
    ASSERT_TRUE(r.has_value()) << c.file;
    EXPECT_FALSE(r->accepted) << c.file;
    EXPECT_TRUE(has_reason(r->reasons, "pose_outlier")) << c.file << " " << first_detail(r->reasons);
    std::size_t worst = 0;
    for (std::size_t i = 1; i < r->poses.size(); ++i)
      if (r->poses[i].z > r->poses[worst].z) worst = i;
    EXPECT_EQ(worst, bad) << c.file;
  }
}

TEST(ReplayWrongCalibration, SaturatedAxisIsRejected) {
  for (const RealCase& c : real_cases()) {
    const Detected d = read_and_detect(c);
    for (int j = 0; j < 3; ++j)
      for (double sigmas : {6.0, 1.0}) {
        const auto [pose, level] = clip_below_pose(d.report.poses, j, sigmas);
        auto rep = detect_static(clipped(d.rec, j, level), {});
        ASSERT_TRUE(rep.has_value());
        ASSERT_GE(rep->saturated_intervals, 1) << c.file << " axis " << j << " clip " << sigmas << " sigma below";
        // The clipped pose is among the dropped intervals, on that axis.
        bool found = false;
        for (const auto& s : rep->saturated)
          found = found || (s.axis == j && s.t_start_s < d.report.poses[pose].t_end_s &&
                            s.t_end_s > d.report.poses[pose].t_start_s);
        EXPECT_TRUE(found) << c.file << " axis " << j << " clip " << sigmas << " sigma below";
        const auto reasons = saturation_reasons(*rep);
        ASSERT_EQ(reasons.size(), rep->saturated.size());
        EXPECT_EQ(reasons.front().code, "pose_saturated");
      }
  }
}

// The same through calibctl: solve → JSON → check; the JSON with a scale 2 % off; a clipped CSV.
TEST(ReplayWrongCalibration, CalibctlCheckAndSolveGiveTheRightReasons) {
  const std::string dir = scratch_dir();
  for (const RealCase& c : real_cases()) {
    const auto solved = calib::test::run_calibctl("solve " + c.cli + " --format json " + fixture(c));
    ASSERT_EQ(solved.status, 0) << c.file;
    const std::string cal = dir + "/cal.json";
    write_text(cal, solved.out);
    const auto ok = calib::test::run_calibctl("check --calibration " + cal + " " + fixture(c));
    EXPECT_EQ(ok.status, 0) << c.file << "\n" << ok.out;
    EXPECT_NE(ok.out.find("verdict: ACCEPTED"), std::string::npos) << ok.out;

    nlohmann::json j = nlohmann::json::parse(solved.out);
    for (auto& x : j["matrix"][1]) x = x.get<double>() * 1.02;
    const std::string wrong = dir + "/wrong.json";
    write_text(wrong, j.dump());
    const auto bad = calib::test::run_calibctl("check --format json --calibration " + wrong + " " + fixture(c));
    EXPECT_EQ(bad.status, 1) << c.file;
    const auto bj = nlohmann::json::parse(bad.out, nullptr, false);
    ASSERT_FALSE(bj.is_discarded()) << bad.out;
    EXPECT_FALSE(bj["accepted"].get<bool>());
    ASSERT_FALSE(bj["reasons"].empty());
    EXPECT_EQ(bj["reasons"][0]["code"].get<std::string>(), "calibration_mismatch");
    EXPECT_GT(bj["max_abs_mg"].get<double>(), 15.0);

    const Detected d = read_and_detect(c);
    const auto [pose, level] = clip_below_pose(d.report.poses, 2, 1.0);
    const std::string csv = dir + "/clipped.csv";
    write_csv(csv, clipped(d.rec, 2, level));
    const auto sat = calib::test::run_calibctl("solve " + c.cli + " --format json " + csv);
    EXPECT_EQ(sat.status, 1) << c.file;
    const auto sj = nlohmann::json::parse(sat.out, nullptr, false);
    ASSERT_FALSE(sj.is_discarded()) << sat.out.substr(0, 300);
    EXPECT_FALSE(sj["accepted"].get<bool>());
    bool saturated = false;
    for (const auto& x : sj["reasons"]) saturated = saturated || x["code"].get<std::string>() == "pose_saturated";
    EXPECT_TRUE(saturated) << sj["reasons"].dump();
    const auto sat_check = calib::test::run_calibctl("check --calibration " + cal + " " + csv);
    EXPECT_EQ(sat_check.status, 1) << c.file;
    EXPECT_NE(sat_check.out.find("reason pose_saturated"), std::string::npos) << sat_check.out;
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace calib::solver
