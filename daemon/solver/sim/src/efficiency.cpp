// SPDX-License-Identifier: MIT
// Monte-Carlo efficiency: RMSE_j / √CRLB_j pooled over parameters (see efficiency.hpp).
#include "calib/solver_sim/efficiency.hpp"

#include <cmath>
#include <limits>

#include "calib/solver/crlb.hpp"
#include "calib/solver/model.hpp"
#include "calib/solver/solve.hpp"
#include "calib/solver_sim/simulate.hpp"

namespace calib::solver_sim {

EfficiencyStats run_efficiency(const EfficiencyConfig& c) {
  using namespace calib::solver;
  const ModelLayout layout = ModelLayout::make(c.model, false);
  const bool known = c.method == Method::kKnown || c.method == Method::kSixPosition;
  TruthSpread spread;
  spread.units_per_g = c.units_per_g;
  spread.full = c.model == Model::kM12;
  spread.diagonal = c.model == Model::kM6;
  const auto dirs = pose_plan(c.poses);
  const double noise_units = c.noise_g * c.units_per_g;
  std::mt19937_64 rng(c.seed);
  SolveOptions opt;
  opt.model = c.model;
  opt.method = c.method;
  opt.g_mps2 = c.g_mps2;
  opt.compute_lopo = false;
  EfficiencyStats st;
  std::vector<double> sum(static_cast<std::size_t>(layout.size), 0.0);
  int ok = 0;
  for (int run = 0; run < c.runs; ++run) {
    const Truth t = random_truth(rng, spread, c.g_mps2);
    const auto poses = simulate(t, dirs, c.g_mps2, noise_units, c.samples, rng, known);
    auto r = solve(poses, opt);
    if (!r) {
      ++st.failures;
      continue;
    }
    st.mean_solve_s += r->solve_time_s;
    // Bound at the truth, with the true noise.
    std::vector<PoseWindow> clean = poses;
    const Eigen::Matrix3d m = t.k.inverse();
    for (std::size_t i = 0; i < clean.size(); ++i) clean[i].mean = m * (c.g_mps2 * dirs[i]) + t.b;
    FisherInput in;
    in.layout = &layout;
    in.theta = layout.pack(t.k, t.b);
    in.poses = clean;
    in.sample_cov.assign(clean.size(), Eigen::Matrix3d::Identity() * noise_units * noise_units);
    in.directions = dirs;
    in.dtemp.assign(clean.size(), 0.0);
    in.known_directions = known;
    Eigen::MatrixXd crlb;
    if (!invert_spd(fisher_information(in), crlb)) {
      ++st.failures;
      continue;
    }
    const Eigen::VectorXd est = layout.pack(r->matrix, r->bias);
    const Eigen::VectorXd err = est - in.theta;
    for (int j = 0; j < layout.size; ++j) sum[static_cast<std::size_t>(j)] += err(j) * err(j) / crlb(j, j);
    ++ok;
  }
  double pooled = 0.0;
  for (double s : sum) {
    st.per_parameter.push_back(ok > 0 ? std::sqrt(s / ok) : NAN);
    pooled += s;
  }
  st.pooled = ok > 0 ? std::sqrt(pooled / (ok * layout.size)) : std::numeric_limits<double>::quiet_NaN();
  st.mean_solve_s = ok > 0 ? st.mean_solve_s / ok : 0.0;
  return st;
}

}  // namespace calib::solver_sim
