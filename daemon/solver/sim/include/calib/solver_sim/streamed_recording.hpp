// SPDX-License-Identifier: MIT
// A synthetic raw recording as a logger streams it: each direction held still for still_s, then a
// smooth turn (over move_s) to the next, with white noise; u = K⁻¹ g d + b + noise. Used by the
// detector tests and the full-pipeline efficiency bench.
#pragma once

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include "calib/solver/static_detector.hpp"
#include "calib/solver_sim/simulate.hpp"

namespace calib::solver_sim {

inline solver::Recording streamed_recording(const Truth& t, const std::vector<Eigen::Vector3d>& dirs, double g,
                                            double noise, double rate_hz, double still_s, double move_s,
                                            std::mt19937_64& rng) {
  std::normal_distribution<double> nd(0.0, noise);
  const Eigen::Matrix3d m = t.k.inverse();
  solver::Recording rec;
  double time = 0.0;
  auto push = [&](const Eigen::Vector3d& d) {
    rec.t_s.push_back(time);
    rec.accel.push_back(m * (g * d) + t.b + Eigen::Vector3d(nd(rng), nd(rng), nd(rng)));
    time += 1.0 / rate_hz;
  };
  for (std::size_t i = 0; i < dirs.size(); ++i) {
    for (int k = 0; k < static_cast<int>(still_s * rate_hz); ++k) push(dirs[i]);
    if (i + 1 == dirs.size()) break;
    const Eigen::Quaterniond q = Eigen::Quaterniond::FromTwoVectors(dirs[i], dirs[i + 1]);
    const int steps = static_cast<int>(move_s * rate_hz);
    for (int k = 1; k <= steps; ++k) {
      const double s = 0.5 - 0.5 * std::cos(std::numbers::pi * k / steps);
      push(Eigen::Quaterniond::Identity().slerp(s, q) * dirs[i]);
    }
  }
  return rec;
}

}  // namespace calib::solver_sim
