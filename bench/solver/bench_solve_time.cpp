// SPDX-License-Identifier: MIT
// Solve time per method (Google Benchmark): simulated m9/m12 poses (12 and 26 poses, without
// the leave-one-pose-out refits, which cost one extra fit per pose), and the real Xsens
// recording split into CSV reading, static detection and the m9 autocal solve alone.
#include <benchmark/benchmark.h>

#include <random>
#include <string>

#include "calib/solver/solve.hpp"
#include "calib/solver/static_detector.hpp"
#include "calib/solver_io/csv_recording.hpp"
#include "calib/solver_sim/simulate.hpp"

namespace {
using namespace calib;

std::vector<solver::PoseWindow> sim_poses(int plan, bool known, bool full) {
  std::mt19937_64 rng(42);
  solver_sim::TruthSpread s;
  s.full = full;
  const auto t = solver_sim::random_truth(rng, s, 9.80665);
  return solver_sim::simulate(t, solver_sim::pose_plan(plan), 9.80665, 0.003, 200, rng, known);
}

void run(benchmark::State& state, solver::Model model, solver::Method method, bool lopo) {
  const bool known = method == solver::Method::kKnown || method == solver::Method::kSixPosition;
  const auto poses = sim_poses(static_cast<int>(state.range(0)), known, model == solver::Model::kM12);
  solver::SolveOptions opt;
  opt.model = model;
  opt.method = method;
  opt.compute_lopo = lopo;
  for (auto _ : state) {
    auto r = solver::solve(poses, opt);
    if (!r) state.SkipWithError(r.error().message.c_str());
    benchmark::DoNotOptimize(r);
  }
}

void BM_Autocal_M9(benchmark::State& s) {
  run(s, solver::Model::kM9, solver::Method::kAutocal, false);
}
void BM_Mle_M9(benchmark::State& s) {
  run(s, solver::Model::kM9, solver::Method::kMle, false);
}
void BM_Ellipsoid_M9(benchmark::State& s) {
  run(s, solver::Model::kM9, solver::Method::kEllipsoid, false);
}
void BM_Known_M12(benchmark::State& s) {
  run(s, solver::Model::kM12, solver::Method::kKnown, false);
}
void BM_Autocal_M9q(benchmark::State& s) {
  run(s, solver::Model::kM9q, solver::Method::kAutocal, false);
}
void BM_Autocal_M9_WithLopo(benchmark::State& s) {
  run(s, solver::Model::kM9, solver::Method::kAutocal, true);
}
BENCHMARK(BM_Autocal_M9)->Arg(12)->Arg(26)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Mle_M9)->Arg(12)->Arg(26)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Ellipsoid_M9)->Arg(12)->Arg(26)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Known_M12)->Arg(12)->Arg(26)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Autocal_M9q)->Arg(26)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Autocal_M9_WithLopo)->Arg(12)->Arg(26)->Unit(benchmark::kMicrosecond);

const std::string kXsens = std::string(CALIB_SOURCE_DIR) + "/tests/fixtures/real/xsens-mti/xsens_mti.csv";

void BM_Xsens_ReadCsv(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(solver_io::read_csv_recording(kXsens));
}
void BM_Xsens_Detect(benchmark::State& state) {
  const auto rec = solver_io::read_csv_recording(kXsens);
  for (auto _ : state) benchmark::DoNotOptimize(solver::detect_static(*rec, {}));
}
void BM_Xsens_SolveM9Autocal(benchmark::State& state) {
  const auto rec = solver_io::read_csv_recording(kXsens);
  const auto poses = solver::detect_static_intervals(*rec, {});
  solver::SolveOptions opt;
  opt.g_mps2 = 9.81744;
  opt.quantum_units = 1.0;
  opt.compute_lopo = state.range(0) != 0;
  for (auto _ : state) benchmark::DoNotOptimize(solver::solve(*poses, opt));
}
BENCHMARK(BM_Xsens_ReadCsv)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Xsens_Detect)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Xsens_SolveM9Autocal)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
