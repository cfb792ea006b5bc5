// SPDX-License-Identifier: MIT
// Parameter layout and evaluation of every calibration model in canonical form:
//
//   a = K(T) · (ũ + q∘ũ²),   ũ = u − b(T)
//   b(T) = b + bias_tc·(T − T0),   K(T) = K · diag(1 + scale_tc·(T − T0))
//
// K is diagonal (m6), lower-triangular (m9, m9q: x = sensor x, y in the sensor x–y plane) or
// full (m12, m12q). q only for the quadratic models, bias_tc/scale_tc only with +t.
// The parameter vector θ is [K entries | b | q | bias_tc | scale_tc]; the templates below are
// shared by the Ceres cost functions (Jets), the Fisher information and plain evaluation.
#pragma once

#include <Eigen/Core>
#include <Eigen/LU>
#include <string>
#include <utility>
#include <vector>

#include "calib/solver/types.hpp"

namespace calib::solver {

inline constexpr int kMaxParameters = 24;

struct ModelLayout {
  Model model = Model::kM9;
  bool temperature = false;
  int k_count = 6;
  int b_offset = 6;
  int q_offset = -1;    // -1 when the model has no quadratic term
  int btc_offset = -1;  // -1 without +t
  int stc_offset = -1;
  int size = 9;

  static ModelLayout make(Model model, bool temperature);
  bool quadratic() const { return q_offset >= 0; }
  // (row, col) of each K parameter, in θ order.
  std::vector<std::pair<int, int>> k_entries() const;
  std::vector<std::string> names() const;
  Eigen::VectorXd pack(const Eigen::Matrix3d& k, const Eigen::Vector3d& b) const;  // q, tc = 0
};

bool model_is_quadratic(Model m) noexcept;
bool model_needs_known_orientation(Model m) noexcept;  // m12, m12q

template <typename T>
Eigen::Matrix<T, 3, 3> k_matrix(const ModelLayout& l, const T* theta) {
  Eigen::Matrix<T, 3, 3> k = Eigen::Matrix<T, 3, 3>::Constant(T(0.0));
  switch (l.k_count) {
    case 3:
      for (int i = 0; i < 3; ++i) k(i, i) = theta[i];
      break;
    case 6:
      k(0, 0) = theta[0];
      k(1, 0) = theta[1];
      k(1, 1) = theta[2];
      k(2, 0) = theta[3];
      k(2, 1) = theta[4];
      k(2, 2) = theta[5];
      break;
    default:
      for (int i = 0; i < 9; ++i) k(i / 3, i % 3) = theta[i];
      break;
  }
  return k;
}

// K(T) for temperature offset dtemp = T − T0.
template <typename T>
Eigen::Matrix<T, 3, 3> k_matrix_at(const ModelLayout& l, const T* theta, double dtemp) {
  Eigen::Matrix<T, 3, 3> k = k_matrix(l, theta);
  if (l.stc_offset >= 0) {
    for (int c = 0; c < 3; ++c) k.col(c) *= T(1.0) + theta[l.stc_offset + c] * T(dtemp);
  }
  return k;
}

// ũ + q∘ũ² (the vector K(T) multiplies).
template <typename T>
Eigen::Matrix<T, 3, 1> pre_k(const ModelLayout& l, const T* theta, const Eigen::Vector3d& u, double dtemp) {
  Eigen::Matrix<T, 3, 1> ut;
  for (int i = 0; i < 3; ++i) {
    T bi = theta[l.b_offset + i];
    if (l.btc_offset >= 0) bi += theta[l.btc_offset + i] * T(dtemp);
    ut(i) = T(u(i)) - bi;
    if (l.q_offset >= 0) ut(i) += theta[l.q_offset + i] * ut(i) * ut(i);
  }
  return ut;
}

template <typename T>
Eigen::Matrix<T, 3, 1> apply_model(const ModelLayout& l, const T* theta, const Eigen::Vector3d& u, double dtemp) {
  return k_matrix_at(l, theta, dtemp) * pre_k(l, theta, u, dtemp);
}

// 3 × P Jacobian of a with respect to θ, on the stack (P ≤ kMaxParameters).
using ModelJacobian = Eigen::Matrix<double, 3, Eigen::Dynamic, Eigen::ColMajor, 3, kMaxParameters>;

// a(θ) at u, and ∂a/∂θ into j (resized to 3 × l.size), in closed form: the fits evaluate it for
// every pose at every iteration, where forward-mode Jets cost several times as much.
Eigen::Vector3d apply_model_jacobian(const ModelLayout& l, const double* theta, const Eigen::Vector3d& u, double dtemp,
                                     ModelJacobian& j);

// ∂a/∂u at u: K(T)·diag(1 + 2 q ũ).
Eigen::Matrix3d model_du(const ModelLayout& l, const Eigen::VectorXd& theta, const Eigen::Vector3d& u, double dtemp);
Eigen::Vector3d apply_model(const ModelLayout& l, const Eigen::VectorXd& theta, const Eigen::Vector3d& u, double dtemp);

}  // namespace calib::solver
