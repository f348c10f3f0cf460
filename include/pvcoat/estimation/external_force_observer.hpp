// pvcoat/estimation/external_force_observer.hpp — the force that wind (and
// anything else outside the rotors' thrust) exerts on the vehicle, read from
// the flight data: estimated acceleration, attitude and the thrust the rotors
// were commanded.
//
// Newton for the rigid body (paper eq. (3) with an outside force f_ext, world
// frame, z up):
//   m a_w = T R_wb e_z - m g e_z + f_ext
// so every step gives a raw reading
//   f_raw = m (a_w + g e_z) - T_lag R_wb e_z,
// and the estimate is that reading through a first-order low-pass of
// bandwidth w_i per axis (the acceleration-based estimator of Tomic, Ott &
// Haddadin, "External wrench estimation, collision detection, and reflex
// reaction for flying robots", IEEE T-RO 33(6), 2017, Sec. IV-A; used for
// metric wind estimation in Tomic et al., ICRA 2015). a_w is the kinematic
// acceleration: the IMU's specific force rotated to the world plus gravity
// (what mission::NavigationEstimate::a_w holds), so rotor and body drag in
// the wind, which the accelerometer feels and the thrust model does not, is
// what f_ext collects: the paper's future work, "active wind estimation from
// IMU data" (Sec. VI).
//
// T_lag is the commanded collective thrust through the motor lag the flight
// stack believes (first-order, time constant tau): the rotors reach a new
// command tau later, and a reading that used the command itself would see a
// phantom force at every thrust change.
//
// Discretisation: exact for inputs held over the step (zero-order hold):
//   x+ = x + (1 - exp(-dt / tau)) (u - x)  (motor lag),
//   f+ = f + (1 - exp(-w dt)) (f_raw - f)  (per axis).
// An axis with w = 0 is not estimated (its force stays 0). The default
// estimates the horizontal axes only: vertically, ground effect and the
// liquid's mass have their own models (aero/ground_effect_compensation.hpp,
// payload/), and a vertical force estimate fed forward would absorb (and hide)
// both.
//
// Bandwidth: the reading carries the accelerometer's noise (white, sigma_a)
// times m; the low-pass passes sigma_f ~= m sigma_a sqrt(w dt / 2). A force
// fed forward at w must also stay below the attitude loop that realises it
// (control/attitude_controller.hpp, crossover 6 rad/s) so the feed-forward
// does not chase its own tilt transients: w = 3 rad/s is half of it.
//
// Accepted ranges (update(); outside: a Status and the state unchanged):
// dt in [1e-5, 0.1] s, mass in [1e-3, 1e3] kg, thrust in [0, 1e7] N, |a_w| <=
// 1e3 m/s^2 per axis, |q_wb| within ScalarTraits::kUnitNormBand of 1.
#pragma once

#include <cmath>

#include "pvcoat/core/finite.hpp"
#include "pvcoat/core/scalar.hpp"
#include "pvcoat/core/status.hpp"
#include "pvcoat/core/types.hpp"

namespace pvcoat::estimation {

template <typename Scalar>
struct ExternalForceObserverOptions {
  /// Low-pass bandwidth per world axis (rad/s); 0: the axis is not estimated.
  Vector3<Scalar> bandwidth_rad_s = Vector3<Scalar>(Scalar(3), Scalar(3), Scalar(0));
  /// Motor time constant the flight stack believes (s); 0: thrust follows the
  /// command at once.
  Scalar thrust_lag_s = Scalar(0.03);

