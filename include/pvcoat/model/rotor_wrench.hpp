// pvcoat/model/rotor_wrench.hpp — collective thrust and body torques from
// per-rotor forces, paper eq. (1)-(2).
//
// Rotor numbering and signs as QuadrotorParams: 0 front-right, 1 back-right,
// 2 back-left, 3 front-left; body x forward, y left, z up.
#pragma once

#include "pvcoat/core/types.hpp"
#include "pvcoat/model/quadrotor_params.hpp"

namespace pvcoat::model {

/// [T, tau_x, tau_y, tau_z] = A F with F_i the rotor thrusts (N). With
/// F_i = k_f w_i^2 this is exactly paper eq. (1)-(2): the yaw row is
/// k_m w_i^2 = (k_m / k_f) F_i.
template <typename Scalar>
inline Matrix4<Scalar> allocation_matrix(const QuadrotorParams<Scalar>& p) {
  const Scalar a = p.moment_arm_m();
  const Scalar c = p.k_m / p.k_f;
  Matrix4<Scalar> A;
  A << Scalar(1), Scalar(1), Scalar(1), Scalar(1),  // eq. (1)
      -a, -a, a, a,                                 // eq. (2) roll
      -a, a, a, -a,                                 // eq. (2) pitch
      c, -c, c, -c;                                 // eq. (2) yaw
  return A;
}

/// Closed-form inverse of allocation_matrix: A is a scaled Hadamard-like matrix
/// with orthogonal rows, so A^-1 = A^T diag(1/4, 1/(4a^2), 1/(4a^2), 1/(4c^2)).
template <typename Scalar>
inline Matrix4<Scalar> allocation_matrix_inverse(const QuadrotorParams<Scalar>& p) {
  const Scalar a = p.moment_arm_m();
  const Scalar c = p.k_m / p.k_f;
  const Vector4<Scalar> d(Scalar(0.25), Scalar(0.25) / (a * a), Scalar(0.25) / (a * a),
                          Scalar(0.25) / (c * c));
  return allocation_matrix(p).transpose() * d.asDiagonal();
}

}  // namespace pvcoat::model
