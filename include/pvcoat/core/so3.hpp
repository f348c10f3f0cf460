// pvcoat/core/so3.hpp — SO(3) helpers: skew/vee, exponential and logarithm maps,
// their left/right Jacobians, and body-rate quaternion integration.
//
// Convention (used everywhere in pvcoat): Eigen's Hamilton quaternions; q_ab
// maps vectors expressed in frame b to frame a (v_a = q_ab * v_b). A "right"
// perturbation is R = R_hat * Exp(dtheta) with dtheta in the body (b) frame.
// Formulas follow Sola, Deray, Atchuthan, "A micro Lie theory for state
// estimation in robotics" (arXiv:1812.01537), eqs. (143)-(146) (Exp/Log) and
// (143)/(145) (right Jacobian and inverse), and Barfoot, "State Estimation for
// Robotics" (2017), eq. (7.77)/(7.86) for the left Jacobian.
#pragma once

#include <cmath>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "pvcoat/core/scalar.hpp"

namespace pvcoat::so3 {

template <typename Scalar>
using Vector3 = Eigen::Matrix<Scalar, 3, 1>;
template <typename Scalar>
using Matrix3 = Eigen::Matrix<Scalar, 3, 3>;
template <typename Scalar>
using Quaternion = Eigen::Quaternion<Scalar>;

/// [w]_x such that [w]_x v = w x v.
template <typename Derived>
inline Matrix3<typename Derived::Scalar> skew(const Eigen::MatrixBase<Derived>& w) {
  using S = typename Derived::Scalar;
  Matrix3<S> m;
  m << S(0), -w(2), w(1),  //
      w(2), S(0), -w(0),   //
      -w(1), w(0), S(0);
  return m;
}

/// Inverse of skew for a skew-symmetric matrix (uses the antisymmetric part).
template <typename Derived>
inline Vector3<typename Derived::Scalar> vee(const Eigen::MatrixBase<Derived>& m) {
  using S = typename Derived::Scalar;
  return Vector3<S>(m(2, 1) - m(1, 2), m(0, 2) - m(2, 0), m(1, 0) - m(0, 1)) * S(0.5);
}

/// Exp: rotation vector (axis * angle, rad) -> unit quaternion. Sola eq. (101).
template <typename Derived>
inline Quaternion<typename Derived::Scalar> exp_quat(const Eigen::MatrixBase<Derived>& phi) {
  using S = typename Derived::Scalar;
  const S theta2 = phi.squaredNorm();
  const S theta = std::sqrt(theta2);
  S real, imag_over_theta;
  if (theta < ScalarTraits<S>::kSmallAngle) {
    // Taylor series of cos(t/2) and sin(t/2)/t; the next terms are below eps.
    real = S(1) - theta2 / S(8);
    imag_over_theta = S(0.5) - theta2 / S(48);
  } else {
    real = std::cos(theta / S(2));
    imag_over_theta = std::sin(theta / S(2)) / theta;
  }
  Quaternion<S> q(real, imag_over_theta * phi(0), imag_over_theta * phi(1),
                  imag_over_theta * phi(2));
  q.normalize();
  return q;
}

/// Exp as a rotation matrix (Rodrigues). Sola eq. (78).
template <typename Derived>
inline Matrix3<typename Derived::Scalar> exp_mat(const Eigen::MatrixBase<Derived>& phi) {
  return exp_quat(phi).toRotationMatrix();
}

/// Log: unit quaternion -> rotation vector with angle in [0, pi]. Sola eq. (105).
/// Takes the short way: q and -q give the same vector.
template <typename Scalar>
inline Vector3<Scalar> log(const Quaternion<Scalar>& q_in) {
  Quaternion<Scalar> q = q_in;
  if (q.w() < Scalar(0)) q.coeffs() = -q.coeffs();
  const Vector3<Scalar> v = q.vec();
  const Scalar n = v.norm();
  if (n < ScalarTraits<Scalar>::kSmallAngle) {
    // 2 atan2(n, w)/n = (2/w)(1 - n^2/(3 w^2)) + O(n^4)
    const Scalar w = q.w();
    return v * (Scalar(2) / w) * (Scalar(1) - n * n / (Scalar(3) * w * w));
  }
  return v * (Scalar(2) * std::atan2(n, q.w()) / n);
}

template <typename Scalar>
inline Vector3<Scalar> log(const Matrix3<Scalar>& R) {
  return log(Quaternion<Scalar>(R));
}

/// Right Jacobian J_r(phi): Exp(phi + d) ~= Exp(phi) Exp(J_r(phi) d). Sola eq. (143).
template <typename Derived>
inline Matrix3<typename Derived::Scalar> right_jacobian(const Eigen::MatrixBase<Derived>& phi) {
  using S = typename Derived::Scalar;
  const S theta2 = phi.squaredNorm();
  const S theta = std::sqrt(theta2);
  const Matrix3<S> W = skew(phi);
  S a, b;
  if (theta < ScalarTraits<S>::kSmallAngle) {
    a = S(0.5) - theta2 / S(24);
    b = S(1) / S(6) - theta2 / S(120);
  } else {
    a = (S(1) - std::cos(theta)) / theta2;
    b = (theta - std::sin(theta)) / (theta2 * theta);
  }
  return Matrix3<S>::Identity() - a * W + b * W * W;
}

/// Left Jacobian J_l(phi) = J_r(-phi). Barfoot eq. (7.77).
template <typename Derived>
inline Matrix3<typename Derived::Scalar> left_jacobian(const Eigen::MatrixBase<Derived>& phi) {
  return right_jacobian(-phi);
}

/// Inverse right Jacobian. Sola eq. (144).
template <typename Derived>
inline Matrix3<typename Derived::Scalar> right_jacobian_inverse(
    const Eigen::MatrixBase<Derived>& phi) {
  using S = typename Derived::Scalar;
  const S theta2 = phi.squaredNorm();
  const S theta = std::sqrt(theta2);
  const Matrix3<S> W = skew(phi);
  S c;
  if (theta < ScalarTraits<S>::kSmallAngle) {
    c = S(1) / S(12) + theta2 / S(720);
  } else {
    c = S(1) / theta2 - (S(1) + std::cos(theta)) / (S(2) * theta * std::sin(theta));
  }
  return Matrix3<S>::Identity() + S(0.5) * W + c * W * W;
}

/// Quaternion derivative for body rates: dq/dt = 1/2 q (x) [0, omega_b].
/// Returned as coefficients (x, y, z, w) in Eigen's storage order, so that an
/// integrator can treat q as a 4-vector and renormalise afterwards.
template <typename Scalar>
inline Eigen::Matrix<Scalar, 4, 1> quat_derivative(const Quaternion<Scalar>& q_wb,
                                                   const Vector3<Scalar>& omega_b) {
  const Quaternion<Scalar> w(Scalar(0), omega_b.x(), omega_b.y(), omega_b.z());
  return (q_wb * w).coeffs() * Scalar(0.5);
}

/// Exact integration for a rate held constant over dt: q_{k+1} = q_k Exp(omega_b dt).
template <typename Scalar>
inline Quaternion<Scalar> integrate_body_rate(const Quaternion<Scalar>& q_wb,
                                              const Vector3<Scalar>& omega_b, Scalar dt) {
  Quaternion<Scalar> q = q_wb * exp_quat(omega_b * dt);
  q.normalize();
  return q;
}

/// Rotation angle (rad, in [0, pi]) between two orientations.
template <typename Scalar>
inline Scalar angle_between(const Quaternion<Scalar>& a, const Quaternion<Scalar>& b) {
  return log(Quaternion<Scalar>(a.conjugate() * b)).norm();
}

}  // namespace pvcoat::so3
