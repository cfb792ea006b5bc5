// SPDX-License-Identifier: MIT
// Calibration of the per-pose error floor σ_p and of the reported 1σ (the long form of
// tests/unit/solver/test_floor.cpp): simulated sensors with a known floor of 0, 0.3 and 1 mg,
// 3 mg sample noise, 26 poses of 100–4000 samples (log-uniform), m9 autocal and m12 known.
// Prints the mean estimated σ_p, the coverage of the truth by ±1σ and ±2σ (nominal 68.3 % and
// 95.4 %) pooled over parameters, and the RMSE of the floor-aware fit against count weights.
//   bench_floor [RUNS=2000]
#include <cmath>
#include <cstdio>
#include <string>

#include "calib/solver/model.hpp"
#include "calib/solver/solve.hpp"
#include "calib/solver_sim/simulate.hpp"

namespace {
using namespace calib;

struct Stats {
  double floor_mg = 0.0, in1 = 0.0, in2 = 0.0, sq = 0.0;
  int runs = 0, failures = 0, accepted = 0;
};

Stats run(solver::Model model, solver::Method method, double floor_mg, bool estimate, int runs, unsigned seed) {
  const bool known = method == solver::Method::kKnown;
  std::mt19937_64 rng(seed);
  solver_sim::TruthSpread spread;
  spread.full = model == solver::Model::kM12;
  const auto dirs = solver_sim::pose_plan(26);
  std::uniform_real_distribution<double> log_n(std::log(100.0), std::log(4000.0));
  solver::SolveOptions opt;
  opt.model = model;
  opt.method = method;
  opt.compute_lopo = false;
  opt.estimate_floor = estimate;
  const solver::ModelLayout l = solver::ModelLayout::make(model, false);
  Stats s;
  long inside1 = 0, inside2 = 0, count = 0;
  for (int r = 0; r < runs; ++r) {
    const auto t = solver_sim::random_truth(rng, spread, opt.g_mps2);
    std::vector<int> n(dirs.size());
    for (int& k : n) k = static_cast<int>(std::exp(log_n(rng)));
    const auto poses = solver_sim::simulate(t, dirs, opt.g_mps2, 0.003, n, floor_mg * solver::kMgMps2, rng, known);
    auto res = solver::solve(poses, opt);
    if (!res) {
      ++s.failures;
      continue;
    }
    ++s.runs;
    s.accepted += res->accepted ? 1 : 0;
    s.floor_mg += res->error_floor_mg;
    const Eigen::VectorXd est = l.pack(res->matrix, res->bias), truth = l.pack(t.k, t.b);
    for (int j = 0; j < l.size; ++j) {
      const double e = std::abs(est(j) - truth(j)), sd = std::sqrt(res->covariance(j, j));
      inside1 += e <= sd ? 1 : 0;
      inside2 += e <= 2.0 * sd ? 1 : 0;
      const double scale = j < l.k_count ? std::abs(t.k(0, 0)) : 1.0;  // K relative to its scale, b in g
      s.sq += e * e / (scale * scale);
      ++count;
    }
  }
  s.floor_mg /= std::max(s.runs, 1);
  s.in1 = static_cast<double>(inside1) / static_cast<double>(count);
  s.in2 = static_cast<double>(inside2) / static_cast<double>(count);
  s.sq = std::sqrt(s.sq / static_cast<double>(count));
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  const int runs = argc > 1 ? std::stoi(argv[1]) : 2000;
  std::printf("%-12s %8s %12s %9s %9s %9s %14s %14s\n", "model/method", "floor mg", "est. floor", "1s cover",
              "2s cover", "accepted", "RMSE", "count-weights");
  for (auto [model, method, name] : {std::tuple{solver::Model::kM9, solver::Method::kAutocal, "m9 autocal"},
                                     std::tuple{solver::Model::kM12, solver::Method::kKnown, "m12 known"}}) {
    for (double floor_mg : {0.0, 0.3, 1.0}) {
      const Stats a = run(model, method, floor_mg, true, runs, 17);
      const Stats c = run(model, method, floor_mg, false, runs, 17);
      std::printf("%-12s %8.1f %12.3f %9.3f %9.3f %9.3f %14.4g %14.4g%s\n", name, floor_mg, a.floor_mg, a.in1, a.in2,
                  static_cast<double>(a.accepted) / a.runs, a.sq, c.sq, a.failures + c.failures ? "  (failures)" : "");
    }
  }
  std::printf(
      "nominal coverage 0.683 (1 sigma), 0.954 (2 sigma); RMSE pooled over parameters: K entries relative to K00, b in "
      "g\n");
  return 0;
}
