// pvcoat/interface/imu_to_body.hpp — the MSCKF's estimate (the IMU's pose and
// velocity, double time) -> the state the cascade flies on (the body frame at
// the centre of mass, model/quadrotor_state.hpp).
//
// The filter estimates the IMU frame i (estimation/imu_state.hpp: q_wi, p_w
// and v_w of the IMU origin, gyro bias). The controller's body frame b is at
// the centre of mass with x forward, y left, z up. The mounting gives
//   q_bi       IMU -> body rotation,
//   p_bi_b     the IMU origin relative to the centre of mass, body axes (m).
// Rigid-body kinematics, the IMU and the CoM being points of one body (the
// velocity field v_P = v_O + omega x r_OP; the "lever-arm" transformation of
// Groves, "Principles of GNSS, Inertial, and Multisensor Integrated Navigation
// Systems", 2nd ed., 2013):
//   q_wb    = q_wi (x) q_bi^-1
//   omega_b = R_bi (omega_m_i - b_g)                 (same angular velocity, body axes)
//   p_w     = p_imu_w - R_wb p_bi_b
//   v_w     = v_imu_w - R_wb (omega_b x p_bi_b)      (v_imu = v_cm + omega x r)
// i.e. v_body = v_imu + omega x r with r = -p_bi_b the arm from the IMU to the CoM.
// Time: filters keep time in double (a float clock at 1e5 s resolves 8 ms);
// control_step_s() takes the difference in double before it becomes the
// cascade's Scalar dt.
// Bad input (non-finite, a quaternion norm off 1 by more than 1e-3, an arm
// beyond 10 m) returns the Status and leaves `out` untouched.
#pragma once

#include <cmath>

#include "pvcoat/core/finite.hpp"
#include "pvcoat/core/scalar.hpp"
#include "pvcoat/core/status.hpp"
#include "pvcoat/core/types.hpp"
#include "pvcoat/estimation/imu_state.hpp"
#include "pvcoat/model/quadrotor_state.hpp"

namespace pvcoat::interface {

template <typename Scalar>
struct ImuMounting {
  Quaternion<Scalar> q_bi = Quaternion<Scalar>::Identity();  // IMU -> body
  Vector3<Scalar> p_bi_b = Vector3<Scalar>::Zero();          // IMU origin from the CoM, body (m)

  Status validate() const {
    if (!all_finite(q_bi) || !all_finite(p_bi_b)) return Status::kNonFinite;
    if (!(std::abs(q_bi.norm() - Scalar(1)) <= ScalarTraits<Scalar>::kUnitNormBand) ||
        !all_within(p_bi_b, Scalar(10))) {
      return Status::kInvalidParameter;
    }
    return Status::kOk;
  }
};

/// The body state from the filter's IMU state and the latest gyro sample
/// `omega_m_i` (raw, IMU axes; the state's gyro bias is removed here).
/// rotor_speed_rad_s of `out` is left as it was (the cascade ignores it).
template <typename Scalar>
inline Status body_state_from_imu(const estimation::ImuState<Scalar>& x,
                                  const Vector3<Scalar>& omega_m_i, const ImuMounting<Scalar>& m,
                                  model::QuadrotorState<Scalar>& out) {
  Status s = m.validate();
  if (s != Status::kOk) return s;
  if (!all_finite(x.q_wb) || !all_finite(x.p_w) || !all_finite(x.v_w) || !all_finite(x.bg_b) ||
      !all_finite(omega_m_i)) {
    return Status::kNonFinite;
  }
  if (!(std::abs(x.q_wb.norm() - Scalar(1)) <= ScalarTraits<Scalar>::kUnitNormBand)) {
    return Status::kInvalidParameter;
  }
  const Quaternion<Scalar> q_bi = m.q_bi.normalized();
  const Quaternion<Scalar> q_wb = (x.q_wb.normalized() * q_bi.conjugate()).normalized();
  const Vector3<Scalar> omega_b = q_bi * (omega_m_i - x.bg_b);
  out.q_wb = q_wb;
  out.omega_b = omega_b;
  out.p_w = x.p_w - q_wb * m.p_bi_b;
  out.v_w = x.v_w - q_wb * omega_b.cross(m.p_bi_b);
  return Status::kOk;
}

/// The inverse: where the IMU is and how it moves for a body state (for a
/// simulator or a filter's initial state). Writes q_wb, p_w, v_w of `x` (q_wb
/// there is q_wi, the filter's convention) and the true rate in IMU axes;
/// biases are left as they were.
template <typename Scalar>
inline Status imu_state_from_body(const model::QuadrotorState<Scalar>& b,
                                  const ImuMounting<Scalar>& m, estimation::ImuState<Scalar>& x,
                                  Vector3<Scalar>& omega_i) {
  Status s = m.validate();
  if (s != Status::kOk) return s;
  if (!all_finite(b.q_wb) || !all_finite(b.p_w) || !all_finite(b.v_w) || !all_finite(b.omega_b)) {
    return Status::kNonFinite;
  }
  if (!(std::abs(b.q_wb.norm() - Scalar(1)) <= ScalarTraits<Scalar>::kUnitNormBand)) {
    return Status::kInvalidParameter;
  }
  const Quaternion<Scalar> q_bi = m.q_bi.normalized();
  const Quaternion<Scalar> q_wb = b.q_wb.normalized();
  x.q_wb = (q_wb * q_bi).normalized();
  x.p_w = b.p_w + q_wb * m.p_bi_b;
  x.v_w = b.v_w + q_wb * b.omega_b.cross(m.p_bi_b);
  omega_i = q_bi.conjugate() * b.omega_b;
  return Status::kOk;
}

/// dt for the cascade from two filter times (double s): kNonFinite, or
/// kOutOfOrder when t_s <= t_prev_s; dt untouched then.
template <typename Scalar>
inline Status control_step_s(double t_s, double t_prev_s, Scalar& dt_s) {
  if (!std::isfinite(t_s) || !std::isfinite(t_prev_s)) return Status::kNonFinite;
  if (!(t_s > t_prev_s)) return Status::kOutOfOrder;
  dt_s = static_cast<Scalar>(t_s - t_prev_s);
  return Status::kOk;
}

}  // namespace pvcoat::interface
