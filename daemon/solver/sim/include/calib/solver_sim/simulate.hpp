// SPDX-License-Identifier: MIT
// Simulated still poses with a known truth, for tests and the efficiency study.
//
// Truth model: u = M a + b + n, M = K⁻¹ = (units_per_g / g)·S·(I + E), S = diag(1 + δ) scale
// errors, E the misalignment (strictly lower-triangular for m9; any off-diagonal for m12),
// a = g d (+ e, the per-pose floor) for a pose with unit "up" direction d, n white Gaussian noise
// per sample.
#pragma once

#include <Eigen/Core>
#include <random>
#include <vector>

#include "calib/solver/types.hpp"

namespace calib::solver_sim {

struct Truth {
  Eigen::Matrix3d k = Eigen::Matrix3d::Identity();  // a = K (u − b)
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
};

struct TruthSpread {
  double units_per_g = 1.0;
  double offset_g = 0.05;  // b uniform in ±offset_g (in g, converted to units)
  double scale = 0.03;     // δ uniform in ±scale
  double misalignment_deg = 0.6;
  bool full = false;      // m12: upper off-diagonal terms too
  bool diagonal = false;  // m6: no misalignment
};

// Pose plans: 6 = ±axes, 12 = icosahedron vertices, 18 = axes + edge midpoints,
// 26 = 18 + cube corners. Other counts: a Fibonacci sphere.
std::vector<Eigen::Vector3d> pose_plan(int n);
Truth random_truth(std::mt19937_64& rng, const TruthSpread& s, double g_mps2);
// One PoseWindow per direction: mean and sample covariance of `samples` noisy samples.
std::vector<solver::PoseWindow> simulate(const Truth& t, const std::vector<Eigen::Vector3d>& dirs, double g_mps2,
                                         double noise_units, int samples, std::mt19937_64& rng, bool attach_directions);
// As above with a sample count per pose and a per-pose error floor: every pose's true specific
// force is g·d + e, e ~ N(0, floor_mps2² I) drawn once per pose (a systematic error that does
// not average away with more samples). floor_mps2 = 0 draws nothing extra.
std::vector<solver::PoseWindow> simulate(const Truth& t, const std::vector<Eigen::Vector3d>& dirs, double g_mps2,
                                         double noise_units, const std::vector<int>& samples, double floor_mps2,
                                         std::mt19937_64& rng, bool attach_directions);

}  // namespace calib::solver_sim
