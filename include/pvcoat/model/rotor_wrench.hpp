// pvcoat/model/rotor_wrench.hpp — collective thrust and body torques from
// per-rotor forces, paper eq. (1)-(2).
//
// Rotor positions p_i and spin signs s_i from QuadrotorParams (its airframe;
// default the paper's 0 front-right, 1 back-right, 2 back-left, 3 front-left);
// body x forward, y left, z up.
#pragma once

#include "pvcoat/core/types.hpp"
#include "pvcoat/model/quadrotor_params.hpp"

namespace pvcoat::model {

/// [T, tau_x, tau_y, tau_z] = A F with F_i the rotor thrusts (N): column i is
/// (1, y_i, -x_i, s_i c), c = k_m / k_f, i.e. thrust, p_i x (0, 0, F_i) and
/// the reaction torque k_m w_i^2 = c F_i. For the paper's layout this is
/// exactly eq. (1)-(2): rows (1, 1, 1, 1), a (-1, -1, 1, 1), a (-1, 1, 1, -1),
/// c (1, -1, 1, -1) with a = l / sqrt(2).
template <typename Scalar>
inline Matrix4<Scalar> allocation_matrix(const QuadrotorParams<Scalar>& p) {
  const Scalar c = p.k_m / p.k_f;
  Matrix4<Scalar> A;
  for (int i = 0; i < 4; ++i) {
    const Vector3<Scalar> r = p.rotor_position_b(i);
    A.col(i) = Vector4<Scalar>(Scalar(1), r.y(), -r.x(), c * p.yaw_sign(i));
  }
  return A;
}

/// Closed-form inverse of allocation_matrix: a validated airframe is balanced
/// (model/airframe.hpp), so the rows of A are orthogonal and
/// A^-1 = A^T diag(1 / |row_k|^2) (paper layout: 1/4, 1/(4a^2), 1/(4a^2),
/// 1/(4c^2)). The row norms are summed pairwise, which is exact for the paper's
/// four equal magnitudes.
template <typename Scalar>
inline Matrix4<Scalar> allocation_matrix_inverse(const QuadrotorParams<Scalar>& p) {
  const Matrix4<Scalar> A = allocation_matrix(p);
  Vector4<Scalar> d;
  for (int k = 0; k < 4; ++k) {
    const Scalar n2 = (A(k, 0) * A(k, 0) + A(k, 1) * A(k, 1)) + (A(k, 2) * A(k, 2) + A(k, 3) * A(k, 3));
    d(k) = Scalar(1) / n2;
  }
  return A.transpose() * d.asDiagonal();
}

}  // namespace pvcoat::model
