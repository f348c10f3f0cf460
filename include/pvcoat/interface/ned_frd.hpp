// pvcoat/interface/ned_frd.hpp — pvcoat's frames (world ENU, body FLU) to and
// from the aerospace frames of PX4 and most autopilots (world NED, body FRD).
//
// pvcoat: world z up, taken as ENU (x east, y north, z up); body x forward,
// y left, z up (FLU). This is the ROS convention (REP 103, "Standard Units of
// Measure and Coordinate Conventions": ENU world, FLU body). PX4: local world
// frame NED (x north, y east, z down), body FRD (x forward, y right, z down)
// (PX4 user guide, "Coordinate Frames"; MAVROS and the PX4 ROS 2 bridge
// convert with the same two rotations).
//   world: v_ned = R_ne v_enu,  R_ne = [0 1 0; 1 0 0; 0 0 -1]  (pi about (1,1,0)/sqrt2)
//   body:  v_frd = R_fb v_flu,  R_fb = diag(1, -1, -1)          (pi about x)
// Both are rotations (det +1) and their own inverses, so every function here
// is its own inverse and each pair below is the same map in both directions.
// Quaternions (Eigen Hamilton, q_ab maps frame-b vectors into frame a):
//   q_ned_frd = q_ne (x) q_enu_flu (x) q_fb,  q_ne = (0, 1/sqrt2, 1/sqrt2, 0),
//   q_fb = (0, 1, 0, 0) [w, x, y, z], which multiplies out to
//   (w, x, y, z)_ned_frd = 1/sqrt2 (w + z, x + y, x - y, w - z)_enu_flu
// (q and -q are the same rotation; this sign keeps w > 0 near level flight
// facing east). Heading:
//   yaw_ned = pi/2 - yaw_enu (wrapped to [-pi, pi]), yaw_rate_ned = -yaw_rate_enu,
// yaw_enu measured from east counter-clockwise about up, yaw_ned from north
// clockwise about down.
// Rotor speeds are not a frame quantity and pass through unchanged; PX4's motor
// numbering differs from the paper's (model/airframe.hpp).
// Exact up to one rounding of 1/sqrt2 in quaternions and of pi/2 in yaw; no
// Status: every finite input has a finite image, non-finite maps to non-finite.
#pragma once

#include <cmath>

#include "pvcoat/control/position_controller.hpp"
#include "pvcoat/core/scalar.hpp"
#include "pvcoat/core/types.hpp"
#include "pvcoat/model/quadrotor_state.hpp"

