// pvcoat/model/quadrotor_state.hpp — the rigid-body + motor state of the plant.
//
// World frame z up (gravity (0, 0, -9.81)), body x forward, y left, z up.
// q_wb maps body vectors to world (Eigen Hamilton quaternion).
#pragma once

#include <Eigen/Core>

#include "pvcoat/core/types.hpp"

namespace pvcoat::model {

template <typename Scalar>
struct QuadrotorState {
  Vector3<Scalar> p_w = Vector3<Scalar>::Zero();       // position of the CoM (m)
  Vector3<Scalar> v_w = Vector3<Scalar>::Zero();       // velocity of the CoM (m/s)
  Quaternion<Scalar> q_wb = Quaternion<Scalar>::Identity();
  Vector3<Scalar> omega_b = Vector3<Scalar>::Zero();   // body rates (rad/s)
  Vector4<Scalar> rotor_speed_rad_s = Vector4<Scalar>::Zero();

  /// Packed layout for integrators: [p(3) v(3) q.coeffs()(4: x y z w) omega(3) w_rotor(4)].
  static constexpr int kDim = 17;
  using Packed = Eigen::Matrix<Scalar, kDim, 1>;

  Packed pack() const {
    Packed x;
    x << p_w, v_w, q_wb.coeffs(), omega_b, rotor_speed_rad_s;
    return x;
  }
  static QuadrotorState unpack(const Packed& x) {
    QuadrotorState s;
    s.p_w = x.template segment<3>(0);
    s.v_w = x.template segment<3>(3);
    s.q_wb.coeffs() = x.template segment<4>(6);
    s.omega_b = x.template segment<3>(10);
    s.rotor_speed_rad_s = x.template segment<4>(13);
    return s;
  }
};

}  // namespace pvcoat::model
