// pvcoat/estimation/imu_state.hpp — the inertial part of the filter state and
// the error-state convention every estimation header uses.
//
// Nominal state: q_wb (Eigen Hamilton, body = IMU frame -> world), p_w, v_w
// (world, z up, gravity (0, 0, -9.81)), gyro bias bg_b [rad/s], accel bias
// ba_b [m/s^2]; measurements are omega_m = omega_b + bg + n_g and
// a_m = R_wb^T (a_w - g_w) + ba + n_a.
//
// Error state (15): [dtheta_w, dp_w, dv_w, dbg, dba] with a LEFT (world-frame)
// orientation error R_wb = Exp(dtheta_w) R_hat_wb, all others additive. The
// world-frame error gives Phi_theta_theta = I and makes the unobservable yaw
// direction of the linearised system explicit (Hesch et al., "Consistency
// analysis and improvement of vision-aided inertial navigation", IEEE T-RO
// 2014, eq. 41), which first-estimate Jacobians then preserve (Li &
// Mourikis, "High-precision, consistent EKF-based visual-inertial odometry",
// IJRR 2013, eqs. 30-32). It plays the role of OpenVINS' global JPL error.
// Each pose clone carries [dtheta_w, dp_w] (6) in the same convention.
#pragma once

#include "pvcoat/core/types.hpp"

namespace pvcoat::estimation {

namespace layout {
constexpr int kTheta = 0;
constexpr int kPos = 3;
constexpr int kVel = 6;
constexpr int kBg = 9;
constexpr int kBa = 12;
constexpr int kImuDim = 15;
constexpr int kCloneDim = 6;  // [dtheta_w, dp_w]
}  // namespace layout

template <typename Scalar>
struct ImuState {
  Quaternion<Scalar> q_wb = Quaternion<Scalar>::Identity();
  Vector3<Scalar> p_w = Vector3<Scalar>::Zero();
  Vector3<Scalar> v_w = Vector3<Scalar>::Zero();
  Vector3<Scalar> bg_b = Vector3<Scalar>::Zero();
  Vector3<Scalar> ba_b = Vector3<Scalar>::Zero();
};

}  // namespace pvcoat::estimation
