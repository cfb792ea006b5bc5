// SPDX-License-Identifier: MIT
// run_pipeline_efficiency (see pipeline_efficiency.hpp).
#include "calib/solver_sim/pipeline_efficiency.hpp"

#include <cmath>
#include <limits>

#include "calib/solver/crlb.hpp"
#include "calib/solver/model.hpp"
#include "calib/solver/solve.hpp"
#include "calib/solver_sim/simulate.hpp"
#include "calib/solver_sim/streamed_recording.hpp"

namespace calib::solver_sim {
namespace {

// Σ_j e_j² / CRLB_jj at the truth for poses of n[i] samples (NaN when the bound is singular).
double bound_term(const solver::ModelLayout& l, const Truth& t, const std::vector<Eigen::Vector3d>& dirs,
                  const std::vector<int>& n, double g, double noise, const Eigen::VectorXd& err, bool known) {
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
  in.sample_cov.assign(dirs.size(), Eigen::Matrix3d::Identity() * noise * noise);
  in.directions = dirs;
  in.dtemp.assign(dirs.size(), 0.0);
  in.known_directions = known;
  Eigen::MatrixXd crlb;
  if (!solver::invert_spd(solver::fisher_information(in), crlb)) return std::numeric_limits<double>::quiet_NaN();
  double s = 0.0;
  for (int j = 0; j < l.size; ++j) s += err(j) * err(j) / crlb(j, j);
  return s;
}

}  // namespace

PipelineStats run_pipeline_efficiency(const PipelineConfig& c) {
  const bool known = c.method == solver::Method::kKnown || c.method == solver::Method::kSixPosition;
  const solver::ModelLayout l = solver::ModelLayout::make(c.model, false);
  const auto dirs = pose_plan(c.poses);
  std::mt19937_64 rng(c.seed);
  TruthSpread spread;
  spread.full = c.model == solver::Model::kM12;
  solver::SolveOptions opt;
  opt.model = c.model;
  opt.method = c.method;
  opt.compute_lopo = false;
  opt.advise_models = false;
  const int still_samples = static_cast<int>(std::lround(c.still_s * c.rate_hz));
  PipelineStats st;
  double s_det = 0.0, s_all = 0.0, kept = 0.0;
  for (int r = 0; r < c.runs; ++r) {
    const auto t = random_truth(rng, spread, opt.g_mps2);
    const auto rec = streamed_recording(t, dirs, opt.g_mps2, c.noise_g, c.rate_hz, c.still_s, c.move_s, rng);
    auto rep = solver::detect_static(rec, c.detector);
    if (!rep || rep->poses.size() != dirs.size()) {
      ++st.failures;
      continue;
    }
    if (known)
      for (std::size_t i = 0; i < dirs.size(); ++i) rep->poses[i].gravity_dir = dirs[i];
    auto res = solver::solve(rep->poses, opt);
    if (!res) {
      ++st.failures;
      continue;
    }
    const Eigen::VectorXd err = l.pack(res->matrix, res->bias) - l.pack(t.k, t.b);
    std::vector<int> n_det, n_all(dirs.size(), still_samples);
    for (const auto& p : rep->poses) {
      n_det.push_back(p.n);
      kept += p.n / static_cast<double>(still_samples);
    }
    const double d = bound_term(l, t, dirs, n_det, opt.g_mps2, c.noise_g, err, known);
    s_det += d;
    s_all += bound_term(l, t, dirs, n_all, opt.g_mps2, c.noise_g, err, known);
    st.worst_detected = std::max(st.worst_detected, std::sqrt(d / l.size));
    ++st.ok;
  }
  if (st.ok > 0) {
    st.pooled_detected = std::sqrt(s_det / (st.ok * l.size));
    st.pooled_all_still = std::sqrt(s_all / (st.ok * l.size));
    st.kept_fraction = kept / (st.ok * static_cast<double>(dirs.size()));
  }
  return st;
}

}  // namespace calib::solver_sim
