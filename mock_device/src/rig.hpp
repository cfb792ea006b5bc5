// SPDX-License-Identifier: MIT
// Rig (positioner) motion model: the orientation of the fixture relative to the world and
// the specific force and angular rate it imposes on the sensors mounted on it.
//
// A move slerps from the current orientation to the one whose gravity reaction (the
// specific force a still device reads, "gravity" in proto/rig/README.md) matches the
// target, along a minimum-jerk profile s(τ) = 10τ³ − 15τ⁴ + 6τ⁵. The sensor sits on a
// lever arm from the rotation centre and the fixture is lifted slightly during the move, so
// the specific force f = Rᵀ(p̈ + g·e_z) carries real motion acceleration (p̈ by central
// differences of the path), plus tremor: a sum of sinusoids (3–12 Hz, random phases,
// fixed by the seed) scaled to the requested RMS. Each commanded pose is placed with a
// random tilt of exactly the configured placement error, so a known-orientation method
// sees fixture error. Time is seconds on the mock's monotonic clock.
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <optional>
#include <random>
#include <string_view>

#include "calib/result.hpp"

namespace calib::mock {

struct RigStatus {
  bool settled = true;
  bool moving = false;
  Eigen::Vector3d gravity = Eigen::Vector3d::UnitZ();         // commanded direction (unit)
  Eigen::Vector3d actual_gravity = Eigen::Vector3d::UnitZ();  // with placement error (unit)
  double tremor_mps2 = 0.0;
  double tilt_error_deg = 0.0;
};

struct RigKinematics {
  Eigen::Vector3d specific_force_mps2;  // fixture frame
  Eigen::Vector3d omega_dps;            // fixture frame
};

Result<Eigen::Vector3d> pose_gravity(std::string_view name);

class Rig {
 public:
  Rig(std::uint64_t seed, double g_mps2);

  // Starts a move at time t_s towards the gravity direction (need not be unit length).
  Result<void> move(double t_s, const Eigen::Vector3d& gravity, double duration_s, double move_tremor_mps2);
  void set_tilt_error_deg(double deg) { tilt_error_deg_ = deg; }
  void set_tremor_mps2(double mps2) { tremor_mps2_ = mps2; }

  RigStatus status(double t_s) const;
  RigKinematics kinematics(double t_s) const;
  double g_mps2() const noexcept { return g_mps2_; }

 private:
  struct Segment {
    Eigen::Quaterniond from = Eigen::Quaterniond::Identity();
    Eigen::Quaterniond to = Eigen::Quaterniond::Identity();
    double t0_s = 0.0;
    double duration_s = 0.0;
    double tremor_mps2 = 0.0;
  };
  const Segment& segment_at(double t_s) const;
  Eigen::Quaterniond orientation(double t_s) const;
  Eigen::Vector3d position_m(double t_s) const;
  Eigen::Vector3d tremor(double t_s, double rms) const;

  double g_mps2_;
  std::mt19937_64 rng_;
  std::array<Segment, 2> segments_{};  // [1] is the current move, [0] the one before it
  Eigen::Vector3d commanded_ = Eigen::Vector3d::UnitZ();
  double tilt_error_deg_ = 0.0;
  double tremor_mps2_ = 0.0;
  std::array<std::array<double, 3>, 18> tremor_terms_{};  // per axis × 6: freq, phase, axis
};

}  // namespace calib::mock
