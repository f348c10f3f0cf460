// pvcoat/control/rate_controller.hpp — the inner loop: desired body rates ->
// body torques, PID with the derivative on the measurement, the inertia J and
// the gyroscopic term of paper eq. (4).
//
// Frames: body x forward, y left, z up; rates rad/s, torques N m.
// Law (paper eq. (4), J w' + w x J w = tau, solved for tau with a commanded
// angular acceleration; gains are in acceleration units so they do not depend
// on the vehicle's inertia):
//   alpha = Kp (w_des - w) + Ki int(w_des - w) dt - Kd d/dt(w)_filtered
//   tau   = J alpha + w x J w
// The derivative acts on the measured rate only (no kick on a setpoint step)
// and goes through a first-order low-pass (exact discretisation
// y += (1 - exp(-2 pi f_c dt)) (u - y)).
//
// Default gains (paper's vehicle: J = diag(6.6e-3, 6.6e-3, 1.14e-2) kg m^2,
// rotor-speed lag tau_m = 30 ms, which the linearised thrust F = k_f w^2
// inherits). With the plant w' = alpha / (tau_m s + 1) the P+D loop is
//   tau_m s^2 + (1 + Kd) s + Kp = 0.
// Roll/pitch Kp = 25 s^-1, Kd = 0.25: wn = sqrt(Kp / tau_m) = 28.9 rad/s,
// zeta = (1 + Kd) / (2 sqrt(Kp tau_m)) = 0.72 (4 % overshoot, 10-90 % rise
// ~75 ms for the continuous loop; the 500 Hz sampling adds ~1-2 ms of delay).
// Without D the same damping would allow only Kp ~ 16. Yaw Kp = 12 s^-1, no D:
// zeta = 0.83, wn = 20 rad/s (small yaw authority, see attitude_controller.hpp).
// Ki = 25 (roll/pitch) and 10 (yaw) s^-2 put the PI zero at 1 and 0.8 rad/s,
// ~25x below wn (PX4's default I/P ratio is ~1.3 rad/s): it removes steady
// torque disturbances (per-rotor ground effect over a tilted panel, CoM
// offsets) at the price of a slow ~4 % tail on a pure rate step; inside the
// attitude loop it adds no overshoot. Routh: (1 + Kd) Kp > tau_m Ki by 40x.
// Measured on the plant (tests/test_control.cpp, 1 rad/s step): rise 69 ms,
// overshoot 8.8 % (PI zero), the same as the continuous design model.
// Integrator limit 20 rad/s^2 (0.13 N m, ~1.1 N of rotor-force difference)
// roll/pitch, 5 rad/s^2 yaw.
// Derivative filter 40 Hz: 6x above the loop's wn, well below the 250 Hz Nyquist.
//
// Accepted ranges (anything else: a Status, state and held torque unchanged):
//   dt_s in [1e-5, 0.1] s: 100 kHz is above any gyro's output rate (<= 32 kHz);
//     below 10 Hz this loop (wn = 29 rad/s) cannot be stable. The lower bound is
//     what keeps the measured-rate derivative dw / dt finite: at dt = 1e-310 s
//     (or 1e-45 s in float) a 0.1 rad/s change is inf, and the filter then holds
//     NaN for ever. dt <= 0 or NaN: kNonPositiveStep; else outside: kOutOfRange.
//   |omega_b|, |omega_des_b| <= 1e3 rad/s per axis (gyros saturate at 35-70 rad/s):
//     kNonFinite for NaN/Inf, kOutOfRange beyond.
//   gains: kp <= 1e4 s^-1, ki <= 1e6 s^-2, kd <= 1e2, integral limit <= 1e6
//     rad/s^2 (all >= 0), derivative cut-off in (0, 1e5] Hz; inertia entries
//     |J_ij| <= 1e4 kg m^2 with the diagonal >= 1e-9 kg m^2.
// Within them every intermediate is bounded (|dw/dt| <= 2e8 rad/s^2, |tau| below
// 1e17 N m) and finite in float as in double; update() also checks the result
// before it commits anything.
#pragma once

#include <cmath>

#include "pvcoat/core/finite.hpp"
#include "pvcoat/core/scalar.hpp"
#include "pvcoat/core/status.hpp"
#include "pvcoat/core/types.hpp"

