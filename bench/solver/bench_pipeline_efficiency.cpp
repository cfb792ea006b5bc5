// SPDX-License-Identifier: MIT
// Full-pipeline efficiency: raw samples streamed at 100 Hz with smooth motion between the still
// poses (u = M a + b + n, a turning along a slerp with a cosine speed profile), then the static
// detector, then solve() — as `calibctl solve` runs on a recording. Pooled RMSE/√CRLB at the
// truth, two bounds:
//   detected: the bound for exactly the still samples the detector kept (the estimator's own
//             efficiency on its input);
//   all still: the bound with every sample of every still phase (what the trims and the
//             detector's margins cost).
//   bench_pipeline_efficiency [RUNS=100] [POSES=12] [MODEL=m9] [METHOD=autocal]
#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>

#include "calib/solver/crlb.hpp"
#include "calib/solver/model.hpp"
#include "calib/solver/solve.hpp"
#include "calib/solver/static_detector.hpp"
#include "calib/solver_sim/simulate.hpp"
#include "calib/solver_sim/streamed_recording.hpp"

namespace {
using namespace calib;

constexpr double kRateHz = 100.0, kStillS = 4.0, kMoveS = 1.5, kNoiseG = 0.003;

solver::Recording stream(const solver_sim::Truth& t, const std::vector<Eigen::Vector3d>& dirs, double g,
                         std::mt19937_64& rng) {
  return solver_sim::streamed_recording(t, dirs, g, kNoiseG, kRateHz, kStillS, kMoveS, rng);
}

double bound_term(const solver::ModelLayout& l, const solver_sim::Truth& t, const std::vector<Eigen::Vector3d>& dirs,
                  const std::vector<int>& n, double g, const Eigen::VectorXd& err, bool known) {
  std::vector<solver::PoseWindow> clean(dirs.size());
  const Eigen::Matrix3d m = t.k.inverse();
  for (std::size_t i = 0; i < dirs.size(); ++i) {
    clean[i].mean = m * (g * dirs[i]) + t.b;
    clean[i].n = n[i];
  }
  solver::FisherInput in;
  in.layout = &l;
  in.theta = l.pack(t.k, t.b);
  in.poses = clean;
  in.sample_cov.assign(dirs.size(), Eigen::Matrix3d::Identity() * kNoiseG * kNoiseG);
  in.directions = dirs;
  in.dtemp.assign(dirs.size(), 0.0);
  in.known_directions = known;
  Eigen::MatrixXd crlb;
  if (!solver::invert_spd(solver::fisher_information(in), crlb)) return NAN;
  double s = 0.0;
  for (int j = 0; j < l.size; ++j) s += err(j) * err(j) / crlb(j, j);
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  const int runs = argc > 1 ? std::stoi(argv[1]) : 100;
  const int plan = argc > 2 ? std::stoi(argv[2]) : 12;
  auto model = solver::parse_model(argc > 3 ? argv[3] : "m9");
  auto method = solver::parse_method(argc > 4 ? argv[4] : "autocal");
  if (!model || !method) return 2;
  const bool known = *method == solver::Method::kKnown || *method == solver::Method::kSixPosition;
  const solver::ModelLayout l = solver::ModelLayout::make(*model, false);
  const auto dirs = solver_sim::pose_plan(plan);
  std::mt19937_64 rng(20261215);
  solver_sim::TruthSpread spread;
  spread.full = *model == solver::Model::kM12;
  solver::SolveOptions opt;
  opt.model = *model;
  opt.method = *method;
  opt.compute_lopo = false;
  double s_det = 0.0, s_all = 0.0, worst = 0.0, kept = 0.0;
  int ok = 0, failures = 0;
  for (int r = 0; r < runs; ++r) {
    const auto t = solver_sim::random_truth(rng, spread, opt.g_mps2);
    const auto rec = stream(t, dirs, opt.g_mps2, rng);
    auto rep = solver::detect_static(rec, {});
    if (!rep || rep->poses.size() != dirs.size()) {
      ++failures;
      continue;
    }
    if (known)
      for (std::size_t i = 0; i < dirs.size(); ++i) rep->poses[i].gravity_dir = dirs[i];
    auto res = solver::solve(rep->poses, opt);
    if (!res) {
      ++failures;
      continue;
    }
    const Eigen::VectorXd err = l.pack(res->matrix, res->bias) - l.pack(t.k, t.b);
    std::vector<int> n_det, n_all(dirs.size(), static_cast<int>(kStillS * kRateHz));
    for (const auto& p : rep->poses) {
      n_det.push_back(p.n);
      kept += p.n / (kStillS * kRateHz);
    }
    const double d = bound_term(l, t, dirs, n_det, opt.g_mps2, err, known);
    s_det += d;
    s_all += bound_term(l, t, dirs, n_all, opt.g_mps2, err, known);
    worst = std::max(worst, std::sqrt(d / l.size));
    ++ok;
  }
  std::printf(
      "%s %s, %d poses, %d runs (%d failed): pooled RMSE/sqrt(CRLB) %.4f against the detected samples' "
      "bound, %.4f against all still samples (detector keeps %.1f %% of each still phase)\n",
      std::string(solver::model_name(*model)).c_str(), std::string(solver::method_name(*method)).c_str(), plan, ok,
      failures, std::sqrt(s_det / (ok * l.size)), std::sqrt(s_all / (ok * l.size)),
      100.0 * kept / (ok * static_cast<double>(dirs.size())));
  return 0;
}
