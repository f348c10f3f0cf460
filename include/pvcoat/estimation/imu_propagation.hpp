// pvcoat/estimation/imu_propagation.hpp — one IMU step: closed-form mean,
// analytic error-state transition matrix Phi and discretised noise Q.
//
// Error convention: imu_state.hpp (left/world orientation error). With the
// bias-corrected inputs w = omega_m - bg, a = a_m - ba held constant over dt
// and phi = w dt, the mean has the closed form (Forster et al., "On-manifold
// preintegration", IEEE T-RO 2017, eqs. 24-26 with exact integrals):
//   R' = R Exp(phi)
//   v' = v + g dt + R J_l(phi) a dt                       (Gamma1 = J_l)
//   p' = p + v dt + g dt^2/2 + R Gamma2(phi) a dt^2
//   Gamma2(phi) = int_0^1 (1-u) Exp(u phi) du
//              = I/2 + (th - sin th)/th^3 [phi]x + (th^2 + 2 cos th - 2)/(2 th^4) [phi]x^2
// The transition matrix follows by perturbing each line (Exp(d) R ~ (I+[d]x) R):
//   dtheta' = dtheta - R' J_r(phi) dt dbg
//   dv'     = dv - [dV]x dtheta + R [a]x dt^2/2 dbg - R J_l dt dba
//   dp'     = dp + dt dv - [dP]x dtheta + R [a]x dt^3/6 dbg - R Gamma2 dt^2 dba
// with dV = R J_l a dt and dP = R Gamma2 a dt^2 (the bias-gyro terms keep the
// first order of J_l, Gamma2 in phi). First-estimate Jacobians (Li & Mourikis
// IJRR 2013, eq. 31) replace dV by v' - v_fej - g dt and dP by
// p' - p_fej - v_fej dt - g dt^2/2, so that the product of transition matrices
// keeps the yaw/position null space of the true linearised system.
// The gyro/accel white noise enters exactly like dbg/dba (columns of Phi),
// with discrete covariance sigma^2/dt (Kalibr), the random walks as sigma_b^2 dt.
#pragma once

#include <cmath>
#include <type_traits>

#include <Eigen/Core>

#include "pvcoat/core/scalar.hpp"
#include "pvcoat/core/so3.hpp"
#include "pvcoat/core/types.hpp"
#include "pvcoat/estimation/imu_noise.hpp"
#include "pvcoat/estimation/imu_state.hpp"

namespace pvcoat::estimation {

/// The sparse blocks of Phi (all other blocks are 0, the diagonal identity):
/// rows theta: [I 0 0 th_bg 0]; rows p: [p_th I dt*I p_bg p_ba];
/// rows v: [v_th 0 I v_bg v_ba]; bias rows identity.
template <typename Scalar>
struct TransitionBlocks {
  Matrix3<Scalar> th_bg, p_th, p_bg, p_ba, v_th, v_bg, v_ba;
  Scalar dt = Scalar(0);

  Eigen::Matrix<Scalar, 15, 15> dense() const {
    using namespace layout;
    Eigen::Matrix<Scalar, 15, 15> F = Eigen::Matrix<Scalar, 15, 15>::Identity();
    F.template block<3, 3>(kTheta, kBg) = th_bg;
    F.template block<3, 3>(kPos, kTheta) = p_th;
    F.template block<3, 3>(kPos, kVel) = Matrix3<Scalar>::Identity() * dt;
    F.template block<3, 3>(kPos, kBg) = p_bg;
    F.template block<3, 3>(kPos, kBa) = p_ba;
    F.template block<3, 3>(kVel, kTheta) = v_th;
    F.template block<3, 3>(kVel, kBg) = v_bg;
    F.template block<3, 3>(kVel, kBa) = v_ba;
    return F;
  }

