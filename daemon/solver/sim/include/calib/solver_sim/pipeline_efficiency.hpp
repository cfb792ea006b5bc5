// SPDX-License-Identifier: MIT
// Full-pipeline efficiency: raw samples streamed at 100 Hz with smooth motion between the still
// poses (solver_sim::streamed_recording), then the static detector, then solve() — as `calibctl
// solve` runs on a recording. Pooled RMSE/√CRLB at the truth against two bounds:
//   detected:  the bound for exactly the still samples the detector kept (the estimator's own
//              efficiency on its input);
//   all still: the bound with every sample of every still phase (adds what the detector's trims
//              and margins cost).
#pragma once

#include <cstdint>

#include "calib/solver/static_detector.hpp"
#include "calib/solver/types.hpp"

namespace calib::solver_sim {

struct PipelineConfig {
  solver::Model model = solver::Model::kM9;
  solver::Method method = solver::Method::kAutocal;
  int poses = 12;
  int runs = 100;
  std::uint64_t seed = 20261215;
  double rate_hz = 100.0;
  double still_s = 4.0;
  double move_s = 1.5;
  double noise_g = 0.003;
  solver::StaticDetectorOptions detector;
};

struct PipelineStats {
  double pooled_detected = 0.0;   // RMSE/√CRLB against the detected samples' bound
  double pooled_all_still = 0.0;  // against the bound with every still sample
  double worst_detected = 0.0;    // largest per-run RMS over parameters of e/√CRLB (detected bound)
  double kept_fraction = 0.0;     // mean share of each still phase the detector kept
  int ok = 0;
  int failures = 0;  // runs where the detector missed or split a pose, or solve() failed
};

PipelineStats run_pipeline_efficiency(const PipelineConfig& c);

}  // namespace calib::solver_sim
