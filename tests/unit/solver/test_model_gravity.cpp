// SPDX-License-Identifier: MIT
// Model layout/evaluation and WGS-84 gravity.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "calib/solver/gravity.hpp"
#include "calib/solver/model.hpp"

namespace calib::solver {
namespace {

TEST(Model, LayoutSizes) {
  EXPECT_EQ(ModelLayout::make(Model::kM6, false).size, 6);
  EXPECT_EQ(ModelLayout::make(Model::kM9, false).size, 9);
  EXPECT_EQ(ModelLayout::make(Model::kM12, false).size, 12);
  EXPECT_EQ(ModelLayout::make(Model::kM9q, false).size, 12);
  EXPECT_EQ(ModelLayout::make(Model::kM12q, true).size, 21);
  EXPECT_EQ(ModelLayout::make(Model::kM9, true).names().back(), "scale_tc2");
}

// The closed-form ∂a/∂θ the fits use, against central differences of apply_model, for every
// layout (each K shape, quadratic, temperature terms) at parameters of counts-like magnitudes.
TEST(Model, ClosedFormJacobianMatchesFiniteDifferences) {
  for (Model m : {Model::kM6, Model::kM9, Model::kM9q, Model::kM12, Model::kM12q}) {
    for (bool temperature : {false, true}) {
      const ModelLayout l = ModelLayout::make(m, temperature);
      Eigen::Matrix3d k;
      k << 6.1e-4, 2e-6, -3e-6, 4e-6, 5.9e-4, 1e-6, -2e-6, 3e-6, 6.0e-4;
      Eigen::VectorXd th = l.pack(k, Eigen::Vector3d(32768.0, 32700.0, 32900.0));
      if (l.q_offset >= 0) th.segment<3>(l.q_offset) << 2e-6, -1e-6, 3e-6;
      if (l.btc_offset >= 0) {
        th.segment<3>(l.btc_offset) << 1.5, -0.7, 2.0;
        th.segment<3>(l.stc_offset) << 1e-4, -2e-4, 5e-5;
      }
      const Eigen::Vector3d u(33108.0, 16329.0, 36437.0);
      const double dt = 3.5;
      ModelJacobian j;
      const Eigen::Vector3d a = apply_model_jacobian(l, th.data(), u, dt, j);
      EXPECT_LT((a - apply_model(l, th, u, dt)).norm(), 1e-12) << model_name(m);
      ASSERT_EQ(j.cols(), l.size);
      for (int c = 0; c < l.size; ++c) {
        const double h = 1e-6 * std::max(1.0, std::abs(th(c)));
        Eigen::VectorXd plus = th, minus = th;
        plus(c) += h;
        minus(c) -= h;
        const Eigen::Vector3d fd = (apply_model(l, plus, u, dt) - apply_model(l, minus, u, dt)) / (2.0 * h);
        EXPECT_LT((j.col(c) - fd).norm(), 1e-6 * std::max(1.0, fd.norm()))
            << model_name(m) << (temperature ? "+t" : "") << " parameter " << l.names()[static_cast<std::size_t>(c)];
      }
    }
  }
}

TEST(Model, AppliesCanonicalFormWithQuadraticAndTemperature) {
  const ModelLayout l = ModelLayout::make(Model::kM9q, true);
  Eigen::Matrix3d k;
  k << 2, 0, 0, 0.1, 3, 0, 0.2, 0.3, 4;
  Eigen::VectorXd th = l.pack(k, Eigen::Vector3d(1, 2, 3));
  th.segment<3>(l.q_offset) << 0.01, 0.02, 0.03;
  th.segment<3>(l.btc_offset) << 0.1, 0.0, 0.0;
  th.segment<3>(l.stc_offset) << 0.0, 0.01, 0.0;
  const Eigen::Vector3d u(5, 6, 7);
  const double dt = 2.0;
  Eigen::Vector3d ut = u - Eigen::Vector3d(1 + 0.2, 2, 3);
  ut += Eigen::Vector3d(0.01, 0.02, 0.03).cwiseProduct(ut.cwiseProduct(ut));
  Eigen::Matrix3d kt = k;
  kt.col(1) *= 1.02;
  EXPECT_LT((apply_model(l, th, u, dt) - kt * ut).norm(), 1e-12);
  // ∂a/∂u against a finite difference.
  const Eigen::Matrix3d du = model_du(l, th, u, dt);
  for (int j = 0; j < 3; ++j) {
    Eigen::Vector3d h = Eigen::Vector3d::Zero();
    h(j) = 1e-6;
    const Eigen::Vector3d fd = (apply_model(l, th, u + h, dt) - apply_model(l, th, u - h, dt)) / 2e-6;
    EXPECT_LT((fd - du.col(j)).norm(), 1e-6);
  }
}

TEST(Model, NamesRoundTrip) {
  for (Model m : {Model::kM6, Model::kM9, Model::kM12, Model::kM9q, Model::kM12q})
    EXPECT_EQ(*parse_model(model_name(m)), m);
  for (Method m : {Method::kSixPosition, Method::kKnown, Method::kEllipsoid, Method::kAutocal, Method::kMle})
    EXPECT_EQ(*parse_method(method_name(m)), m);
  EXPECT_FALSE(parse_model("m7").has_value());
  EXPECT_FALSE(parse_method("magic").has_value());
}

TEST(Gravity, Wgs84ReferenceValues) {
  // WGS-84 normal gravity: equator 9.7803253359, pole 9.8321849378, 45° ≈ 9.806199.
  EXPECT_NEAR(*wgs84_gravity_mps2(0.0, 0.0), 9.7803253359, 1e-9);
  EXPECT_NEAR(*wgs84_gravity_mps2(90.0, 0.0), 9.8321849378, 1e-8);
  EXPECT_NEAR(*wgs84_gravity_mps2(45.0, 0.0), 9.806199, 2e-6);
  // Free-air gradient ≈ −3.086e-6 m/s² per m.
  const double d = *wgs84_gravity_mps2(45.0, 1000.0) - *wgs84_gravity_mps2(45.0, 0.0);
  EXPECT_NEAR(d, -3.086e-3, 1e-5);
  EXPECT_FALSE(wgs84_gravity_mps2(91.0, 0.0).has_value());
  EXPECT_FALSE(wgs84_gravity_mps2(10.0, std::nan("")).has_value());
}

}  // namespace
}  // namespace calib::solver
