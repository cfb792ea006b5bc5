// SPDX-License-Identifier: MIT
// Parameter layout of a = K(T)·(ũ + q∘ũ²), ũ = u − b(T): θ = [K entries | b | q | bias_tc | scale_tc].
#include "calib/solver/model.hpp"

namespace calib::solver {

ModelLayout ModelLayout::make(Model model, bool temperature) {
  ModelLayout l;
  l.model = model;
  l.temperature = temperature;
  switch (model) {
    case Model::kM6:
      l.k_count = 3;
      break;
    case Model::kM9:
    case Model::kM9q:
      l.k_count = 6;
      break;
    case Model::kM12:
    case Model::kM12q:
      l.k_count = 9;
      break;
  }
  l.b_offset = l.k_count;
  int next = l.b_offset + 3;
  if (model_is_quadratic(model)) {
    l.q_offset = next;
    next += 3;
  }
  if (temperature) {
    l.btc_offset = next;
    l.stc_offset = next + 3;
    next += 6;
  }
  l.size = next;
  return l;
}

std::vector<std::pair<int, int>> ModelLayout::k_entries() const {
  switch (k_count) {
    case 3:
      return {{0, 0}, {1, 1}, {2, 2}};
    case 6:
      return {{0, 0}, {1, 0}, {1, 1}, {2, 0}, {2, 1}, {2, 2}};
    default: {
      std::vector<std::pair<int, int>> e;
      for (int i = 0; i < 9; ++i) e.emplace_back(i / 3, i % 3);
      return e;
    }
  }
}

std::vector<std::string> ModelLayout::names() const {
  std::vector<std::string> n;
  for (auto [r, c] : k_entries()) n.push_back("K" + std::to_string(r) + std::to_string(c));
  for (int i = 0; i < 3; ++i) n.push_back("b" + std::to_string(i));
  if (q_offset >= 0)
    for (int i = 0; i < 3; ++i) n.push_back("q" + std::to_string(i));
  if (btc_offset >= 0) {
    for (int i = 0; i < 3; ++i) n.push_back("bias_tc" + std::to_string(i));
    for (int i = 0; i < 3; ++i) n.push_back("scale_tc" + std::to_string(i));
  }
  return n;
}

Eigen::VectorXd ModelLayout::pack(const Eigen::Matrix3d& k, const Eigen::Vector3d& b) const {
  Eigen::VectorXd theta = Eigen::VectorXd::Zero(size);
  int i = 0;
  for (auto [r, c] : k_entries()) theta(i++) = k(r, c);
  theta.segment<3>(b_offset) = b;
  return theta;
}

Eigen::Matrix3d model_du(const ModelLayout& l, const Eigen::VectorXd& theta, const Eigen::Vector3d& u, double dtemp) {
  Eigen::Matrix3d k = k_matrix_at(l, theta.data(), dtemp);
  if (l.q_offset < 0) return k;
  Eigen::Vector3d d;
  for (int i = 0; i < 3; ++i) {
    double b = theta(l.b_offset + i) + (l.btc_offset >= 0 ? theta(l.btc_offset + i) * dtemp : 0.0);
    d(i) = 1.0 + 2.0 * theta(l.q_offset + i) * (u(i) - b);
  }
  return k * d.asDiagonal();
}

// With ũ = u − b − bias_tc·dt, f = ũ + q∘ũ², s_c = 1 + scale_tc_c·dt and K' = K·diag(s), a = K' f:
//   ∂a/∂K_rc = s_c f_c e_r          ∂a/∂b_c = −K'_:c (1 + 2 q_c ũ_c)    ∂a/∂bias_tc_c = dt ∂a/∂b_c
//   ∂a/∂q_c = K'_:c ũ_c²            ∂a/∂scale_tc_c = K_:c f_c dt
Eigen::Vector3d apply_model_jacobian(const ModelLayout& l, const double* theta, const Eigen::Vector3d& u, double dtemp,
                                     ModelJacobian& j) {
  j.setZero(3, l.size);
  const Eigen::Matrix3d k = k_matrix(l, theta);
  Eigen::Vector3d ut, f, s = Eigen::Vector3d::Ones();
  for (int c = 0; c < 3; ++c) {
    double b = theta[l.b_offset + c];
    if (l.btc_offset >= 0) b += theta[l.btc_offset + c] * dtemp;
    ut(c) = u(c) - b;
    f(c) = l.q_offset >= 0 ? ut(c) + theta[l.q_offset + c] * ut(c) * ut(c) : ut(c);
    if (l.stc_offset >= 0) s(c) = 1.0 + theta[l.stc_offset + c] * dtemp;
  }
  const Eigen::Matrix3d ks = k * s.asDiagonal();
  static constexpr int kRow6[] = {0, 1, 1, 2, 2, 2};
  static constexpr int kCol6[] = {0, 0, 1, 0, 1, 2};
  for (int e = 0; e < l.k_count; ++e) {
    const int r = l.k_count == 3 ? e : l.k_count == 6 ? kRow6[e] : e / 3;
    const int c = l.k_count == 3 ? e : l.k_count == 6 ? kCol6[e] : e % 3;
    j(r, e) = s(c) * f(c);
  }
  for (int c = 0; c < 3; ++c) {
    const double df_db = l.q_offset >= 0 ? -(1.0 + 2.0 * theta[l.q_offset + c] * ut(c)) : -1.0;
    j.col(l.b_offset + c) = ks.col(c) * df_db;
    if (l.q_offset >= 0) j.col(l.q_offset + c) = ks.col(c) * (ut(c) * ut(c));
    if (l.btc_offset >= 0) j.col(l.btc_offset + c) = ks.col(c) * (df_db * dtemp);
    if (l.stc_offset >= 0) j.col(l.stc_offset + c) = k.col(c) * (f(c) * dtemp);
  }
  return ks * f;
}

Eigen::Vector3d apply_model(const ModelLayout& l, const Eigen::VectorXd& theta, const Eigen::Vector3d& u,
                            double dtemp) {
  return apply_model<double>(l, theta.data(), u, dtemp);
}

}  // namespace calib::solver
