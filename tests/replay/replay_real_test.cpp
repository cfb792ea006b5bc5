// SPDX-License-Identifier: MIT
// Replay of real recordings (tests/fixtures/real, see its README for provenance): static
// detection and calibration compared with the reference numbers, with tolerances.
//  * Xsens MTi (imu_tk's data): 38 still poses matching imu_tk's intervals; m9 autocal/mle reach
//    RMS(|a|−g) ≤ imu_tk's 0.00112 m/s² and agree with imu_tk's parameters.
//  * MPU-6050 (10 poses): m6 and m9 solve near the authors'
//    fit; m6 is accepted; m9 honestly reports that the xy non-orthogonality is not determined by
//    these poses (no pose between +x and +y) and is rejected for its predicted error.
//  Both recordings carry a per-pose error floor above their white noise: accepted with the
//  warning residual_above_noise and σ_p in the result.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "calib/solver/result_json.hpp"
#include "calib/solver/solve.hpp"
#include "calib/solver_io/csv_recording.hpp"
#include "run_calibctl.hpp"
#include "test_paths.hpp"

namespace calib::solver {
namespace {

const std::string kFixtures = calib::test::source_dir() + "/tests/fixtures/real/";

std::vector<PoseWindow> detect(const std::string& file) {
  auto rec = solver_io::read_csv_recording(kFixtures + file);
  EXPECT_TRUE(rec.has_value()) << (rec ? "" : rec.error().message);
  auto poses = detect_static_intervals(*rec, {});
  EXPECT_TRUE(poses.has_value()) << (poses ? "" : poses.error().message);
  return poses.value_or(std::vector<PoseWindow>{});
}

std::vector<std::array<double, 2>> imu_tk_intervals() {
  std::ifstream f(kFixtures + "xsens-mti/imu_tk_static_intervals.csv");
  std::string line;
  std::getline(f, line);
  std::vector<std::array<double, 2>> out;
  while (std::getline(f, line)) {
    std::stringstream ss(line);
    std::string cell;
    std::vector<double> v;
    while (std::getline(ss, cell, ',')) v.push_back(std::stod(cell));
    out.push_back({v[3], v[4]});
  }
  return out;
}

SolveOptions xsens_options(Method method) {
  SolveOptions o;
  o.model = Model::kM9;
  o.method = method;
  o.g_mps2 = 9.81744;
  o.g_source = "given";
  o.quantum_units = 1.0;
  return o;
}

TEST(ReplayXsens, Finds38PosesMatchingImuTk) {
  const auto poses = detect("xsens-mti/xsens_mti.csv");
  const auto ref = imu_tk_intervals();
  ASSERT_EQ(ref.size(), 38u);
  ASSERT_EQ(poses.size(), 38u);
  for (std::size_t i = 0; i < poses.size(); ++i) {
    // Pose i lies inside imu_tk's interval i, give or take half a second at the edges.
    EXPECT_GT(poses[i].t_start_s, ref[i][0] - 0.5) << i;
    EXPECT_LT(poses[i].t_end_s, ref[i][1] + 0.5) << i;
    const double overlap = std::min(poses[i].t_end_s, ref[i][1]) - std::max(poses[i].t_start_s, ref[i][0]);
    EXPECT_GT(overlap, 0.7 * (ref[i][1] - ref[i][0])) << i;
  }
}

TEST(ReplayXsens, AutocalAndMleBeatImuTk) {
  const auto poses = detect("xsens-mti/xsens_mti.csv");
  for (Method m : {Method::kAutocal, Method::kMle}) {
    auto r = solve(poses, xsens_options(m));
    ASSERT_TRUE(r.has_value()) << r.error().message;
    EXPECT_LE(r->rms_norm_error_after, 0.00112) << method_name(m);
    EXPECT_TRUE(r->accepted);
    // imu_tk on interval means: 1/K = (414.419, 412.032, 414.621), b = (33123.8, 33275.2, 32364.5).
    const std::array<double, 3> inv_k{414.419, 412.032, 414.621}, b{33123.8, 33275.2, 32364.5};
    for (int j = 0; j < 3; ++j) {
      EXPECT_NEAR(1.0 / r->scale_factors(j), inv_k[static_cast<std::size_t>(j)],
                  0.001 * inv_k[static_cast<std::size_t>(j)]);
      EXPECT_NEAR(r->bias(j), b[static_cast<std::size_t>(j)], 1.5);
    }
    // Real data: residuals exceed the white-noise prediction; the REML floor (≈ 0.1 mg) explains
    // them, so no χ² inflation is left and the 1σ equals the bound with the floor.
    EXPECT_TRUE(r->error_floor_significant);
    EXPECT_GT(r->error_floor_mg, 0.05);
    EXPECT_LT(r->error_floor_mg, 0.3);
    EXPECT_LT(r->predicted_error_mg, 1.0);
    EXPECT_GE(r->bias_std(0), r->bias_crlb(0));
    bool warned = false;
    for (const auto& w : r->warnings) warned = warned || w.code == "residual_above_noise";
    EXPECT_TRUE(warned);
    EXPECT_TRUE(std::isfinite(r->lopo_rms_mps2));
    EXPECT_GT(r->lopo_rms_mps2, r->rms_norm_error_after);
  }
}

TEST(ReplayXsens, M6WarnsAndNamesM9) {
  // m6 has no misalignment terms: its residual (≈ 2.5 mg) is model error, which the floor takes
  // up; the richer-model comparison by leave-one-pose-out error names m9.
  const auto poses = detect("xsens-mti/xsens_mti.csv");
  auto o = xsens_options(Method::kAutocal);
  o.model = Model::kM6;
  auto r = solve(poses, o);
  ASSERT_TRUE(r.has_value());
  EXPECT_GT(r->rms_norm_error_after, 0.02);  // the datasheet's scale+offset only: 0.041
  EXPECT_GT(r->error_floor_mg, 1.0);
  EXPECT_EQ(r->suggested_model, "m9");
}

TEST(ReplayMpu6050, M6AndM9SolveAndM9IsHonestlyWider) {
  const auto poses = detect("mpu6050-uncuyo/mpu6050_uncuyo.csv");
  ASSERT_EQ(poses.size(), 10u);
  SolveOptions o;
  o.quantum_units = 1.0;
  o.nominal_units_per_g = 16384;
  o.range_units = 32768;
  o.model = Model::kM6;
  auto r6 = solve(poses, o);
  o.model = Model::kM9;
  auto r9 = solve(poses, o);
  ASSERT_TRUE(r6 && r9);
  // The authors' fit: K = (6.020083e-4, 5.968449e-4, 5.859241e-4), b = (711.5, −358.5, −1840.1).
  const std::array<double, 3> k{6.020083e-4, 5.968449e-4, 5.859241e-4}, b{711.516, -358.505, -1840.128};
  for (const auto* r : {&*r6, &*r9})
    for (int j = 0; j < 3; ++j) {
      EXPECT_NEAR(r->scale_factors(j), k[static_cast<std::size_t>(j)], 0.005 * k[static_cast<std::size_t>(j)]);
      EXPECT_NEAR(r->bias(j), b[static_cast<std::size_t>(j)], 30.0);
    }
  EXPECT_LT(r6->rms_norm_error_after, 0.01);
  EXPECT_TRUE(r6->accepted) << (r6->reasons.empty() ? "" : r6->reasons.front().detail);
  EXPECT_LT(r6->predicted_error_mg, 2.0);
  // m9 predicts the left-out poses better but is rejected on these poses (below): not suggested.
  EXPECT_EQ(r6->suggested_model, "");
  bool named = false;
  for (const auto& w : r6->warnings)
    named = named || (w.code == "richer_model" && w.detail.find("m9") != std::string::npos &&
                      w.detail.find("rejected: predicted_error_high") != std::string::npos);
  EXPECT_TRUE(named);
  EXPECT_GT(r9->bias_std.sum(), r6->bias_std.sum());
  EXPECT_GT(r9->bias_crlb.sum(), r6->bias_crlb.sum());
  EXPECT_EQ(r9->redundancy, 1);
  // No pose between +x and +y: the xy non-orthogonality has a 1σ of degrees, and the worst
  // direction's predicted error exceeds the 5 mg tolerance.
  EXPECT_GT(r9->misalignment_deg_std(0), 1.0);
  EXPECT_FALSE(r9->accepted);
  ASSERT_FALSE(r9->reasons.empty());
  EXPECT_EQ(r9->reasons.front().code, "predicted_error_high");
  // The sentence says which figure is undetermined and what to do.
  const std::string& why = r9->reasons.front().detail;
  EXPECT_NE(why.find("do not determine the xy non-orthogonality"), std::string::npos) << why;
  EXPECT_NE(why.find("between the x and y axes"), std::string::npos) << why;
  EXPECT_NE(why.find("--model m6"), std::string::npos) << why;
  // ... and whether m6, which these poses determine, is usable as it stands.
  EXPECT_NE(why.find("m6 on these poses is accepted"), std::string::npos) << why;
  EXPECT_NEAR(r9->predicted_error_direction.norm(), 1.0, 1e-9);
}

// The command line of the acceptance criterion, end to end through calibctl.
using calib::test::run_calibctl;

TEST(ReplayCli, CalibctlSolveXsensJson) {
  const auto run = run_calibctl("solve --model m9 --method autocal --units counts --g 9.81744 --format json " +
                                kFixtures + "xsens-mti/xsens_mti.csv");
  EXPECT_EQ(run.status, 0);
  const std::string& out = run.out;
  const auto j = nlohmann::json::parse(out, nullptr, false);
  ASSERT_FALSE(j.is_discarded()) << out.substr(0, 200);
  EXPECT_EQ(j["poses"].size(), 38u);
  EXPECT_LE(j["rms_norm_error_after"].get<double>(), 0.00112);
  EXPECT_EQ(j["g_source"], "given");
  EXPECT_TRUE(j["accepted"].get<bool>());
  EXPECT_TRUE(result_from_json(j).has_value());
}

TEST(ReplayCli, CalibctlSolveTextDefaultGravityIsLabelled) {
  const auto run = run_calibctl("solve --model m6 " + kFixtures + "mpu6050-uncuyo/mpu6050_uncuyo.csv");
  EXPECT_NE(run.out.find("(default: standard gravity"), std::string::npos) << run.out;
  EXPECT_NE(run.out.find("10 still poses"), std::string::npos);
  EXPECT_NE(run.out.find("units counts (inferred"), std::string::npos);
  EXPECT_NE(run.out.find("error floor sigma_p"), std::string::npos);
  EXPECT_NE(run.out.find("verdict: ACCEPTED"), std::string::npos);
  EXPECT_EQ(run.status, 0);
}

TEST(ReplayCli, CalibctlCompareCoversEveryValidPair) {
  const auto run =
      run_calibctl("compare --units counts --g 9.81744 --format json " + kFixtures + "xsens-mti/xsens_mti.csv");
  EXPECT_EQ(run.status, 0);
  const auto j = nlohmann::json::parse(run.out, nullptr, false);
  ASSERT_FALSE(j.is_discarded());
  int pairs = 0;
  for (const auto& row : j["results"]) {
    ++pairs;
    ASSERT_FALSE(row.contains("error")) << row.dump();
    EXPECT_TRUE(row.contains("lopo_rms_mps2"));
    EXPECT_TRUE(row.contains("solve_time_s"));
    EXPECT_TRUE(row.contains("equipment"));
    EXPECT_TRUE(row.contains("warnings"));
    EXPECT_TRUE(row.contains("error_floor_mg"));
    EXPECT_TRUE(row.contains("misalignment_deg_std"));
    const bool known = row["method"] == "known" || row["method"] == "six-position";
    if (known) {
      // Hand-held poses are up to 20° from the canonical axes they are assigned to: the
      // known-orientation methods see a floor of tens of mg and are rejected for the error
      // that predicts.
      EXPECT_FALSE(row["accepted"].get<bool>()) << row.dump();
      bool predicted = false;
      for (const auto& x : row["reasons"]) predicted = predicted || x["code"] == "predicted_error_high";
      EXPECT_TRUE(predicted) << row.dump();
    } else if (row["model"] == "m9" || row["model"] == "m9q") {
      EXPECT_TRUE(row["accepted"].get<bool>()) << row.dump();
    }
  }
  EXPECT_EQ(pairs, 15);
}

TEST(ReplayCli, CalibctlErrorsAreClear) {
  const auto missing = run_calibctl("solve /nonexistent.csv");
  EXPECT_EQ(missing.status, 1);
  const auto bad_pair = run_calibctl("solve --model m12 --method autocal " + kFixtures + "xsens-mti/xsens_mti.csv");
  EXPECT_EQ(bad_pair.status, 1);
}

}  // namespace
}  // namespace calib::solver