namespace pvcoat::interface {

/// World vectors (positions, velocities, accelerations): ENU <-> NED.
template <typename Scalar>
inline Vector3<Scalar> enu_to_ned(const Vector3<Scalar>& v_enu) {
  return Vector3<Scalar>(v_enu.y(), v_enu.x(), -v_enu.z());
}
template <typename Scalar>
inline Vector3<Scalar> ned_to_enu(const Vector3<Scalar>& v_ned) {
  return Vector3<Scalar>(v_ned.y(), v_ned.x(), -v_ned.z());
}

/// Body vectors (angular rates, body forces, lever arms): FLU <-> FRD.
template <typename Scalar>
inline Vector3<Scalar> flu_to_frd(const Vector3<Scalar>& v_flu) {
  return Vector3<Scalar>(v_flu.x(), -v_flu.y(), -v_flu.z());
}
template <typename Scalar>
inline Vector3<Scalar> frd_to_flu(const Vector3<Scalar>& v_frd) {
  return Vector3<Scalar>(v_frd.x(), -v_frd.y(), -v_frd.z());
}

/// Attitude: q_enu_flu (body FLU -> world ENU) <-> q_ned_frd (body FRD -> world NED).
template <typename Scalar>
inline Quaternion<Scalar> q_enu_flu_to_ned_frd(const Quaternion<Scalar>& q) {
  const Scalar s = Scalar(1) / std::sqrt(Scalar(2));
  return Quaternion<Scalar>(s * (q.w() + q.z()), s * (q.x() + q.y()), s * (q.x() - q.y()),
                            s * (q.w() - q.z()));
}
template <typename Scalar>
inline Quaternion<Scalar> q_ned_frd_to_enu_flu(const Quaternion<Scalar>& q) {
  return q_enu_flu_to_ned_frd(q);  // the same involution (header comment)
}

/// a wrapped to [-pi, pi].
template <typename Scalar>
inline Scalar wrap_pi(Scalar a) {
  const Scalar two_pi = Scalar(2) * kPi<Scalar>;
  Scalar r = std::fmod(a + kPi<Scalar>, two_pi);
  if (r < Scalar(0)) r += two_pi;
  return r - kPi<Scalar>;
}

/// Heading: yaw_ned = pi/2 - yaw_enu, wrapped to [-pi, pi] (and back, the same map).
template <typename Scalar>
inline Scalar yaw_enu_to_ned(Scalar yaw_enu_rad) {
  return wrap_pi(kPi<Scalar> / Scalar(2) - yaw_enu_rad);
}
template <typename Scalar>
inline Scalar yaw_ned_to_enu(Scalar yaw_ned_rad) {
  return wrap_pi(kPi<Scalar> / Scalar(2) - yaw_ned_rad);
}

/// A vehicle state as PX4 states it (vehicle_local_position, vehicle_attitude,
/// vehicle_angular_velocity): world NED, body FRD.
template <typename Scalar>
struct NedFrdState {
  Vector3<Scalar> p_ned = Vector3<Scalar>::Zero();       // m
  Vector3<Scalar> v_ned = Vector3<Scalar>::Zero();       // m/s
  Quaternion<Scalar> q_ned_frd = Quaternion<Scalar>::Identity();  // level, facing north
  Vector3<Scalar> omega_frd = Vector3<Scalar>::Zero();   // rad/s
  Vector4<Scalar> rotor_speed_rad_s = Vector4<Scalar>::Zero();
};

template <typename Scalar>
inline NedFrdState<Scalar> to_ned_frd(const model::QuadrotorState<Scalar>& x) {
  NedFrdState<Scalar> y;
  y.p_ned = enu_to_ned(x.p_w);
  y.v_ned = enu_to_ned(x.v_w);
  y.q_ned_frd = q_enu_flu_to_ned_frd(x.q_wb);
  y.omega_frd = flu_to_frd(x.omega_b);
  y.rotor_speed_rad_s = x.rotor_speed_rad_s;
  return y;
}
template <typename Scalar>
inline model::QuadrotorState<Scalar> from_ned_frd(const NedFrdState<Scalar>& y) {
  model::QuadrotorState<Scalar> x;
  x.p_w = ned_to_enu(y.p_ned);
  x.v_w = ned_to_enu(y.v_ned);
  x.q_wb = q_ned_frd_to_enu_flu(y.q_ned_frd);
  x.omega_b = frd_to_flu(y.omega_frd);
  x.rotor_speed_rad_s = y.rotor_speed_rad_s;
  return x;
}

/// A position setpoint as PX4 states it (trajectory_setpoint: NED, yaw from
/// north clockwise).
template <typename Scalar>
struct NedPositionSetpoint {
  Vector3<Scalar> p_ned = Vector3<Scalar>::Zero();  // m
  Vector3<Scalar> v_ned = Vector3<Scalar>::Zero();  // m/s, feed-forward
  Vector3<Scalar> a_ned = Vector3<Scalar>::Zero();  // m/s^2, feed-forward
  Scalar yaw_rad = Scalar(0);
  Scalar yaw_rate_rad_s = Scalar(0);
};

template <typename Scalar>
inline NedPositionSetpoint<Scalar> to_ned(const control::PositionSetpoint<Scalar>& sp) {
  NedPositionSetpoint<Scalar> y;
  y.p_ned = enu_to_ned(sp.p_w);
  y.v_ned = enu_to_ned(sp.v_w);
  y.a_ned = enu_to_ned(sp.a_w);
  y.yaw_rad = yaw_enu_to_ned(sp.yaw_rad);
  y.yaw_rate_rad_s = -sp.yaw_rate_rad_s;
  return y;
}
template <typename Scalar>
inline control::PositionSetpoint<Scalar> from_ned(const NedPositionSetpoint<Scalar>& y) {
  control::PositionSetpoint<Scalar> sp;
  sp.p_w = ned_to_enu(y.p_ned);
  sp.v_w = ned_to_enu(y.v_ned);
  sp.a_w = ned_to_enu(y.a_ned);
  sp.yaw_rad = yaw_ned_to_enu(y.yaw_rad);
  sp.yaw_rate_rad_s = -y.yaw_rate_rad_s;
  return sp;
}

}  // namespace pvcoat::interface