namespace pvcoat::control {

template <typename Scalar, typename CompensationPolicy, typename MassPolicy>
class Cascade;

template <typename Scalar>
struct RateGains {
  Vector3<Scalar> kp = Vector3<Scalar>(Scalar(25), Scalar(25), Scalar(12));     // s^-1
  Vector3<Scalar> ki = Vector3<Scalar>(Scalar(25), Scalar(25), Scalar(10));   // s^-2
  Vector3<Scalar> kd = Vector3<Scalar>(Scalar(0.25), Scalar(0.25), Scalar(0));  // 1
  /// Bound of the integrator's contribution (rad/s^2).
  Vector3<Scalar> integral_limit_rad_s2 = Vector3<Scalar>(Scalar(20), Scalar(20), Scalar(5));
  Scalar derivative_cutoff_hz = Scalar(40);

  Status validate() const {
    if (!all_finite(kp) || !all_finite(ki) || !all_finite(kd) ||
        !all_finite(integral_limit_rad_s2) || !is_finite(derivative_cutoff_hz)) {
      return Status::kNonFinite;
    }
    // Physical ranges of the header comment.
    if (!all_within(kp, Scalar(0), Scalar(1e4)) || !all_within(ki, Scalar(0), Scalar(1e6)) ||
        !all_within(kd, Scalar(0), Scalar(1e2)) ||
        !all_within(integral_limit_rad_s2, Scalar(0), Scalar(1e6)) ||
        !(derivative_cutoff_hz > Scalar(0)) || !(derivative_cutoff_hz <= Scalar(1e5))) {
      return Status::kInvalidParameter;
    }
    return Status::kOk;
  }
};

template <typename Scalar>
class RateController {
 public:
  /// Axis mask for `update`: the mixer could not deliver this axis last step,
  /// so its integrator may only shrink (anti-windup against actuator limits).
  enum Axis : unsigned { kAxisNone = 0, kAxisX = 1u, kAxisY = 2u, kAxisZ = 4u };

  /// Accepted step and rate ranges (header comment).
  static constexpr Scalar kMinDt = Scalar(1e-5);
  static constexpr Scalar kMaxDt = Scalar(0.1);
  static constexpr Scalar kMaxRate = Scalar(1e3);

  RateController() { set_inertia(Vector3<Scalar>(Scalar(6.6e-3), Scalar(6.6e-3), Scalar(1.14e-2)).asDiagonal()); }

  Status configure(const RateGains<Scalar>& g) {
    const Status s = g.validate();
    if (s != Status::kOk) return s;
    gains_ = g;
    filter_dt_s_ = Scalar(0);  // recompute the filter coefficient
    return Status::kOk;
  }
  /// Inertia about the centre of mass, body axes (kg m^2). Must be finite,
  /// symmetric and positive definite on the diagonal; unchanged on failure.
  Status set_inertia(const Matrix3<Scalar>& J) {
    if (!all_finite(J)) return Status::kNonFinite;
    if (!(J.diagonal().array() >= Scalar(1e-9)).all() || !all_within(J, Scalar(1e4)) ||
        !((J - J.transpose()).cwiseAbs().maxCoeff() <= ScalarTraits<Scalar>::kNormTolerance *
                                                           J.cwiseAbs().maxCoeff())) {
      return Status::kInvalidParameter;
    }
    J_ = J;
    return Status::kOk;
  }

  /// Clears integrator and derivative memory; the held torque becomes zero.
  void reset() {
    integral_.setZero();
    d_filtered_.setZero();
    omega_prev_.setZero();
    has_prev_ = false;
    last_.setZero();
  }

  /// Torque for measured rates `omega_b` and desired rates `omega_des_b` over
  /// `dt_s`. `saturated_axes` (Axis bits) marks axes the allocator limited.
  /// On bad input (non-finite, dt <= 0, outside the ranges of the header
  /// comment) returns the Status, leaves the state unchanged and writes the last
  /// valid torque (initially zero) to `torque_b`.
  Status update(const Vector3<Scalar>& omega_b, const Vector3<Scalar>& omega_des_b, Scalar dt_s,
                Vector3<Scalar>& torque_b, unsigned saturated_axes = kAxisNone) {
    const Status st = check(omega_b, omega_des_b, dt_s);
    if (st != Status::kOk) {
      torque_b = last_;
      return st;
    }
    // Commit only a finite result (unreachable within the ranges; the backstop
    // for the contract "no input leaves non-finite state behind").
    RateController next = *this;
    next.update_checked(omega_b, omega_des_b, dt_s, saturated_axes);
    if (!next.state_finite()) {
      torque_b = last_;
      return Status::kOutOfRange;
    }
    *this = next;
    torque_b = last_;
    return Status::kOk;
  }

