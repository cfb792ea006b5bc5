// SPDX-License-Identifier: MIT
// Efficiency study: Monte-Carlo RMSE / √CRLB for each method on simulated data with known truth,
// for 6/12/18/26-pose plans and several noise levels (200 samples per pose, offsets ±50 mg,
// scale ±3 %, misalignment ±0.6°). Usage: bench_efficiency [runs=200]
#include <cstdio>
#include <cstdlib>

#include "calib/solver_sim/efficiency.hpp"

int main(int argc, char** argv) {
  using namespace calib;
  const int runs = argc > 1 ? std::atoi(argv[1]) : 200;
  struct Case {
    solver::Model model;
    solver::Method method;
  };
  const Case cases[] = {
      {solver::Model::kM9, solver::Method::kAutocal},      {solver::Model::kM9, solver::Method::kMle},
      {solver::Model::kM9, solver::Method::kEllipsoid},    {solver::Model::kM6, solver::Method::kAutocal},
      {solver::Model::kM9, solver::Method::kKnown},        {solver::Model::kM12, solver::Method::kKnown},
      {solver::Model::kM12, solver::Method::kSixPosition}, {solver::Model::kM6, solver::Method::kSixPosition},
  };
  std::printf("runs=%d  samples/pose=200  efficiency = RMSE/sqrt(CRLB), pooled over K and b entries\n", runs);
  std::printf("%-5s %-13s %5s %8s %9s %9s %9s %10s\n", "model", "method", "poses", "noise_mg", "pooled", "max_param",
              "failures", "solve_ms");
  for (const Case& c : cases) {
    for (int poses : {6, 12, 18, 26}) {
      if (c.method == solver::Method::kSixPosition && poses != 6) continue;
      if ((c.method == solver::Method::kAutocal || c.method == solver::Method::kMle ||
           c.method == solver::Method::kEllipsoid) &&
          c.model != solver::Model::kM6 && poses < 9)
        continue;
      if (c.model == solver::Model::kM6 && c.method == solver::Method::kAutocal && poses < 6) continue;
      for (double noise_mg : {1.0, 3.0, 10.0}) {
        solver_sim::EfficiencyConfig cfg;
        cfg.model = c.model;
        cfg.method = c.method;
        cfg.poses = poses;
        cfg.noise_g = noise_mg * 1e-3;
        cfg.runs = runs;
        cfg.seed = 1000u + static_cast<unsigned>(poses) * 7u + static_cast<unsigned>(noise_mg);
        const auto st = solver_sim::run_efficiency(cfg);
        double mx = 0.0;
        for (double e : st.per_parameter) mx = e > mx ? e : mx;
        std::printf("%-5s %-13s %5d %8.1f %9.4f %9.4f %9d %10.3f\n", std::string(solver::model_name(c.model)).c_str(),
                    std::string(solver::method_name(c.method)).c_str(), poses, noise_mg, st.pooled, mx, st.failures,
                    1e3 * st.mean_solve_s);
      }
    }
  }
  return 0;
}
