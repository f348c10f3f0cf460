// pvcoat/interface/motor_command.hpp — rotor speed (rad/s, what the cascade
// commands) <-> normalised motor command u in [0, 1] (what an autopilot's
// output driver takes: PX4's actuator_motors, an ESC's throttle), with idle.
//
// Model (per rotor):
//   F = k_f w^2                                          (paper Sec. IV, model/)
//   rel = (F - F_idle) / (F_max - F_idle) = (w^2 - w_idle^2) / (w_max^2 - w_idle^2)
//   rel = f u^2 + (1 - f) u,   f = thrust_model_factor in [0, 1]
// The last line is PX4's thrust model, parameter THR_MDL_FAC ("Thrust to motor
// control signal model parameter ... rel_thrust = factor * rel_signal^2 +
// (1 - factor) * rel_signal", PX4 parameter reference; applied to the motor
// outputs in PX4-Autopilot src/lib/mixer_module/functions/FunctionMotors.hpp).
// f = 0: thrust linear in the command (PX4's default, an ESC with thrust
// linearisation); f = 1: rotor speed linear in the command (w = w_max u when
// w_idle = 0, a plain RPM-proportional ESC). u = 0 is ARMED IDLE, the ESC's
// minimum output (PX4: PWM_MIN / DSHOT_MIN), where the rotor turns at
// w_idle = QuadrotorParams::omega_min_rad_s; with w_idle = 0 the model is
// exactly PX4's. Disarmed (motors stopped) is the flight stack's state, not a
// command value here.
// Inverse, u = 2 rel / ((1 - f) + sqrt((1 - f)^2 + 4 f rel)): the root of the
// quadratic in the form without cancellation, valid for every f in [0, 1]
// (f = 0 gives u = rel, f = 1 gives u = sqrt(rel)).
// Speeds below idle give u = 0, above w_max u = 1 (clamped); commands outside
// [0, 1] are clamped the same way. Non-finite input -> kNonFinite, output
// untouched.
#pragma once

#include <cmath>

#include "pvcoat/core/finite.hpp"
#include "pvcoat/core/scalar.hpp"
#include "pvcoat/core/status.hpp"
#include "pvcoat/core/types.hpp"
#include "pvcoat/model/quadrotor_params.hpp"

namespace pvcoat::interface {

template <typename Scalar>
struct MotorCommandParams {
  Scalar omega_idle_rad_s = Scalar(0);     // rotor speed at u = 0 (armed idle)
  Scalar omega_max_rad_s = Scalar(1195);   // rotor speed at u = 1
  Scalar thrust_model_factor = Scalar(0);  // PX4 THR_MDL_FAC, [0, 1]

  /// The vehicle's speed range (omega_min_rad_s is its idle) and PX4's factor.
  static MotorCommandParams for_vehicle(const model::QuadrotorParams<Scalar>& v,
                                        Scalar thrust_model_factor) {
    MotorCommandParams p;
    p.omega_idle_rad_s = v.omega_min_rad_s;
    p.omega_max_rad_s = v.omega_max_rad_s;
    p.thrust_model_factor = thrust_model_factor;
    return p;
  }
  Status validate() const {
    if (!is_finite(omega_idle_rad_s) || !is_finite(omega_max_rad_s) ||
        !is_finite(thrust_model_factor)) {
      return Status::kNonFinite;
    }
    if (!(omega_idle_rad_s >= Scalar(0)) || !(omega_max_rad_s > omega_idle_rad_s) ||
        !(omega_max_rad_s <= Scalar(1e5)) || !within(thrust_model_factor, Scalar(0), Scalar(1))) {
      return Status::kInvalidParameter;
    }
    return Status::kOk;
  }
};

template <typename Scalar>
class MotorCommandMap {
 public:
  MotorCommandMap() { configure(MotorCommandParams<Scalar>{}); }

  /// Validated; unchanged on failure.
  Status configure(const MotorCommandParams<Scalar>& p) {
    const Status s = p.validate();
    if (s != Status::kOk) return s;
    p_ = p;
    w2_idle_ = p.omega_idle_rad_s * p.omega_idle_rad_s;
    w2_span_ = p.omega_max_rad_s * p.omega_max_rad_s - w2_idle_;
    return Status::kOk;
  }
  const MotorCommandParams<Scalar>& params() const { return p_; }

  /// Rotor speeds (rad/s) -> commands u in [0, 1].
  Status command_from_speed(const Vector4<Scalar>& omega_rad_s, Vector4<Scalar>& u) const {
    if (!all_finite(omega_rad_s)) return Status::kNonFinite;
    const Scalar f = p_.thrust_model_factor, b = Scalar(1) - f;
    Vector4<Scalar> out;
    for (int i = 0; i < 4; ++i) {
      const Scalar rel = clamp((omega_rad_s(i) * omega_rad_s(i) - w2_idle_) / w2_span_, Scalar(0),
                               Scalar(1));
      out(i) = rel > Scalar(0) ? Scalar(2) * rel / (b + std::sqrt(b * b + Scalar(4) * f * rel))
                               : Scalar(0);
    }
    u = out.cwiseMin(Scalar(1));
    return Status::kOk;
  }

  /// Commands u (clamped to [0, 1]) -> rotor speeds (rad/s), the forward model.
  Status speed_from_command(const Vector4<Scalar>& u, Vector4<Scalar>& omega_rad_s) const {
    if (!all_finite(u)) return Status::kNonFinite;
    const Scalar f = p_.thrust_model_factor;
    Vector4<Scalar> out;
    for (int i = 0; i < 4; ++i) {
      const Scalar c = clamp(u(i), Scalar(0), Scalar(1));
      const Scalar rel = f * c * c + (Scalar(1) - f) * c;
      out(i) = std::sqrt(w2_idle_ + rel * w2_span_);
    }
    omega_rad_s = out;
    return Status::kOk;
  }

 private:
  MotorCommandParams<Scalar> p_{};
  Scalar w2_idle_ = Scalar(0);
  Scalar w2_span_ = Scalar(1);
};

}  // namespace pvcoat::interface
