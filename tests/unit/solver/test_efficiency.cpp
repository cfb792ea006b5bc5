// SPDX-License-Identifier: MIT
// Acceptance study (short form of bench_efficiency): simulated m9 data, 12 poses, 3 mg noise per
// sample, 200 samples per pose, offsets ±50 mg, scale ±3 %, misalignment ±0.6°. autocal and mle
// must reach pooled efficiency RMSE/√CRLB ≤ 1.05, and known (m12, against its own bound) too.
// Fixed seeds, 2000 runs each (the pooled estimate's own spread is ≈ ±0.01 at 2000 runs).
#include <gtest/gtest.h>

#include <cstdio>

#include "calib/solver/solve.hpp"
#include "calib/solver_sim/efficiency.hpp"
#include "calib/solver_sim/simulate.hpp"

namespace calib::solver_sim {
namespace {

EfficiencyConfig acceptance_config(solver::Model model, solver::Method method) {
  EfficiencyConfig c;
  c.model = model;
  c.method = method;
  c.poses = 12;
  c.samples = 200;
  c.noise_g = 0.003;
  c.runs = 2000;
  c.seed = 20240611;
  return c;
}

TEST(Efficiency, AutocalM9MeetsTheBound) {
  const auto st = run_efficiency(acceptance_config(solver::Model::kM9, solver::Method::kAutocal));
  EXPECT_EQ(st.failures, 0);
  EXPECT_LE(st.pooled, 1.05);
  EXPECT_GE(st.pooled, 0.9);  // an estimator beating the bound means a wrong bound
  std::printf("pooled efficiency %.4f\n", st.pooled);
}

TEST(Efficiency, MleM9MeetsTheBound) {
  const auto st = run_efficiency(acceptance_config(solver::Model::kM9, solver::Method::kMle));
  EXPECT_EQ(st.failures, 0);
  EXPECT_LE(st.pooled, 1.05);
  EXPECT_GE(st.pooled, 0.9);
  std::printf("pooled efficiency %.4f\n", st.pooled);
}

TEST(Efficiency, KnownM12MeetsItsBound) {
  const auto st = run_efficiency(acceptance_config(solver::Model::kM12, solver::Method::kKnown));
  EXPECT_EQ(st.failures, 0);
  EXPECT_LE(st.pooled, 1.05);
  EXPECT_GE(st.pooled, 0.9);
  std::printf("pooled efficiency %.4f\n", st.pooled);
}

TEST(Efficiency, SixPositionM12MeetsItsBoundOnSixPoses) {
  auto c = acceptance_config(solver::Model::kM12, solver::Method::kSixPosition);
  c.poses = 6;
  const auto st = run_efficiency(c);
  EXPECT_EQ(st.failures, 0);
  EXPECT_LE(st.pooled, 1.05);
  std::printf("pooled efficiency %.4f\n", st.pooled);
}

// The reported 1σ must describe the actual error: mean of (error/σ)² ≈ 1.
TEST(Efficiency, ReportedSigmaIsHonest) {
  std::mt19937_64 rng(7);
  TruthSpread spread;
  const auto dirs = pose_plan(12);
  solver::SolveOptions opt;
  opt.compute_lopo = false;
  double z2 = 0.0;
  int count = 0;
  for (int run = 0; run < 300; ++run) {
    const Truth t = random_truth(rng, spread, opt.g_mps2);
    const auto poses = simulate(t, dirs, opt.g_mps2, 0.003, 200, rng, false);
    auto r = solver::solve(poses, opt);
    ASSERT_TRUE(r.has_value()) << r.error().message;
    for (int j = 0; j < 3; ++j) {
      z2 += std::pow((r->bias(j) - t.b(j)) / r->bias_std(j), 2);
      z2 += std::pow((r->matrix(j, j) - t.k(j, j)) / r->matrix_std(j, j), 2);
      count += 2;
    }
  }
  const double mean_z2 = z2 / count;
  EXPECT_GT(mean_z2, 0.8);
  EXPECT_LT(mean_z2, 1.25);
  std::printf("mean (error/sigma)^2 = %.4f\n", mean_z2);
}

}  // namespace
}  // namespace calib::solver_sim