  /// The checks of update(), for callers that run update_checked() themselves.
  static Status check(const Vector3<Scalar>& omega_b, const Vector3<Scalar>& omega_des_b,
                      Scalar dt_s) {
    if (!is_finite(dt_s) || !(dt_s > Scalar(0))) return Status::kNonPositiveStep;
    if (!all_finite(omega_b) || !all_finite(omega_des_b)) return Status::kNonFinite;
    if (!within(dt_s, kMinDt, kMaxDt) || !all_within(omega_b, kMaxRate) ||
        !all_within(omega_des_b, kMaxRate)) {
      return Status::kOutOfRange;
    }
    return Status::kOk;
  }

  const RateGains<Scalar>& gains() const { return gains_; }
  const Matrix3<Scalar>& inertia() const { return J_; }
  const Vector3<Scalar>& integral_rad_s2() const { return integral_; }
  const Vector3<Scalar>& last_command() const { return last_; }

 private:
  template <typename, typename, typename>
  friend class Cascade;

  /// Every member update_checked() writes (see PositionController::Memory).
  struct Memory {
    Vector3<Scalar> integral, d_filtered, omega_prev;
    bool has_prev;
    Scalar filter_dt_s, filter_k;
    Vector3<Scalar> last;
  };
  Memory memory() const {
    return Memory{integral_, d_filtered_, omega_prev_, has_prev_, filter_dt_s_, filter_k_, last_};
  }
  void restore_memory(const Memory& m) {
    integral_ = m.integral;
    d_filtered_ = m.d_filtered;
    omega_prev_ = m.omega_prev;
    has_prev_ = m.has_prev;
    filter_dt_s_ = m.filter_dt_s;
    filter_k_ = m.filter_k;
    last_ = m.last;
  }

  bool state_finite() const {
    return all_finite(last_) && all_finite(integral_) && all_finite(d_filtered_) &&
           is_finite(filter_k_);
  }

  /// update() after its checks passed.
  void update_checked(const Vector3<Scalar>& omega_b, const Vector3<Scalar>& omega_des_b,
                      Scalar dt_s, unsigned saturated_axes) {
    const Vector3<Scalar> e = omega_des_b - omega_b;
    // Derivative of the measurement, low-passed.
    if (has_prev_) {
      if (!exactly_equal(dt_s, filter_dt_s_)) {  // exp() only when the step changes
        filter_dt_s_ = dt_s;
        filter_k_ = Scalar(1) - std::exp(Scalar(-2) * kPi<Scalar> * gains_.derivative_cutoff_hz * dt_s);
      }
      d_filtered_ += filter_k_ * ((omega_b - omega_prev_) / dt_s - d_filtered_);
    }
    omega_prev_ = omega_b;
    has_prev_ = true;

    const Vector3<Scalar> i_new = (integral_ + gains_.ki.cwiseProduct(e) * dt_s)
                                      .cwiseMax(-gains_.integral_limit_rad_s2)
                                      .cwiseMin(gains_.integral_limit_rad_s2);
    for (int k = 0; k < 3; ++k) {
      const bool limited = (saturated_axes & (1u << static_cast<unsigned>(k))) != 0;
      if (!limited || std::abs(i_new(k)) < std::abs(integral_(k))) integral_(k) = i_new(k);
    }
    const Vector3<Scalar> alpha =
        gains_.kp.cwiseProduct(e) + integral_ - gains_.kd.cwiseProduct(d_filtered_);
    // Paper eq. (4): tau = J w' + w x J w.
    const Vector3<Scalar> Jw = J_ * omega_b;
    last_ = J_ * alpha + omega_b.cross(Jw);
  }

  RateGains<Scalar> gains_{};
  Matrix3<Scalar> J_ = Matrix3<Scalar>::Identity();
  Vector3<Scalar> integral_ = Vector3<Scalar>::Zero();
  Vector3<Scalar> d_filtered_ = Vector3<Scalar>::Zero();
  Vector3<Scalar> omega_prev_ = Vector3<Scalar>::Zero();
  bool has_prev_ = false;
  Scalar filter_dt_s_ = Scalar(0);
  Scalar filter_k_ = Scalar(0);
  Vector3<Scalar> last_ = Vector3<Scalar>::Zero();
};

}  // namespace pvcoat::control
