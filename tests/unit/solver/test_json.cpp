// SPDX-License-Identifier: MIT
// result_to_json / result_from_json: the documented fields exist, round-trip, and malformed
// JSON (missing fields, wrong shapes, non-finite parameters) is refused.
#include <gtest/gtest.h>

#include "calib/solver/result_json.hpp"
#include "calib/solver/solve.hpp"
#include "calib/solver_sim/simulate.hpp"

namespace calib::solver {
namespace {

CalibrationResult sample_result(Model model = Model::kM9q) {
  std::mt19937_64 rng(2);
  const auto t = solver_sim::random_truth(rng, {}, 9.80665);
  auto poses = solver_sim::simulate(t, solver_sim::pose_plan(26), 9.80665, 0.003, 200, rng, false);
  SolveOptions opt;
  opt.model = model;
  auto r = solve(poses, opt);
  EXPECT_TRUE(r.has_value());
  return *r;
}

TEST(ResultJson, HasTheDocumentedFields) {
  const auto j = result_to_json(sample_result());
  for (const char* key : {"model", "method", "matrix", "bias", "matrix_std", "bias_std", "quadratic", "poses",
                          "rms_norm_error_before", "rms_norm_error_after", "crlb", "accepted", "reasons"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_EQ(j["model"], "m9q");
  EXPECT_EQ(j["method"], "autocal");
  EXPECT_EQ(j["matrix"].size(), 3u);
  EXPECT_EQ(j["matrix"][0].size(), 3u);
  EXPECT_EQ(j["crlb"]["bias"].size(), 3u);
  EXPECT_EQ(j["poses"].size(), 26u);
  for (const char* key : {"mean", "n", "residual"}) EXPECT_TRUE(j["poses"][0].contains(key)) << key;
}

TEST(ResultJson, RoundTrips) {
  const auto r = sample_result();
  auto back = result_from_json(result_to_json(r));
  ASSERT_TRUE(back.has_value()) << back.error().message;
  EXPECT_EQ(back->model, r.model);
  EXPECT_EQ(back->method, r.method);
  EXPECT_LT((back->matrix - r.matrix).norm(), 1e-15);
  EXPECT_EQ(back->bias, r.bias);
  EXPECT_EQ(back->quadratic, r.quadratic);
  EXPECT_EQ(back->matrix_std, r.matrix_std);
  EXPECT_EQ(back->bias_crlb, r.bias_crlb);
  EXPECT_EQ(back->accepted, r.accepted);
  EXPECT_EQ(back->poses.size(), r.poses.size());
  EXPECT_EQ(back->covariance.rows(), r.covariance.rows());
  EXPECT_EQ(back->rms_norm_error_after, r.rms_norm_error_after);
  EXPECT_EQ(result_to_json(*back), result_to_json(r));
}

TEST(ResultJson, RefusesMalformedInput) {
  const auto good = result_to_json(sample_result(Model::kM9));
  EXPECT_FALSE(result_from_json(nlohmann::json::array()).has_value());
  for (const char* key : {"model", "matrix", "bias", "accepted"}) {
    auto j = good;
    j.erase(key);
    EXPECT_FALSE(result_from_json(j).has_value()) << key;
  }
  auto j = good;
  j["matrix"][1][1] = nullptr;  // what a NaN serialises to
  EXPECT_FALSE(result_from_json(j).has_value());
  j = good;
  j["bias"] = {1, 2};
  EXPECT_FALSE(result_from_json(j).has_value());
  j = good;
  j["model"] = "m42";
  EXPECT_FALSE(result_from_json(j).has_value());
  j = good;
  j["bias"][0] = "zero";
  EXPECT_FALSE(result_from_json(j).has_value());
}

}  // namespace
}  // namespace calib::solver

namespace calib::solver {
namespace {

TEST(ResultJson, FloorVerdictAndDerivedFieldsRoundTrip) {
  std::mt19937_64 rng(8);
  const auto t = solver_sim::random_truth(rng, {}, 9.80665);
  const auto poses = solver_sim::simulate(t, solver_sim::pose_plan(26), 9.80665, 0.003, std::vector<int>(26, 300),
                                          1.0 * kMgMps2, rng, false);
  auto r = solve(poses, {});
  ASSERT_TRUE(r.has_value());
  const auto j = result_to_json(*r);
  for (const char* key :
       {"error_floor_mg", "error_floor_significant", "predicted_error_mg", "predicted_error_direction", "tolerance_mg",
        "outlier_z_bound", "converged", "scale_factors_std", "misalignment_deg_std", "warnings"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_TRUE(j["poses"][0].contains("z"));
  auto back = result_from_json(j);
  ASSERT_TRUE(back.has_value()) << back.error().message;
  EXPECT_DOUBLE_EQ(back->error_floor_mg, r->error_floor_mg);
  EXPECT_DOUBLE_EQ(back->predicted_error_mg, r->predicted_error_mg);
  EXPECT_EQ(back->predicted_error_direction, r->predicted_error_direction);
  EXPECT_NEAR(r->predicted_error_direction.norm(), 1.0, 1e-12);
  EXPECT_DOUBLE_EQ(back->tolerance_mg, r->tolerance_mg);
  EXPECT_EQ(back->error_floor_significant, r->error_floor_significant);
  EXPECT_EQ(back->scale_factors_std, r->scale_factors_std);
  EXPECT_DOUBLE_EQ(back->poses[3].z, r->poses[3].z);
  EXPECT_EQ(back->warnings.size(), r->warnings.size());
}

}  // namespace
}  // namespace calib::solver
