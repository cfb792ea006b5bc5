// SPDX-License-Identifier: MIT
// Monte-Carlo study of the per-pose error floor σ_p (error_floor.hpp), label `study`: on simulations
// with a known floor of 0, 0.3 and 1 mg the REML estimate is unbiased enough, the reported 1σ covers
// the truth at its nominal rate (68.3 % ± 10 %, 500 runs each), and the floor-aware weights beat
// count weights when the poses' lengths differ widely. Thousands of solves: run in optimised builds
// only (CI's sanitizer stages skip the label). The longer study is bench/solver/bench_floor.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "calib/solver/solve.hpp"
#include "calib/solver_sim/simulate.hpp"

namespace calib::solver {
namespace {

struct Coverage {
  double inside_1s = 0.0;  // fraction of |error| ≤ 1σ over runs and parameters
  double mean_floor_mg = 0.0;
  double rmse_b = 0.0;  // RMSE of the bias, input units
  int runs = 0;
};

Coverage study(double floor_mg, int runs, bool estimate_floor, bool uneven, unsigned seed) {
  std::mt19937_64 rng(seed);
  solver_sim::TruthSpread spread;
  const auto dirs = solver_sim::pose_plan(26);
  std::vector<int> samples(dirs.size(), 200);
  std::uniform_real_distribution<double> log_n(std::log(100.0), std::log(4000.0));
  SolveOptions opt;
  opt.model = Model::kM9;
  opt.compute_lopo = false;
  opt.estimate_floor = estimate_floor;
  Coverage c;
  int inside = 0, count = 0;
  double sb = 0.0;
  for (int run = 0; run < runs; ++run) {
    const auto t = solver_sim::random_truth(rng, spread, opt.g_mps2);
    // Uneven poses: 1 to 40 s at 100 Hz, as when an operator holds some poses much longer.
    if (uneven)
      for (int& n : samples) n = static_cast<int>(std::exp(log_n(rng)));
    const auto poses = solver_sim::simulate(t, dirs, opt.g_mps2, 0.003, samples, floor_mg * kMgMps2, rng, false);
    auto r = solve(poses, opt);
    EXPECT_TRUE(r.has_value()) << r.error().message;
    if (!r) continue;
    ++c.runs;
    c.mean_floor_mg += r->error_floor_mg;
    for (int j = 0; j < 3; ++j) {
      inside += std::abs(r->bias(j) - t.b(j)) <= r->bias_std(j) ? 1 : 0;
      for (int k = 0; k <= j; ++k) inside += std::abs(r->matrix(j, k) - t.k(j, k)) <= r->matrix_std(j, k) ? 1 : 0;
      count += 1 + j + 1;
      sb += std::pow(r->bias(j) - t.b(j), 2);
    }
  }
  c.inside_1s = static_cast<double>(inside) / count;
  c.mean_floor_mg /= c.runs;
  c.rmse_b = std::sqrt(sb / (3.0 * c.runs));
  return c;
}

TEST(ErrorFloor, EstimateAndOneSigmaAreCalibrated) {
  for (double floor_mg : {0.0, 0.3, 1.0}) {
    const Coverage c = study(floor_mg, 500, true, false, 11);
    std::printf("floor %.1f mg: estimated mean %.3f mg, 1-sigma coverage %.3f\n", floor_mg, c.mean_floor_mg,
                c.inside_1s);
    EXPECT_EQ(c.runs, 500);
    EXPECT_NEAR(c.inside_1s, 0.6827, 0.068) << floor_mg;
    if (floor_mg > 0.0)
      EXPECT_NEAR(c.mean_floor_mg, floor_mg, 0.2 * floor_mg) << floor_mg;
    else
      EXPECT_LT(c.mean_floor_mg, 0.1);
  }
}

TEST(ErrorFloor, FloorAwareWeightsBeatCountWeights) {
  // Poses of 100 to 4000 samples and a 1 mg floor: count weights trust the long poses up to 40:1
  // although their systematic error is as large as any other's.
  const Coverage aware = study(1.0, 300, true, true, 5);
  const Coverage counts = study(1.0, 300, false, true, 5);
  std::printf("bias RMSE: floor-aware %.4g, count weights %.4g\n", aware.rmse_b, counts.rmse_b);
  EXPECT_LT(aware.rmse_b, 0.9 * counts.rmse_b);
  EXPECT_NEAR(aware.inside_1s, 0.6827, 0.068);
}

}  // namespace
}  // namespace calib::solver
