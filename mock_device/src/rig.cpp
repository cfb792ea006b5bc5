// SPDX-License-Identifier: MIT
// Rig motion model (see rig.hpp).
#include "rig.hpp"

#include <cmath>
#include <numbers>

namespace calib::mock {
namespace {

constexpr int kTremorTerms = 6;  // sinusoids per axis
constexpr double kLeverArm_m[3] = {0.06, 0.04, 0.10};
constexpr double kLift_m = 0.02;

double min_jerk(double tau) {
  if (tau <= 0.0) return 0.0;
  if (tau >= 1.0) return 1.0;
  return tau * tau * tau * (10.0 - 15.0 * tau + 6.0 * tau * tau);
}

// Rotation (body frame) taking direction `from` onto `to`; antipodal: about any perpendicular.
Eigen::Quaterniond rotation_between(const Eigen::Vector3d& from, const Eigen::Vector3d& to) {
  const double c = from.dot(to);
  if (c < -1.0 + 1e-12) {
    Eigen::Vector3d axis = from.cross(Eigen::Vector3d::UnitX());
    if (axis.norm() < 1e-6) axis = from.cross(Eigen::Vector3d::UnitY());
    return Eigen::Quaterniond(Eigen::AngleAxisd(std::numbers::pi, axis.normalized()));
  }
  return Eigen::Quaterniond::FromTwoVectors(from, to);
}

}  // namespace

Result<Eigen::Vector3d> pose_gravity(std::string_view name) {
  if (name.size() != 2 || (name[0] != '+' && name[0] != '-')) {
    return fail(ErrorCode::kInvalidArgument, "pose must be one of +x -x +y -y +z -z");
  }
  const double sign = name[0] == '+' ? 1.0 : -1.0;
  switch (name[1]) {
    case 'x':
      return Eigen::Vector3d(sign, 0, 0);
    case 'y':
      return Eigen::Vector3d(0, sign, 0);
    case 'z':
      return Eigen::Vector3d(0, 0, sign);
    default:
      return fail(ErrorCode::kInvalidArgument, "pose must be one of +x -x +y -y +z -z");
  }
}

Rig::Rig(std::uint64_t seed, double g_mps2) : g_mps2_(g_mps2), rng_(seed ^ 0x5269675275ULL) {
  std::uniform_real_distribution<double> freq(3.0, 12.0);
  std::uniform_real_distribution<double> phase(0.0, 2.0 * std::numbers::pi);
  for (auto& term : tremor_terms_) term = {freq(rng_), phase(rng_), 0.0};
}

Result<void> Rig::move(double t_s, const Eigen::Vector3d& gravity, double duration_s, double move_tremor_mps2) {
  if (!gravity.allFinite() || gravity.norm() < 1e-9) {
    return fail(ErrorCode::kInvalidArgument, "gravity must be a finite non-zero vector");
  }
  if (!std::isfinite(duration_s) || duration_s < 0.0 || duration_s > 600.0) {
    return fail(ErrorCode::kInvalidArgument, "duration_s must be in [0, 600]");
  }
  if (!std::isfinite(move_tremor_mps2) || move_tremor_mps2 < 0.0 || move_tremor_mps2 > 50.0) {
    return fail(ErrorCode::kInvalidArgument, "tremor_mps2 must be in [0, 50]");
  }
  commanded_ = gravity.normalized();
  Eigen::Vector3d target = commanded_;
  if (tilt_error_deg_ > 0.0) {  // placement error: tilt of exactly that size, random azimuth
    Eigen::Vector3d perp = commanded_.unitOrthogonal();
    const double az = std::uniform_real_distribution<double>(0.0, 2.0 * std::numbers::pi)(rng_);
    perp = Eigen::AngleAxisd(az, commanded_) * perp;
    target = Eigen::AngleAxisd(tilt_error_deg_ * std::numbers::pi / 180.0, perp) * commanded_;
  }
  const Eigen::Quaterniond now = orientation(t_s);
  // still reading d = Rᵀ e_z; new R' = R·Q with Q·target = d_now.
  const Eigen::Vector3d d_now = now.conjugate() * Eigen::Vector3d::UnitZ();
  Segment seg;
  seg.from = now;
  seg.to = (now * rotation_between(target, d_now)).normalized();
  seg.t0_s = t_s;
  seg.duration_s = duration_s;
  seg.tremor_mps2 = move_tremor_mps2;
  segments_[0] = segments_[1];
  segments_[1] = seg;
  return {};
}

const Rig::Segment& Rig::segment_at(double t_s) const {
  return t_s >= segments_[1].t0_s ? segments_[1] : segments_[0];
}

Eigen::Quaterniond Rig::orientation(double t_s) const {
  const Segment& s = segment_at(t_s);
  if (s.duration_s <= 0.0) return t_s >= s.t0_s ? s.to : s.from;
  return s.from.slerp(min_jerk((t_s - s.t0_s) / s.duration_s), s.to);
}

Eigen::Vector3d Rig::position_m(double t_s) const {
  const Segment& s = segment_at(t_s);
  double lift = 0.0;
  if (s.duration_s > 0.0) {
    const double tau = (t_s - s.t0_s) / s.duration_s;
    if (tau > 0.0 && tau < 1.0) lift = kLift_m * std::pow(std::sin(std::numbers::pi * tau), 2);
  }
  return orientation(t_s) * Eigen::Vector3d(kLeverArm_m[0], kLeverArm_m[1], kLeverArm_m[2]) +
         Eigen::Vector3d(0, 0, lift);
}

Eigen::Vector3d Rig::tremor(double t_s, double rms) const {
  Eigen::Vector3d out = Eigen::Vector3d::Zero();
  if (rms <= 0.0) return out;
  const double amp = rms * std::sqrt(2.0 / kTremorTerms);
  for (int axis = 0; axis < 3; ++axis) {
    for (int k = 0; k < kTremorTerms; ++k) {
      const auto& term = tremor_terms_[static_cast<std::size_t>(axis) * kTremorTerms + static_cast<std::size_t>(k)];
      out[axis] += amp * std::sin(2.0 * std::numbers::pi * term[0] * t_s + term[1]);
    }
  }
  return out;
}

RigStatus Rig::status(double t_s) const {
  RigStatus st;
  const Segment& s = segments_[1];
  st.settled = t_s >= s.t0_s + s.duration_s;
  st.moving = !st.settled;
  st.gravity = commanded_;
  st.actual_gravity = s.to.conjugate() * Eigen::Vector3d::UnitZ();
  st.tremor_mps2 = tremor_mps2_;
  st.tilt_error_deg = tilt_error_deg_;
  return st;
}

RigKinematics Rig::kinematics(double t_s) const {
  constexpr double kStep_s = 1e-3;  // central differences
  const Eigen::Quaterniond q = orientation(t_s);
  const Segment& s = segment_at(t_s);
  const bool in_move = s.duration_s > 0.0 && t_s > s.t0_s && t_s < s.t0_s + s.duration_s;
  Eigen::Vector3d accel_world = Eigen::Vector3d::Zero();
  Eigen::Vector3d omega = Eigen::Vector3d::Zero();
  if (in_move) {
    accel_world = (position_m(t_s + kStep_s) - 2.0 * position_m(t_s) + position_m(t_s - kStep_s)) / (kStep_s * kStep_s);
    const Eigen::AngleAxisd rel(orientation(t_s - kStep_s).conjugate() * orientation(t_s + kStep_s));
    omega = rel.axis() * rel.angle() / (2.0 * kStep_s) * 180.0 / std::numbers::pi;
  }
  const double rms = tremor_mps2_ + (in_move ? s.tremor_mps2 : 0.0);
  const Eigen::Vector3d f_world = accel_world + Eigen::Vector3d(0, 0, g_mps2_) + tremor(t_s, rms);
  return {q.conjugate() * f_world, omega};
}

}  // namespace calib::mock