  /// M <- Phi M for a 15 x N block, exploiting the sparsity (8 small products
  /// instead of a dense 15x15 one). Order p, v, theta reads the old rows it needs.
  template <typename Derived>
  void apply_left(Eigen::MatrixBase<Derived>& M) const {
    using namespace layout;
    auto th = M.template middleRows<3>(kTheta);
    auto p = M.template middleRows<3>(kPos);
    auto v = M.template middleRows<3>(kVel);
    const auto bg = M.template middleRows<3>(kBg);
    const auto ba = M.template middleRows<3>(kBa);
    p.noalias() += p_th * th + p_bg * bg + p_ba * ba;
    p += dt * v;
    v.noalias() += v_th * th + v_bg * bg + v_ba * ba;
    th.noalias() += th_bg * bg;
  }
};

/// Gamma2(phi) above; Taylor series below the small-angle switch.
template <typename Scalar>
inline Matrix3<Scalar> gamma2(const Vector3<Scalar>& phi) {
  const Scalar th2 = phi.squaredNorm();
  const Scalar th = std::sqrt(th2);
  const Matrix3<Scalar> W = so3::skew(phi);
  Scalar a, b;
  if (th < ScalarTraits<Scalar>::kSmallAngle) {
    a = Scalar(1) / Scalar(6) - th2 / Scalar(120);
    b = Scalar(1) / Scalar(24) - th2 / Scalar(720);
  } else {
    a = (th - std::sin(th)) / (th2 * th);
    b = (th2 + Scalar(2) * std::cos(th) - Scalar(2)) / (Scalar(2) * th2 * th2);
  }
  return Scalar(0.5) * Matrix3<Scalar>::Identity() + a * W + b * W * W;
}

/// One step of duration dt with inputs held constant. `p_fej`, `v_fej` are the
/// first estimates of p, v at the start of the step (pass x.p_w, x.v_w for the
/// standard EKF Jacobian). Writes the new mean, Phi's blocks and Q (15x15).
template <typename Scalar>
inline void propagate_imu(const ImuState<Scalar>& x, const Vector3<Scalar>& omega_m,
                          const Vector3<Scalar>& accel_m, Scalar dt, const ImuNoise<Scalar>& noise,
                          const Vector3<Scalar>& p_fej, const Vector3<Scalar>& v_fej,
                          ImuState<Scalar>& out, TransitionBlocks<Scalar>& F,
                          Eigen::Matrix<Scalar, 15, 15>& Q) {
  using namespace layout;
  const Vector3<Scalar> g_w(Scalar(0), Scalar(0), -kGravity<Scalar>);
  const Vector3<Scalar> w = omega_m - x.bg_b;
  const Vector3<Scalar> a = accel_m - x.ba_b;
  const Vector3<Scalar> phi = w * dt;
  const Matrix3<Scalar> R = x.q_wb.toRotationMatrix();
  const Matrix3<Scalar> Jl = so3::left_jacobian(phi);
  const Matrix3<Scalar> G2 = gamma2(phi);
  const Scalar dt2 = dt * dt;

  out.q_wb = x.q_wb * so3::exp_quat(phi);
  out.q_wb.normalize();
  const Matrix3<Scalar> R_next = out.q_wb.toRotationMatrix();
  const Vector3<Scalar> RJla = R * (Jl * a);
  const Vector3<Scalar> RG2a = R * (G2 * a);
  out.v_w = x.v_w + g_w * dt + RJla * dt;
  out.p_w = x.p_w + x.v_w * dt + Scalar(0.5) * g_w * dt2 + RG2a * dt2;
  out.bg_b = x.bg_b;
  out.ba_b = x.ba_b;

  const Vector3<Scalar> dV = out.v_w - v_fej - g_w * dt;
  const Vector3<Scalar> dP = out.p_w - p_fej - v_fej * dt - Scalar(0.5) * g_w * dt2;
  const Matrix3<Scalar> Rax = R * so3::skew(a);
  F.dt = dt;
  F.th_bg = -R_next * so3::right_jacobian(phi) * dt;
  F.v_th = -so3::skew(dV);
  F.v_bg = Rax * (Scalar(0.5) * dt2);
  F.v_ba = -R * Jl * dt;
  F.p_th = -so3::skew(dP);
  F.p_bg = Rax * (dt2 * dt / Scalar(6));
  F.p_ba = -R * G2 * dt2;

  // Q = G_g G_g^T sigma_g^2/dt + G_a G_a^T sigma_a^2/dt (+ random walks).
  const Scalar qg = noise.gyro_noise_density * noise.gyro_noise_density / dt;
  const Scalar qa = noise.accel_noise_density * noise.accel_noise_density / dt;
  Eigen::Matrix<Scalar, 9, 3> Gg, Ga;
  Gg << F.th_bg, F.p_bg, F.v_bg;
  Ga << Matrix3<Scalar>::Zero(), F.p_ba, F.v_ba;
  Q.setZero();
  Q.template topLeftCorner<9, 9>().noalias() = qg * Gg * Gg.transpose();
  Q.template topLeftCorner<9, 9>().noalias() += qa * Ga * Ga.transpose();
  Q.template block<3, 3>(kBg, kBg).diagonal().setConstant(
      noise.gyro_random_walk * noise.gyro_random_walk * dt);
  Q.template block<3, 3>(kBa, kBa).diagonal().setConstant(
      noise.accel_random_walk * noise.accel_random_walk * dt);
}

}  // namespace pvcoat::estimation
