// SPDX-License-Identifier: MIT
// Results on the real recordings (tests/fixtures/real) next to the reference numbers of
// their README: every valid model × method, RMS(|a|−g), leave-one-pose-out, 1/K, b, verdict.
#include <cstdio>
#include <string>

#include "calib/solver/solve.hpp"
#include "calib/solver_io/csv_recording.hpp"

namespace {
using namespace calib;

void run_set(const char* title, const std::string& file, double g, double nominal) {
  auto rec = solver_io::read_csv_recording(std::string(CALIB_SOURCE_DIR) + "/tests/fixtures/real/" + file);
  if (!rec) {
    std::printf("%s: %s\n", title, rec.error().message.c_str());
    return;
  }
  auto poses = solver::detect_static_intervals(*rec, {});
  if (!poses) {
    std::printf("%s: %s\n", title, poses.error().message.c_str());
    return;
  }
  std::printf("\n%s: %zu still poses, g = %.5f\n", title, poses->size(), g);
  std::printf("%-5s %-10s %-9s %10s %10s %28s %30s %9s\n", "model", "method", "verdict", "rms", "lopo",
              "1/scale (units per m/s2)", "b (units)", "solve_ms");
  for (solver::Model m : {solver::Model::kM6, solver::Model::kM9, solver::Model::kM9q})
    for (solver::Method me : {solver::Method::kEllipsoid, solver::Method::kAutocal, solver::Method::kMle}) {
      if (!solver::pair_is_valid(m, me, false)) continue;
      solver::SolveOptions o;
      o.model = m;
      o.method = me;
      o.g_mps2 = g;
      o.quantum_units = 1.0;
      o.nominal_units_per_g = nominal;
      auto r = solver::solve(*poses, o);
      if (!r) {
        std::printf("%-5s %-10s error: %s\n", std::string(solver::model_name(m)).c_str(),
                    std::string(solver::method_name(me)).c_str(), r.error().message.c_str());
        continue;
      }
      std::printf("%-5s %-10s %-9s %10.3e %10.3e %9.3f %9.3f %9.3f %10.2f %9.2f %9.2f %9.2f\n",
                  std::string(solver::model_name(m)).c_str(), std::string(solver::method_name(me)).c_str(),
                  r->accepted ? "accepted" : "rejected", r->rms_norm_error_after, r->lopo_rms_mps2,
                  1 / r->scale_factors(0), 1 / r->scale_factors(1), 1 / r->scale_factors(2), r->bias(0), r->bias(1),
                  r->bias(2), 1e3 * r->solve_time_s);
    }
}

}  // namespace

int main() {
  run_set("Xsens MTi (imu_tk data)", "xsens-mti/xsens_mti.csv", 9.81744, 0.0);
  std::printf(
      "reference imu_tk (means): rms 1.12e-03 (samples run), 1/K 414.419 412.032 414.621, "
      "b 33123.8 33275.2 32364.5; datasheet rms 0.0195\n");
  run_set("MPU-6050 (uncuyo)", "mpu6050-uncuyo/mpu6050_uncuyo.csv", 9.80665, 16384.0);
  std::printf(
      "reference authors' fit: 1/K 1661.1 1675.5 1706.7, b 711.5 -358.5 -1840.1, rms 0.0075 on our "
      "intervals\n");
  return 0;
}
