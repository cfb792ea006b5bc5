// SPDX-License-Identifier: MIT
// Every method recovers a known truth from simulated poses, within a few reported σ, and the
// result carries its uncertainty, CRLB, residuals and verdict.
#include <gtest/gtest.h>

#include <Eigen/LU>
#include <cmath>

#include "calib/solver/gravity.hpp"
#include "calib/solver/solve.hpp"
#include "calib/solver_sim/simulate.hpp"

namespace calib::solver {
namespace {

using solver_sim::Truth;

struct Sim {
  Truth truth;
  std::vector<PoseWindow> poses;
};

Sim simulate(int plan, bool full, bool diagonal, bool attach, unsigned seed, double noise = 0.003) {
  std::mt19937_64 rng(seed);
  solver_sim::TruthSpread s;
  s.full = full;
  s.diagonal = diagonal;
  Sim out;
  out.truth = solver_sim::random_truth(rng, s, kStandardGravityMps2);
  out.poses =
      solver_sim::simulate(out.truth, solver_sim::pose_plan(plan), kStandardGravityMps2, noise, 200, rng, attach);
  return out;
}

void expect_recovers(const CalibrationResult& r, const Truth& t, double k_sigmas = 5.0) {
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(r.bias(i), t.b(i), k_sigmas * r.bias_std(i) + 1e-12) << "bias " << i;
    for (int j = 0; j < 3; ++j)
      if (r.matrix_std(i, j) > 0.0) {
        EXPECT_NEAR(r.matrix(i, j), t.k(i, j), k_sigmas * r.matrix_std(i, j)) << "K" << i << j;
      }
  }
  EXPECT_TRUE(r.accepted) << (r.reasons.empty() ? "" : r.reasons[0].code + ": " + r.reasons[0].detail);
  EXPECT_GT(r.bias_crlb.minCoeff(), 0.0);
  EXPECT_LE(r.bias_crlb(0), r.bias_std(0) * (1 + 1e-9));
}

struct Case {
  Model model;
  Method method;
  int plan;
};

class MethodRecovery : public ::testing::TestWithParam<Case> {};

TEST_P(MethodRecovery, RecoversTruth) {
  const Case c = GetParam();
  const bool full = c.model == Model::kM12;
  const bool known = c.method == Method::kKnown || c.method == Method::kSixPosition;
  const Sim s = simulate(c.plan, full, c.model == Model::kM6, known, 11);
  SolveOptions opt;
  opt.model = c.model;
  opt.method = c.method;
  opt.nominal_units_per_g = 1.0;
  opt.range_units = 2.0;
  auto r = solve(s.poses, opt);
  ASSERT_TRUE(r.has_value()) << r.error().message;
  expect_recovers(*r, s.truth);
  EXPECT_EQ(r->poses.size(), s.poses.size());
  EXPECT_LT(r->rms_norm_error_after, r->rms_norm_error_before);
  EXPECT_TRUE(std::isfinite(r->lopo_rms_mps2) || c.method == Method::kSixPosition);
  EXPECT_LT(r->condition_number, 100.0);
}

INSTANTIATE_TEST_SUITE_P(
    AllPairs, MethodRecovery,
    ::testing::Values(Case{Model::kM6, Method::kSixPosition, 6}, Case{Model::kM12, Method::kSixPosition, 6},
                      Case{Model::kM6, Method::kKnown, 18}, Case{Model::kM9, Method::kKnown, 18},
                      Case{Model::kM12, Method::kKnown, 18}, Case{Model::kM6, Method::kEllipsoid, 18},
                      Case{Model::kM9, Method::kEllipsoid, 18}, Case{Model::kM6, Method::kAutocal, 18},
                      Case{Model::kM9, Method::kAutocal, 18}, Case{Model::kM6, Method::kMle, 18},
                      Case{Model::kM9, Method::kMle, 18}));

TEST(Methods, KnownWithoutGravityDirUsesNearestCanonicalAxis) {
  const Sim s = simulate(6, true, false, false, 3);
  SolveOptions opt;
  opt.model = Model::kM12;
  opt.method = Method::kKnown;
  auto r = solve(s.poses, opt);
  ASSERT_TRUE(r.has_value()) << r.error().message;
  expect_recovers(*r, s.truth);
  // Icosahedron poses are ≈ 32° off every canonical axis: none can be assigned.
  const Sim off = simulate(12, true, false, false, 3);
  auto none = solve(off.poses, opt);
  ASSERT_FALSE(none.has_value());
  EXPECT_NE(none.error().message.find("0 of 12 poses have a known orientation"), std::string::npos)
      << none.error().message;
  // Mixed: the 6 canonical poses are used, the 12 others left out with a warning.
  std::vector<PoseWindow> mixed = s.poses;
  std::mt19937_64 rng(4);
  const auto extra =
      solver_sim::simulate(s.truth, solver_sim::pose_plan(12), kStandardGravityMps2, 0.003, 200, rng, false);
  mixed.insert(mixed.end(), extra.begin(), extra.end());
  auto m = solve(mixed, opt);
  ASSERT_TRUE(m.has_value()) << m.error().message;
  ASSERT_FALSE(m->warnings.empty());
  EXPECT_EQ(m->warnings.back().code, "poses_not_canonical");
  EXPECT_EQ(m->redundancy, 3 * 6 - 12);
  EXPECT_LT((m->matrix - r->matrix).norm(), 1e-9);  // the same six poses decide
  // The left-out poses still get an (out-of-sample) norm residual, consistent with the noise.
  for (std::size_t i = 6; i < mixed.size(); ++i) EXPECT_LT(std::abs(m->poses[i].residual_mps2), 0.02);
}

TEST(Methods, InvalidPairsAreClearErrors) {
  const Sim s = simulate(18, true, false, false, 5);
  SolveOptions opt;
  opt.model = Model::kM12;
  opt.method = Method::kAutocal;
  auto r = solve(s.poses, opt);
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(r.error().message.find("known orientations"), std::string::npos);
  opt.model = Model::kM9q;
  opt.method = Method::kEllipsoid;
  EXPECT_FALSE(solve(s.poses, opt).has_value());
  EXPECT_FALSE(pair_is_valid(Model::kM9, Method::kSixPosition, false));
  EXPECT_TRUE(pair_is_valid(Model::kM12q, Method::kKnown, true));
}

// A known orientation is a direction: its length does not matter, even past 1e154, where the
// plain norm overflows and the direction would become the zero vector.
TEST(Methods, KnownOrientationsOfAnyLengthGiveTheSameFit) {
  std::mt19937_64 rng(17);
  const Truth t = solver_sim::random_truth(rng, solver_sim::TruthSpread{}, kStandardGravityMps2);
  std::vector<PoseWindow> unit, scaled;
  for (const auto& d : solver_sim::pose_plan(12)) {
    PoseWindow w;
    w.mean = t.k.inverse() * (kStandardGravityMps2 * d) + t.b;
    w.cov = Eigen::Matrix3d::Identity() * 1e-6;
    w.n = 400;
    w.gravity_dir = d;
    unit.push_back(w);
    w.gravity_dir = 1e200 * d;
    scaled.push_back(w);
  }
  SolveOptions opt;
  opt.model = Model::kM12;
  opt.method = Method::kKnown;
  auto a = solve(unit, opt), b = solve(scaled, opt);
  ASSERT_TRUE(a.has_value()) << a.error().message;
  ASSERT_TRUE(b.has_value()) << b.error().message;
  EXPECT_LT((a->matrix - b->matrix).norm(), 1e-12 * a->matrix.norm());
  EXPECT_LT((a->bias - b->bias).norm(), 1e-9 * (1.0 + a->bias.norm()));
}

// Quadratic model: a = K(ũ + q∘ũ²); simulate by inverting the quadratic per axis.
TEST(Methods, QuadraticTermsAreRecovered) {
  std::mt19937_64 rng(9);
  solver_sim::TruthSpread spread;
  const Truth t = solver_sim::random_truth(rng, spread, kStandardGravityMps2);
  const Eigen::Vector3d q(0.02, -0.015, 0.01);  // per input unit (g): 2 % at 1 g
  std::normal_distribution<double> nd(0.0, 0.001);
  std::vector<PoseWindow> poses;
  for (const auto& d : solver_sim::pose_plan(26)) {
    const Eigen::Vector3d v = t.k.inverse() * (kStandardGravityMps2 * d);
    PoseWindow w;
    for (int i = 0; i < 3; ++i) w.mean(i) = t.b(i) + (-1.0 + std::sqrt(1.0 + 4.0 * q(i) * v(i))) / (2.0 * q(i));
    w.mean += Eigen::Vector3d(nd(rng), nd(rng), nd(rng)) / std::sqrt(400.0);
    w.cov = Eigen::Matrix3d::Identity() * 1e-6;
    w.n = 400;
    w.gravity_dir = d;
    poses.push_back(w);
  }
  for (Method m : {Method::kAutocal, Method::kMle, Method::kKnown}) {
    SolveOptions opt;
    opt.model = m == Method::kKnown ? Model::kM12q : Model::kM9q;
    opt.method = m;
    auto r = solve(poses, opt);
    ASSERT_TRUE(r.has_value()) << r.error().message;
    ASSERT_TRUE(r->has_quadratic);
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(r->quadratic(i), q(i), 6.0 * r->quadratic_std(i)) << method_name(m);
    EXPECT_LT(r->rms_norm_error_after, 1e-3);  // pose-mean noise 5e-5 g ≈ 5e-4 m/s²
    // The linear model cannot follow: its residual is far larger.
    opt.model = m == Method::kKnown ? Model::kM12 : Model::kM9;
    auto lin = solve(poses, opt);
    ASSERT_TRUE(lin.has_value());
    EXPECT_GT(lin->rms_norm_error_after, 10.0 * r->rms_norm_error_after);
  }
}

// +t: b(T) = b + bias_tc·ΔT, K(T) = K·diag(1 + scale_tc·ΔT), poses spread over 20–40 °C.
TEST(Methods, TemperatureTermsAreRecovered) {
  std::mt19937_64 rng(13);
  solver_sim::TruthSpread spread;
  const Truth t = solver_sim::random_truth(rng, spread, kStandardGravityMps2);
  const Eigen::Vector3d btc(2e-4, -1e-4, 3e-4), stc(1e-4, -2e-4, 5e-5);
  std::normal_distribution<double> nd(0.0, 0.003 / std::sqrt(400.0));
  std::vector<PoseWindow> poses;
  const auto plan = solver_sim::pose_plan(26);
  for (int rep = 0; rep < 3; ++rep)
    for (std::size_t i = 0; i < plan.size(); ++i) {
      PoseWindow w;
      w.temp_c = 20.0 + 10.0 * rep + 0.2 * static_cast<double>(i);
      const double dt = w.temp_c - 30.0;
      Eigen::Matrix3d kt = t.k;
      for (int c = 0; c < 3; ++c) kt.col(c) *= 1.0 + stc(c) * dt;
      w.mean =
          kt.inverse() * (kStandardGravityMps2 * plan[i]) + t.b + btc * dt + Eigen::Vector3d(nd(rng), nd(rng), nd(rng));
      w.cov = Eigen::Matrix3d::Identity() * 9e-6;
      w.n = 400;
      poses.push_back(w);
    }
  SolveOptions opt;
  opt.model = Model::kM9;
  opt.method = Method::kAutocal;
  opt.temperature_terms = true;
  opt.ref_temp_c = 30.0;
  auto r = solve(poses, opt);
  ASSERT_TRUE(r.has_value()) << r.error().message;
  ASSERT_TRUE(r->has_temperature);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(r->bias_tc(i), btc(i), 5.0 * r->bias_tc_std(i));
    EXPECT_NEAR(r->scale_tc(i), stc(i), 5.0 * r->scale_tc_std(i));
    EXPECT_NEAR(r->bias(i), t.b(i), 5.0 * r->bias_std(i));
  }
  EXPECT_TRUE(r->accepted);
  // Without temperatures +t is refused.
  for (auto& w : poses) w.temp_c = std::nan("");
  EXPECT_FALSE(solve(poses, opt).has_value());
}