  Status validate() const {
    if (!all_finite(bandwidth_rad_s) || !is_finite(thrust_lag_s)) return Status::kNonFinite;
    if (!all_within(bandwidth_rad_s, Scalar(0), Scalar(1e3)) || !within(thrust_lag_s, Scalar(0), Scalar(10))) {
      return Status::kInvalidParameter;
    }
    return Status::kOk;
  }
};

template <typename Scalar>
class ExternalForceObserver {
 public:
  using Options = ExternalForceObserverOptions<Scalar>;
  static constexpr Scalar kMinDt = Scalar(1e-5);    // s
  static constexpr Scalar kMaxDt = Scalar(0.1);     // s
  static constexpr Scalar kMinMass = Scalar(1e-3);  // kg
  static constexpr Scalar kMaxMass = Scalar(1e3);   // kg
  static constexpr Scalar kMaxThrust = Scalar(1e7); // N
  static constexpr Scalar kMaxAccel = Scalar(1e3);  // m/s^2

  /// Invalid options: kInvalidParameter / kNonFinite and nothing changes.
  Status configure(const Options& o) {
    const Status s = o.validate();
    if (s != Status::kOk) return s;
    opt_ = o;
    reset();
    return Status::kOk;
  }

  /// Forget the estimate (e.g. on the ground, where the pad's reaction is an
  /// outside force too). The next update starts the motor lag at its command.
  void reset() {
    force_w_.setZero();
    thrust_lag_n_ = Scalar(0);
    started_ = false;
  }

  /// One step: dt since the last one (s), the mass the position loop uses
  /// (kg), the estimated attitude, the collective thrust commanded over the
  /// last step (N) and the estimated kinematic acceleration (m/s^2, world).
  Status update(Scalar dt_s, Scalar mass_kg, const Quaternion<Scalar>& q_wb, Scalar thrust_cmd_n,
                const Vector3<Scalar>& a_w) {
    if (!is_finite(dt_s) || !is_finite(mass_kg) || !is_finite(thrust_cmd_n) || !all_finite(a_w) ||
        !all_finite(q_wb.coeffs())) {
      return Status::kNonFinite;
    }
    if (!within(dt_s, kMinDt, kMaxDt) || !within(mass_kg, kMinMass, kMaxMass) ||
        !within(thrust_cmd_n, Scalar(0), kMaxThrust) || !all_within(a_w, kMaxAccel) ||
        !(std::abs(q_wb.norm() - Scalar(1)) <= ScalarTraits<Scalar>::kUnitNormBand)) {
      return Status::kOutOfRange;
    }
    // Motor lag, exact ZOH (the first step starts at the command).
    if (!started_ || !(opt_.thrust_lag_s > Scalar(0))) {
      thrust_lag_n_ = thrust_cmd_n;
    } else {
      thrust_lag_n_ += (Scalar(1) - std::exp(-dt_s / opt_.thrust_lag_s)) * (thrust_cmd_n - thrust_lag_n_);
    }
    const Vector3<Scalar> z_b_w = q_wb.normalized() * Vector3<Scalar>::UnitZ();
    // Newton, paper eq. (3) solved for the outside force.
    const Vector3<Scalar> f_raw =
        mass_kg * (a_w + Vector3<Scalar>(Scalar(0), Scalar(0), kGravity<Scalar>)) - thrust_lag_n_ * z_b_w;
    for (int i = 0; i < 3; ++i) {
      const Scalar w = opt_.bandwidth_rad_s[i];
      if (!(w > Scalar(0))) continue;
      // The first reading is taken as it is: a low-pass started at zero would
      // report a steady wind as a slow ramp.
      const Scalar alpha = started_ ? Scalar(1) - std::exp(-w * dt_s) : Scalar(1);
      force_w_[i] += alpha * (f_raw[i] - force_w_[i]);
    }
    started_ = true;
    return Status::kOk;
  }

  /// Estimated outside force (N, world); zero on axes not estimated.
  const Vector3<Scalar>& force_w() const { return force_w_; }
  /// The thrust the observer believes the rotors produce (N, after the lag).
  Scalar thrust_lag_n() const { return thrust_lag_n_; }
  bool started() const { return started_; }
  const Options& options() const { return opt_; }

 private:
  Options opt_{};
  Vector3<Scalar> force_w_ = Vector3<Scalar>::Zero();
  Scalar thrust_lag_n_ = Scalar(0);
  bool started_ = false;
};

}  // namespace pvcoat::estimation
