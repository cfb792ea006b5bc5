// SPDX-License-Identifier: MIT
// Full-pipeline efficiency (solver_sim::run_pipeline_efficiency): raw samples streamed at 100 Hz
// with smooth motion between the still poses → static detector → solve(), pooled RMSE/√CRLB
// against the bound of the samples the detector kept and against the bound with every still
// sample. Then what each trim costs: the same runs (same seed) with the detector's end trim
// (trim_s) and its window (window_s, whose half-width is the margin kept from the motion) reduced.
//   bench_pipeline_efficiency [RUNS=100] [POSES=12] [MODEL=m9] [METHOD=autocal]
#include <cstdio>
#include <string>

#include "calib/solver/solve.hpp"
#include "calib/solver_sim/pipeline_efficiency.hpp"

int main(int argc, char** argv) {
  using namespace calib;
  solver_sim::PipelineConfig c;
  c.runs = argc > 1 ? std::stoi(argv[1]) : 100;
  c.poses = argc > 2 ? std::stoi(argv[2]) : 12;
  auto model = solver::parse_model(argc > 3 ? argv[3] : "m9");
  auto method = solver::parse_method(argc > 4 ? argv[4] : "autocal");
  if (!model || !method) return 2;
  c.model = *model;
  c.method = *method;
  std::printf("%s %s, %d poses, %d runs, %.0f s still + %.1f s turns at %.0f Hz, %.0f mg noise\n",
              std::string(solver::model_name(c.model)).c_str(), std::string(solver::method_name(c.method)).c_str(),
              c.poses, c.runs, c.still_s, c.move_s, c.rate_hz, 1e3 * c.noise_g);
  std::printf("%-28s %8s %10s %10s %8s %7s\n", "detector", "kept %", "eff det", "eff all", "worst", "failed");
  struct Variant {
    const char* name;
    double window_s, trim_s;
  };
  for (const Variant& v : {Variant{"default (window 1 s, trim 0.3 s)", 1.0, 0.3}, Variant{"trim 0.15 s", 1.0, 0.15},
                           Variant{"trim 0", 1.0, 0.0}, Variant{"window 0.5 s, trim 0.3 s", 0.5, 0.3},
                           Variant{"window 0.5 s, trim 0", 0.5, 0.0}}) {
    c.detector.window_s = v.window_s;
    c.detector.trim_s = v.trim_s;
    const auto st = solver_sim::run_pipeline_efficiency(c);
    std::printf("%-28s %8.1f %10.4f %10.4f %8.3f %4d/%d\n", v.name, 100.0 * st.kept_fraction, st.pooled_detected,
                st.pooled_all_still, st.worst_detected, st.failures, c.runs);
  }
  return 0;
}
