// pvcoat/sim/plant.hpp — the simulated vehicle: rigid body + motors stepped at
// a fixed physics rate with RK4, external effects plugged in as a policy.
//
// Frames and numbering as model/quadrotor_params.hpp. The effect is evaluated
// at each RK4 stage (see model/external_wrench.hpp); mass is an input held
// over the step, so a tank model outside the plant can drain it.
#pragma once

#include <cmath>

#include "pvcoat/core/scalar.hpp"
#include "pvcoat/core/finite.hpp"
#include "pvcoat/core/status.hpp"
#include "pvcoat/model/external_wrench.hpp"
#include "pvcoat/model/quadrotor_dynamics.hpp"
#include "pvcoat/model/rk4.hpp"

namespace pvcoat::sim {

template <typename Scalar, typename Effect = model::NoEffect>
class Plant {
 public:
  using State = model::QuadrotorState<Scalar>;
  static_assert(model::is_effect_v<Effect, Scalar>,
                "Effect must provide add_to(state, rotor_thrust_n, t, ExternalWrench&) const");

  Plant() = default;
  explicit Plant(const Effect& effect) : effect_(effect) {}

  /// Adopts new vehicle parameters (validated; unchanged on failure).
  Status configure(const model::QuadrotorParams<Scalar>& p) { return model_.configure(p); }

  /// Sets the state and time. Rejects non-finite values and rotor speeds
  /// outside [omega_min, omega_max].
  Status reset(const State& x, Scalar t_s = Scalar(0)) {
    if (!all_finite(x.p_w) || !all_finite(x.v_w) || !all_finite(x.q_wb) ||
        !all_finite(x.omega_b) || !all_finite(x.rotor_speed_rad_s) || !is_finite(t_s)) {
      return Status::kNonFinite;
    }
    if (std::abs(x.q_wb.norm() - Scalar(1)) > ScalarTraits<Scalar>::kUnitNormBand) return Status::kInvalidParameter;
    if (!speeds_in_limits(x.rotor_speed_rad_s)) return Status::kOutOfRange;
    state_ = x;
    state_.q_wb.normalize();
    t_s_ = t_s;
    return Status::kOk;
  }

  /// Advances by dt with rotor speed command `omega_cmd` (rad/s) and mass
  /// `mass_kg`. Commands outside the speed limits are rejected, not clamped:
  /// the mixer owns saturation, and the plant reports a caller that bypassed it.
  Status step(Scalar dt, const Vector4<Scalar>& omega_cmd, Scalar mass_kg) {
    if (!is_finite(dt) || !(dt > Scalar(0))) return Status::kNonPositiveStep;
    if (!all_finite(omega_cmd) || !is_finite(mass_kg)) return Status::kNonFinite;
    if (!(mass_kg > Scalar(0))) return Status::kInvalidParameter;
    if (!speeds_in_limits(omega_cmd)) return Status::kOutOfRange;

    typename State::Packed x0 = state_.pack();
    if (!(model_.params().motor_time_constant_s > Scalar(0))) x0.template segment<4>(13) = omega_cmd;
    const auto f = [&](Scalar t, const typename State::Packed& x) {
      return model_.derivative(x, omega_cmd, mass_kg, t, effect_);
    };
    const auto renormalise = [](typename State::Packed& x) {
      x.template segment<4>(6).normalize();
    };
    const typename State::Packed x1 = model::rk4_step(f, x0, t_s_, dt, renormalise);
    if (!all_finite(x1)) return Status::kNonFinite;  // an effect produced garbage
    state_ = State::unpack(x1);
    t_s_ += dt;
    return Status::kOk;
  }

  const State& state() const { return state_; }
  Scalar time_s() const { return t_s_; }
  const model::Quadrotor<Scalar>& model() const { return model_; }
  Effect& effect() { return effect_; }
  const Effect& effect() const { return effect_; }

  /// The net per-rotor forces and external wrench at the current state (for logging).
  Vector4<Scalar> rotor_forces_n(model::ExternalWrench<Scalar>& ext) const {
    return model_.rotor_forces_n(state_, t_s_, effect_, ext);
  }

 private:
  bool speeds_in_limits(const Vector4<Scalar>& w) const {
    const auto& p = model_.params();
    return (w.array() >= p.omega_min_rad_s).all() && (w.array() <= p.omega_max_rad_s).all();
  }

  model::Quadrotor<Scalar> model_;
  Effect effect_{};
  State state_{};
  Scalar t_s_ = Scalar(0);
};

}  // namespace pvcoat::sim
