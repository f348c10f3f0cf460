// pvcoat/control/attitude_controller.hpp — quaternion attitude loop,
// tilt-prioritised: desired attitude -> desired body rates.
//
// Frames: q_wb body -> world (Eigen Hamilton); rates in the body frame.
// Error quaternion in the current body frame, q_e = q_wb^-1 (x) q_des_wb
// (Brescianini & D'Andrea, "Tilt-Prioritized Quadrocopter Attitude Control",
// IEEE TCST 2020, Sec. III), split into a tilt part followed by a yaw part,
//   q_e = q_red (x) q_yaw,   q_yaw = (w, 0, 0, z) / sqrt(w^2 + z^2),
//   q_red = (w^2 + z^2, w x - y z, w y + x z, 0) / sqrt(w^2 + z^2),
// (ibid.; the unique split with q_red about an axis normal to body z, i.e. the
// shortest arc that brings body z onto the desired thrust direction). The rate
// law is the proportional quaternion law of Brescianini, Hehn & D'Andrea,
// "Nonlinear Quadrocopter Attitude Control", ETH tech. report 2013,
// omega = (2 / tau) sgn(q_w) q_vec, applied to each part with its own gain:
//   omega_xy = 2 k_rp  q_red.xy      (q_red.w >= 0: the tilt always takes the short way)
//   omega_z  = 2 k_yaw sgn(q_yaw.w) q_yaw.z   (sgn picks the short way across yaw +-pi)
// Both are 2 sin(angle/2) x gain: finite and of the right sign up to 180 deg.
// At exactly 180 deg tilt (w = z = 0) the yaw part is undefined; the error is
// then taken as pure tilt. Roll/pitch rates are limited as a vector (the tilt
// axis is kept), yaw separately.
//
// Default gains (paper's vehicle): k_rp = 6 s^-1 puts the attitude crossover at
// 6 rad/s, a factor ~5 below the rate loop's natural frequency (29 rad/s, see
// rate_controller.hpp); the rate loop's phase there is -17 deg, so the loop has
// ~73 deg phase margin (PX4's default MC_ROLL_P is 6.5). With the rate loop
// the closed attitude loop 0.03 s^3 + 1.25 s^2 + 25 s + 150 has its dominant
// pole at -9.5 s^-1: a 10 deg roll step rises (10-90 %) in ~0.21 s without
// overshoot (tests/test_control.cpp). k_yaw = 3 s^-1: yaw has
// ~10x less torque authority (k_m/k_f = 12.7 mm vs 120 mm moment arm) and does
// not matter for the coating height (30 deg yaw step: ~0.49 s rise).
//
// Accepted ranges: gains k_rp, k_yaw in [0, 1e3] s^-1, rate limits in (0, 1e3]
// rad/s (kInvalidParameter otherwise); feed-forward |omega_ff_b| <= 1e3 rad/s per
// axis (kOutOfRange). Within them the law is finite for every unit quaternion.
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
struct AttitudeGains {
  Scalar k_roll_pitch = Scalar(6.0);       // s^-1
  Scalar k_yaw = Scalar(3.0);              // s^-1
  Scalar max_roll_pitch_rate_rad_s = Scalar(3.0);
  Scalar max_yaw_rate_rad_s = Scalar(1.5);

  Status validate() const {
    if (!is_finite(k_roll_pitch) || !is_finite(k_yaw) || !is_finite(max_roll_pitch_rate_rad_s) ||
        !is_finite(max_yaw_rate_rad_s)) {
      return Status::kNonFinite;
    }
    if (!within(k_roll_pitch, Scalar(0), Scalar(1e3)) || !within(k_yaw, Scalar(0), Scalar(1e3)) ||
        !(max_roll_pitch_rate_rad_s > Scalar(0)) || !(max_roll_pitch_rate_rad_s <= Scalar(1e3)) ||
        !(max_yaw_rate_rad_s > Scalar(0)) || !(max_yaw_rate_rad_s <= Scalar(1e3))) {
      return Status::kInvalidParameter;
    }
    return Status::kOk;
  }
};

/// The tilt/yaw split of an error quaternion (see the header comment).
template <typename Scalar>
struct TiltYawSplit {
  Quaternion<Scalar> q_red = Quaternion<Scalar>::Identity();  // tilt, axis normal to body z
  Quaternion<Scalar> q_yaw = Quaternion<Scalar>::Identity();  // about body z
};

