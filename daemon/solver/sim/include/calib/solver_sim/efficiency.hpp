// SPDX-License-Identifier: MIT
// Monte-Carlo efficiency study: RMSE of each estimated parameter over many simulated runs,
// divided by the Cramér–Rao 1σ bound at the truth (norm-only bound for the self-calibration
// methods, known-direction bound for known/six-position). Efficiency 1 = the bound is met.
//   pooled = √( mean over runs and parameters of e_j² / CRLB_jj )
// (per-run normalisation, since the truth and hence the bound change from run to run).
#pragma once

#include <cstdint>
#include <vector>

#include "calib/solver/types.hpp"

namespace calib::solver_sim {

struct EfficiencyConfig {
  solver::Model model = solver::Model::kM9;
  solver::Method method = solver::Method::kAutocal;
  int poses = 12;
  int samples = 200;
  double noise_g = 0.003;    // per sample, per axis
  double units_per_g = 1.0;  // simulate in g
  int runs = 200;
  std::uint64_t seed = 1;
  double g_mps2 = 9.80665;
};

struct EfficiencyStats {
  double pooled = 0.0;
  std::vector<double> per_parameter;  // RMSE_j / √CRLB_j (RMS over runs of the ratio)
  int failures = 0;                   // runs where solve() returned an error
  double mean_solve_s = 0.0;
};

EfficiencyStats run_efficiency(const EfficiencyConfig& c);

}  // namespace calib::solver_sim
