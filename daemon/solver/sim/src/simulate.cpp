// SPDX-License-Identifier: MIT
// Simulated still poses: u = M g d + b + n with M = K⁻¹ = (units_per_g/g)·S·(I + E) (simulate.hpp).
#include "calib/solver_sim/simulate.hpp"

#include <Eigen/LU>
#include <cmath>
#include <numbers>

namespace calib::solver_sim {

std::vector<Eigen::Vector3d> pose_plan(int n) {
  std::vector<Eigen::Vector3d> d;
  auto add_axes = [&] {
    for (int j = 0; j < 3; ++j)
      for (double s : {1.0, -1.0}) {
        Eigen::Vector3d v = Eigen::Vector3d::Zero();
        v(j) = s;
        d.push_back(v);
      }
  };
  if (n == 6) {
    add_axes();
  } else if (n == 12) {
    const double phi = (1.0 + std::sqrt(5.0)) / 2.0;
    for (double a : {1.0, -1.0})
      for (double b : {phi, -phi}) {
        d.push_back(Eigen::Vector3d(0, a, b).normalized());
        d.push_back(Eigen::Vector3d(a, b, 0).normalized());
        d.push_back(Eigen::Vector3d(b, 0, a).normalized());
      }
  } else if (n == 18 || n == 26) {
    add_axes();
    for (int i = 0; i < 3; ++i)
      for (double a : {1.0, -1.0})
        for (double b : {1.0, -1.0}) {
          Eigen::Vector3d v = Eigen::Vector3d::Zero();
          v(i) = a;
          v((i + 1) % 3) = b;
          d.push_back(v.normalized());
        }
    if (n == 26)
      for (double x : {1.0, -1.0})
        for (double y : {1.0, -1.0})
          for (double z : {1.0, -1.0}) d.push_back(Eigen::Vector3d(x, y, z).normalized());
  } else {
    const double golden = std::numbers::pi * (3.0 - std::sqrt(5.0));
    for (int i = 0; i < n; ++i) {
      const double z = 1.0 - 2.0 * (i + 0.5) / n;
      const double r = std::sqrt(1.0 - z * z);
      d.emplace_back(r * std::cos(golden * i), r * std::sin(golden * i), z);
    }
  }
  return d;
}

Truth random_truth(std::mt19937_64& rng, const TruthSpread& s, double g_mps2) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const double mis = s.misalignment_deg * std::numbers::pi / 180.0;
  Eigen::Matrix3d e = Eigen::Matrix3d::Zero();
  if (!s.diagonal)
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c)
        if (r > c || (s.full && r != c)) e(r, c) = mis * u(rng);
  Eigen::Vector3d scale;
  for (int j = 0; j < 3; ++j) scale(j) = 1.0 + s.scale * u(rng);
  const Eigen::Matrix3d m = (s.units_per_g / g_mps2) * scale.asDiagonal() * (Eigen::Matrix3d::Identity() + e);
  Truth t;
  t.k = m.inverse();
  for (int j = 0; j < 3; ++j) t.b(j) = s.offset_g * s.units_per_g * u(rng);
  return t;
}

std::vector<solver::PoseWindow> simulate(const Truth& t, const std::vector<Eigen::Vector3d>& dirs, double g_mps2,
                                         double noise_units, int samples, std::mt19937_64& rng,
                                         bool attach_directions) {
  return simulate(t, dirs, g_mps2, noise_units, std::vector<int>(dirs.size(), samples), 0.0, rng, attach_directions);
}

std::vector<solver::PoseWindow> simulate(const Truth& t, const std::vector<Eigen::Vector3d>& dirs, double g_mps2,
                                         double noise_units, const std::vector<int>& samples, double floor_mps2,
                                         std::mt19937_64& rng, bool attach_directions) {
  std::normal_distribution<double> noise(0.0, noise_units);
  std::normal_distribution<double> unit(0.0, 1.0);
  const Eigen::Matrix3d m = t.k.inverse();
  std::vector<solver::PoseWindow> out;
  for (std::size_t i = 0; i < dirs.size(); ++i) {
    const Eigen::Vector3d& d = dirs[i];
    Eigen::Vector3d a = g_mps2 * d;
    if (floor_mps2 > 0.0) a += floor_mps2 * Eigen::Vector3d(unit(rng), unit(rng), unit(rng));
    const Eigen::Vector3d clean = m * a + t.b;
    const int n = samples[i];
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    Eigen::Matrix3d sq = Eigen::Matrix3d::Zero();
    for (int k = 0; k < n; ++k) {
      const Eigen::Vector3d x(noise(rng), noise(rng), noise(rng));
      sum += x;
      sq += x * x.transpose();
    }
    const Eigen::Vector3d mean = sum / n;
    solver::PoseWindow w;
    w.mean = clean + mean;
    w.cov = (sq - n * mean * mean.transpose()) / (n - 1);
    w.n = n;
    w.temp_c = std::nan("");
    if (attach_directions) w.gravity_dir = d;
    out.push_back(w);
  }
  return out;
}

}  // namespace calib::solver_sim