/// q_e = q_red (x) q_yaw (Brescianini & D'Andrea 2020, Sec. III). `q_e` must be unit.
template <typename Scalar>
inline TiltYawSplit<Scalar> split_tilt_yaw(const Quaternion<Scalar>& q_e) {
  TiltYawSplit<Scalar> out;
  const Scalar w = q_e.w(), x = q_e.x(), y = q_e.y(), z = q_e.z();
  const Scalar a2 = w * w + z * z;
  // a2 = cos^2(tilt/2); below 1e-12 (tilt within ~2e-6 rad of pi) the yaw part
  // is numerically undefined and the whole error is taken as tilt.
  if (a2 < Scalar(1e-12)) {
    const Scalar n = std::sqrt(x * x + y * y);
    out.q_red = Quaternion<Scalar>(Scalar(0), x / n, y / n, Scalar(0));
    return out;
  }
  const Scalar a = std::sqrt(a2);
  out.q_red = Quaternion<Scalar>(a, (w * x - y * z) / a, (w * y + x * z) / a, Scalar(0));
  out.q_yaw = Quaternion<Scalar>(w / a, Scalar(0), Scalar(0), z / a);
  return out;
}

template <typename Scalar>
class AttitudeController {
 public:
  /// Largest accepted feed-forward rate per axis (rad/s).
  static constexpr Scalar kMaxRate = Scalar(1e3);

  AttitudeController() = default;

  Status configure(const AttitudeGains<Scalar>& g) {
    const Status s = g.validate();
    if (s != Status::kOk) return s;
    gains_ = g;
    return Status::kOk;
  }
  /// The held command (returned on bad input until a valid update) becomes zero rates.
  void reset() { last_.setZero(); }

  /// Desired body rates for attitude `q_wb` and desired attitude `q_des_wb`,
  /// plus a feed-forward body rate `omega_ff_b`. Quaternions need not be exactly
  /// unit (they are normalised) but their norm must lie in [0.5, 2]. On bad input
  /// returns the Status and writes the last valid command to `omega_des_b`.
  Status update(const Quaternion<Scalar>& q_wb, const Quaternion<Scalar>& q_des_wb,
                const Vector3<Scalar>& omega_ff_b, Vector3<Scalar>& omega_des_b) {
    if (!all_finite(q_wb) || !all_finite(q_des_wb) || !all_finite(omega_ff_b)) {
      omega_des_b = last_;
      return Status::kNonFinite;
    }
    if (!all_within(omega_ff_b, kMaxRate)) {
      omega_des_b = last_;
      return Status::kOutOfRange;
    }
    const Scalar n2 = q_wb.squaredNorm(), nd2 = q_des_wb.squaredNorm();
    if (!(n2 >= Scalar(0.25) && n2 <= Scalar(4)) || !(nd2 >= Scalar(0.25) && nd2 <= Scalar(4))) {
      omega_des_b = last_;
      return Status::kInvalidParameter;
    }
    Quaternion<Scalar> q_e = q_wb.conjugate() * q_des_wb;
    q_e.coeffs() /= std::sqrt(n2 * nd2);
    update_checked(q_e, omega_ff_b);
    omega_des_b = last_;
    return Status::kOk;
  }

  const AttitudeGains<Scalar>& gains() const { return gains_; }
  const Vector3<Scalar>& last_command() const { return last_; }

 private:
  template <typename, typename, typename>
  friend class Cascade;

  /// Every member update_checked() writes (see PositionController::Memory).
  struct Memory {
    Vector3<Scalar> last;
  };
  Memory memory() const { return Memory{last_}; }
  void restore_memory(const Memory& m) { last_ = m.last; }

  /// The law for a unit error quaternion q_e = q_wb^-1 q_des_wb (inputs checked).
  void update_checked(const Quaternion<Scalar>& q_e, const Vector3<Scalar>& omega_ff_b) {
    const TiltYawSplit<Scalar> e = split_tilt_yaw(q_e);

    Vector3<Scalar> w;
    w.x() = Scalar(2) * gains_.k_roll_pitch * e.q_red.x();
    w.y() = Scalar(2) * gains_.k_roll_pitch * e.q_red.y();
    const Scalar sgn = e.q_yaw.w() < Scalar(0) ? Scalar(-1) : Scalar(1);
    w.z() = Scalar(2) * gains_.k_yaw * sgn * e.q_yaw.z();
    w += omega_ff_b;

    const Scalar rp = std::sqrt(w.x() * w.x() + w.y() * w.y());
    if (rp > gains_.max_roll_pitch_rate_rad_s) {
      const Scalar k = gains_.max_roll_pitch_rate_rad_s / rp;
      w.x() *= k;
      w.y() *= k;
    }
    w.z() = clamp(w.z(), -gains_.max_yaw_rate_rad_s, gains_.max_yaw_rate_rad_s);
    last_ = w;
  }

  AttitudeGains<Scalar> gains_{};
  Vector3<Scalar> last_ = Vector3<Scalar>::Zero();
};

}  // namespace pvcoat::control
