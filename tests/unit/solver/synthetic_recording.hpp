// SPDX-License-Identifier: MIT
// Test helper: a synthetic recording that holds each direction still for still_s, then turns
// smoothly (over move_s) to the next, with white noise; u = M g d + b + noise.
#pragma once

#include <Eigen/Geometry>
#include <cmath>
#include <random>
#include <vector>

#include "calib/solver/static_detector.hpp"
#include "calib/solver_sim/streamed_recording.hpp"

namespace calib::solver_test {

inline solver::Recording make_recording(const solver_sim::Truth& t, const std::vector<Eigen::Vector3d>& dirs, double g,
                                        double noise, double rate_hz, double still_s, double move_s, unsigned seed) {
  std::mt19937_64 rng(seed);
  return solver_sim::streamed_recording(t, dirs, g, noise, rate_hz, still_s, move_s, rng);
}

}  // namespace calib::solver_test