TEST(Methods, RobustLossFlagsAnOutlierPose) {
  Sim s = simulate(26, false, false, false, 21);
  s.poses[5].mean *= 1.02;  // a pose disturbed during the window: 2 % off
  SolveOptions opt;
  opt.robust = true;
  auto r = solve(s.poses, opt);
  ASSERT_TRUE(r.has_value());
  EXPECT_TRUE(r->poses[5].outlier);
  int flagged = 0;
  for (const auto& p : r->poses) flagged += p.outlier ? 1 : 0;
  EXPECT_EQ(flagged, 1);
  expect_recovers(*r, s.truth);
  ASSERT_FALSE(r->warnings.empty());
  // Without the robust loss the bad pose is named by the externally studentised residual (the
  // robust floor keeps it from hiding behind an inflated σ_p) and the verdict is a rejection.
  opt.robust = false;
  auto plain = solve(s.poses, opt);
  ASSERT_TRUE(plain.has_value());
  EXPECT_FALSE(plain->accepted);
  ASSERT_FALSE(plain->reasons.empty());
  EXPECT_EQ(plain->reasons.front().code, "pose_outlier");
  EXPECT_NE(plain->reasons.front().detail.find("pose 5 "), std::string::npos) << plain->reasons.front().detail;
  EXPECT_GT(plain->poses[5].z, plain->outlier_z_bound);
}

TEST(Methods, ScaleImplausibleAgainstNominal) {
  const Sim s = simulate(18, false, false, false, 4);
  SolveOptions opt;
  opt.nominal_units_per_g = 1.5;  // 50 % off the simulated 1 unit/g
  auto r = solve(s.poses, opt);
  ASSERT_TRUE(r.has_value());
  EXPECT_FALSE(r->accepted);
  EXPECT_EQ(r->reasons.front().code, "scale_implausible");
}

TEST(Methods, FewerPosesGiveHonestlyWiderUncertainty) {
  const Sim many = simulate(26, false, false, false, 8);
  const Sim few = simulate(12, false, false, false, 8);
  SolveOptions opt;
  auto a = solve(many.poses, opt);
  auto b = solve(few.poses, opt);
  ASSERT_TRUE(a && b);
  EXPECT_GT(b->bias_crlb.sum(), a->bias_crlb.sum());
  EXPECT_GT(b->matrix_crlb.trace(), a->matrix_crlb.trace());
}

}  // namespace
}  // namespace calib::solver
