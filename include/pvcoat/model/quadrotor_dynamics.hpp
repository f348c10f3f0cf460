// pvcoat/model/quadrotor_dynamics.hpp — continuous-time rigid-body and motor
// dynamics, paper eq. (1)-(4), with external effects.
//
// Frames: world z up; body x forward, y left, z up; q_wb body -> world.
//   m s'' = [0, 0, -m g]^T + R_wb [0, 0, T]^T + f_ext,w          paper eq. (3)
//   J w'  = tau - w x J w (+ tau_ext,b)                            paper eq. (4)
//   q'    = 1/2 q (x) [0, w]
//   w_i'  = (w_cmd,i - w_i) / tau_motor   first-order motor lag (Sec. II-A model)
// Rotor i thrust k_f w_i^2 is scaled by the effect's rotor_thrust_factor and
// then acts at the rotor position, so that a per-rotor ground effect produces
// the torque it does on the real vehicle (paper Sec. IV-A):
//   tau = sum_i p_i x (0, 0, F_i) + (0, 0, s_i k_m w_i^2),
// positions p_i and spin signs s_i from QuadrotorParams::airframe
// (model/airframe.hpp); for the paper's layout this is eq. (2) term by term.
// Not modelled: rotor gyroscopic torque, blade flapping, rotor drag (small at
// the few-cm/s speeds of the coating task).
#pragma once

#include "pvcoat/core/scalar.hpp"
#include "pvcoat/core/status.hpp"
#include "pvcoat/core/so3.hpp"
#include "pvcoat/core/types.hpp"
#include "pvcoat/model/external_wrench.hpp"
#include "pvcoat/model/quadrotor_params.hpp"
#include "pvcoat/model/quadrotor_state.hpp"

namespace pvcoat::model {

/// The plant model: parameters plus the quantities derived from them once.
template <typename Scalar>
class Quadrotor {
 public:
  using State = QuadrotorState<Scalar>;
  using Packed = typename State::Packed;

  Quadrotor() { configure(QuadrotorParams<Scalar>{}); }

  /// Validates and adopts `p`; on failure the previous parameters stay.
  Status configure(const QuadrotorParams<Scalar>& p) {
    const Status s = p.validate();
    if (s != Status::kOk) return s;
    params_ = p;
    inertia_inv_ = p.inertia_kgm2.inverse();
    moment_arm_m_ = p.moment_arm_m();
    paper_layout_ = p.paper_layout();
    for (int i = 0; i < 4; ++i) {
      const Vector3<Scalar> r = p.rotor_position_b(i);
      roll_arm_m_(i) = r.y();    // (p_i x F e_z)_x = y_i F
      pitch_arm_m_(i) = -r.x();  // (p_i x F e_z)_y = -x_i F
      yaw_sign_(i) = p.yaw_sign(i);
    }
    inv_motor_tau_ = p.motor_time_constant_s > Scalar(0) ? Scalar(1) / p.motor_time_constant_s
                                                         : Scalar(0);
    return Status::kOk;
  }
  const QuadrotorParams<Scalar>& params() const { return params_; }

  /// Per-rotor force (N) after external per-rotor effects; fills `ext` with
  /// everything the effect adds.
  template <typename Effect>
  Vector4<Scalar> rotor_forces_n(const State& x, Scalar t_s, const Effect& effect,
                                 ExternalWrench<Scalar>& ext) const {
    const Vector4<Scalar> nominal =
        params_.k_f * x.rotor_speed_rad_s.array().square().matrix();
    effect.add_to(x, nominal, t_s, ext);
    return (nominal.array() * ext.rotor_thrust_factor.array()).matrix() + ext.rotor_force_n;
  }

  /// Time derivative of the packed state. `omega_cmd` is the rotor speed
  /// command (within limits), `mass_kg` the current mass (varies as liquid
  /// leaves). With a zero motor time constant the rotor speeds are algebraic
  /// (the plant sets them to the command) and their derivative is 0.
  template <typename Effect>
  Packed derivative(const Packed& packed, const Vector4<Scalar>& omega_cmd, Scalar mass_kg,
                    Scalar t_s, const Effect& effect) const {
    static_assert(is_effect_v<Effect, Scalar>,
                  "Effect must provide add_to(state, rotor_thrust_n, t, ExternalWrench&) const");
    State x = State::unpack(packed);
    // Intermediate RK4 stages are not unit quaternions.
    x.q_wb.normalize();

    ExternalWrench<Scalar> ext;
    const Vector4<Scalar> F = rotor_forces_n(x, t_s, effect, ext);
    const Vector4<Scalar> w2 = x.rotor_speed_rad_s.array().square().matrix();

    // Thrust and torques at the rotor positions: identical to eq. (1)-(2) for
    // unscaled rotors, and right when each rotor is scaled on its own.
    const Scalar a = moment_arm_m_;
    const Scalar T = F.sum();                                          // eq. (1)
    const Vector3<Scalar> tau_rotors =
        paper_layout_
            ? Vector3<Scalar>(a * (-F(0) - F(1) + F(2) + F(3)),        // eq. (2)
                              a * (-F(0) + F(1) + F(2) - F(3)),
                              params_.k_m * (w2(0) - w2(1) + w2(2) - w2(3)))
            : Vector3<Scalar>(roll_arm_m_.dot(F), pitch_arm_m_.dot(F),
                              params_.k_m * yaw_sign_.dot(w2));
    const Vector3<Scalar> tau_b = tau_rotors + ext.torque_b;

    const Vector3<Scalar> g_w(Scalar(0), Scalar(0), -kGravity<Scalar>);
    const Matrix3<Scalar>& J = params_.inertia_kgm2;

    Packed d;
    d.template segment<3>(0) = x.v_w;
    // R_wb e_z, the thrust direction, from the quaternion without forming R.
    const Scalar qx = x.q_wb.x(), qy = x.q_wb.y(), qz = x.q_wb.z(), qw = x.q_wb.w();
    const Vector3<Scalar> z_b_w(Scalar(2) * (qx * qz + qw * qy), Scalar(2) * (qy * qz - qw * qx),
                                Scalar(1) - Scalar(2) * (qx * qx + qy * qy));
    d.template segment<3>(3) = g_w + (T * z_b_w + ext.force_w) / mass_kg;  // eq. (3)
    d.template segment<4>(6) = so3::quat_derivative(x.q_wb, x.omega_b);
    d.template segment<3>(10) = inertia_inv_ * (tau_b - x.omega_b.cross(J * x.omega_b));  // eq. (4)
    d.template segment<4>(13) = (omega_cmd - x.rotor_speed_rad_s) * inv_motor_tau_;
    return d;
  }

 private:
  QuadrotorParams<Scalar> params_;
  Matrix3<Scalar> inertia_inv_ = Matrix3<Scalar>::Identity();
  Scalar moment_arm_m_ = Scalar(0);
  bool paper_layout_ = true;  // eq. (2) as the paper writes it
  Vector4<Scalar> roll_arm_m_ = Vector4<Scalar>::Zero();
  Vector4<Scalar> pitch_arm_m_ = Vector4<Scalar>::Zero();
  Vector4<Scalar> yaw_sign_ = Vector4<Scalar>::Zero();
  Scalar inv_motor_tau_ = Scalar(0);  // 0 when the motors are algebraic
};

}  // namespace pvcoat::model
