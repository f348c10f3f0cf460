// pvcoat/control/position_controller.hpp — the outer loop of the cascade:
// position PID with velocity and acceleration feed-forward -> desired thrust
// vector, collective thrust and desired attitude (thrust direction + yaw).
//
// Frames: world z up, gravity (0, 0, -9.81); body z up; q_wb body -> world
// (Eigen Hamilton). Paper Sec. III "Control": "position control generates
// attitude and thrust commands from waypoints".
//
// Law (paper eq. (3) solved for the thrust that produces a commanded
// acceleration; Mellinger & Kumar, "Minimum snap trajectory generation and
// control for quadrotors", ICRA 2011, eq. (5)-(6)):
//   a_cmd = a_ff + Kp (p_ref - p) + Kd (v_ref - v) + Ki int(p_ref - p) dt
//   f_w   = m (a_cmd + g e_z)                       desired thrust vector (N)
//   z_des = f_w / |f_w|,  q_des = q_z(yaw) (x) q_arc(e_z -> R_z(yaw)^T z_des)
// where m is the mass estimate (the mass policy's mass_kg(), paper eq. (7)).
//
// Limits, altitude first (the coating task lives 25 cm above a surface): the
// vertical component is clamped to [T_min, T_max]; the horizontal component is
// then scaled (direction kept) so that the tilt stays below max_tilt and
// |f_w| <= T_max. Anti-windup: the integrator is clamped per axis, and on a
// limited axis it may only shrink (conditional integration).
//
// Default gains (vehicle of the paper: 1.56 kg, motor lag 30 ms, PX4 fork):
//   z : Kp 4 s^-2, Kd 4 s^-1   -> s^2 + 4 s + 4: wn = 2 rad/s, zeta = 1.0
//       (critically damped: no overshoot towards a surface 25 cm below);
//       wn is 16x below the thrust path's bandwidth 1/tau_motor = 33 rad/s.
//       It equals PX4's default MPC_Z_P (1) x MPC_Z_VEL_P_ACC (4) that the
//       paper's PX4 fork starts from; the paper's E3 figure (150 g lost ->
//       32.7 cm) implies Kp = (0.15 g / 1.41) / 0.327 ~= 3 s^-2, the same order.
//   xy: Kp 2.25 s^-2, Kd 2.4 s^-1 -> wn = 1.5 rad/s, zeta = 0.8; horizontal
//       force goes through the attitude loop (crossover 6 rad/s), 4x separation.
//   Step responses (10-90 % rise, overshoot; tests/test_control.cpp, plant at
//   1 kHz): z 0.2 m 1.65 s, 0 %; x 0.5 m 1.35 s, 0.4 %, at 1.56 and 1.41 kg.
//   Ki: 0.4 (xy), 1.0 (z) s^-3: the integrator zero Ki/Kp sits at 0.18 and
//       0.25 rad/s, an order below wn (slow battery-voltage drift, paper Sec. III);
//       Routh: Kd Kp > Ki holds with a margin > 10; z poles -0.38, -1, -2.62 s^-1.
//   Integrator limit 1 (xy) / 1.5 (z) m/s^2: covers the 150 g payload (0.9 m/s^2)
//       and ~6 % ground-effect thrust (0.6 m/s^2).
//
// Accepted ranges (update(); outside: kOutOfRange, state and command unchanged):
//   |p_w|, |p_ref| <= 1e5 m per axis (100 km; float still resolves 8 mm there),
//   |v_w|, |v_ref| <= 1e3 m/s, |a_ff| <= 1e3 m/s^2, |yaw| <= 1e4 rad (unwrapped
//   headings), |yaw rate| <= 1e3 rad/s, mass in [1e-3, 1e3] kg (<= 0:
//   kInvalidParameter), dt > 0 (it only scales the integrator increment).
//   Gains kp <= 1e4 s^-2, kd <= 1e3 s^-1, ki <= 1e5 s^-3, integrator limit <= 1e3
//   m/s^2 (all >= 0), max_thrust_n <= 1e7 N (kInvalidParameter otherwise).
// Within them |f_w| stays below ~1e13 N and |f_w|^2 below 1e26, finite in float.
#pragma once

#include <cmath>
#include <cstdint>
#include <type_traits>

#include "pvcoat/core/finite.hpp"
#include "pvcoat/core/scalar.hpp"
#include "pvcoat/core/status.hpp"
#include "pvcoat/core/types.hpp"
#include "pvcoat/model/quadrotor_params.hpp"
#include "pvcoat/model/quadrotor_state.hpp"
#include "pvcoat/payload/mass_policy.hpp"

namespace pvcoat::control {

template <typename Scalar, typename CompensationPolicy, typename MassPolicy>
class Cascade;

/// Reference for the position loop (world frame). yaw_rad is the heading of
/// the yaw-then-tilt decomposition used by attitude_from_thrust_direction().
template <typename Scalar>
struct PositionSetpoint {
  Vector3<Scalar> p_w = Vector3<Scalar>::Zero();   // m
  Vector3<Scalar> v_w = Vector3<Scalar>::Zero();   // m/s, feed-forward
  Vector3<Scalar> a_w = Vector3<Scalar>::Zero();   // m/s^2, feed-forward
  Scalar yaw_rad = Scalar(0);
  Scalar yaw_rate_rad_s = Scalar(0);               // feed-forward about world z
};

template <typename Scalar>
struct PositionGains {
  Vector3<Scalar> kp = Vector3<Scalar>(Scalar(2.25), Scalar(2.25), Scalar(4.0));   // s^-2
  Vector3<Scalar> kd = Vector3<Scalar>(Scalar(2.4), Scalar(2.4), Scalar(4.0));     // s^-1
  Vector3<Scalar> ki = Vector3<Scalar>(Scalar(0.4), Scalar(0.4), Scalar(1.0));     // s^-3
  /// Bound of the integrator's acceleration contribution per axis (m/s^2).
  Vector3<Scalar> integral_limit_m_s2 = Vector3<Scalar>(Scalar(1.0), Scalar(1.0), Scalar(1.5));
  /// The paper's E1-E3 run with it off (paper Sec. V-B); normal flight uses it.
  bool integrator_enabled = true;

  Status validate() const {
    if (!all_finite(kp) || !all_finite(kd) || !all_finite(ki) || !all_finite(integral_limit_m_s2)) {
      return Status::kNonFinite;
    }
    if (!all_within(kp, Scalar(0), Scalar(1e4)) || !all_within(kd, Scalar(0), Scalar(1e3)) ||
        !all_within(ki, Scalar(0), Scalar(1e5)) ||
        !all_within(integral_limit_m_s2, Scalar(0), Scalar(1e3))) {
      return Status::kInvalidParameter;
    }
    return Status::kOk;
  }
};

template <typename Scalar>
struct PositionLimits {
  /// Largest angle between the thrust vector and world z (rad): 35 deg.
  Scalar max_tilt_rad = Scalar(0.6108652381980153);
  /// Collective thrust range (N). Defaults for the paper's vehicle: 10 % of
  /// hover below, and 85 % of the 4 x 7.085 N rotor maximum above, which keeps
  /// 15 % of every rotor's range for attitude torque.
  Scalar min_thrust_n = Scalar(1.5);
  Scalar max_thrust_n = Scalar(24.0);

  /// Limits for vehicle `p`: the same fractions as the defaults.
  static PositionLimits for_vehicle(const model::QuadrotorParams<Scalar>& p) {
    PositionLimits l;
    l.min_thrust_n = Scalar(0.1) * p.mass_kg * kGravity<Scalar>;
    l.max_thrust_n = Scalar(0.85) * Scalar(4) * p.max_rotor_thrust_n();
    return l;
  }
  Status validate() const {
    if (!is_finite(max_tilt_rad) || !is_finite(min_thrust_n) || !is_finite(max_thrust_n)) {
      return Status::kNonFinite;
    }
    if (!(max_tilt_rad > Scalar(0)) || !(max_tilt_rad < kPi<Scalar> / Scalar(2)) ||
        !(min_thrust_n > Scalar(0)) || !(max_thrust_n > min_thrust_n) ||
        !(max_thrust_n <= Scalar(1e7))) {
      return Status::kInvalidParameter;
    }
    return Status::kOk;
  }
};

/// Which limits shaped the last command (bit flags).
enum PositionSaturation : std::uint8_t {
  kPositionSaturationNone = 0,
  kPositionSaturationThrustLow = 1u << 0,
  kPositionSaturationThrustHigh = 1u << 1,
  kPositionSaturationHorizontal = 1u << 2,  // tilt or total-thrust limit cut f_xy
};

/// What the position loop asks of the attitude loop.
template <typename Scalar>
struct PositionCommand {
  Vector3<Scalar> thrust_w = Vector3<Scalar>::Zero();      // desired thrust vector (N)
  Scalar thrust_n = Scalar(0);                             // |thrust_w| (N)
  Quaternion<Scalar> q_des_wb = Quaternion<Scalar>::Identity();
  Scalar yaw_rate_rad_s = Scalar(0);                       // feed-forward, world z
  Vector3<Scalar> a_cmd_w = Vector3<Scalar>::Zero();       // commanded acceleration
  std::uint8_t saturation = kPositionSaturationNone;
};

/// Attitude whose body z is `z_w` (unit, z_w.z() > -1) and whose heading is
/// `yaw_rad`: q = q_z(yaw) (x) q_arc, with q_arc the shortest arc from e_z to
/// R_z(yaw)^T z_w (a rotation about a horizontal axis of the heading frame).
/// Non-singular for every thrust direction except straight down.
template <typename Scalar>
inline Quaternion<Scalar> attitude_from_thrust_direction_half(const Vector3<Scalar>& z_w,
                                                              Scalar cos_half_yaw,
                                                              Scalar sin_half_yaw) {
  const Scalar c = cos_half_yaw, s = sin_half_yaw;
  const Quaternion<Scalar> q_yaw(c, Scalar(0), Scalar(0), s);
  const Scalar cy = c * c - s * s, sy = Scalar(2) * s * c;  // double-angle
  // z_h = R_z(-yaw) z_w
  const Scalar hx = cy * z_w.x() + sy * z_w.y();
  const Scalar hy = -sy * z_w.x() + cy * z_w.y();
  const Scalar hz = z_w.z();
  // Shortest arc e_z -> h: (1 + e_z.h, e_z x h) normalised (half-way quaternion).
  Quaternion<Scalar> q_arc(Scalar(1) + hz, -hy, hx, Scalar(0));
  const Scalar n = q_arc.norm();
  if (n < Scalar(1e-6)) {
    q_arc = Quaternion<Scalar>(Scalar(0), Scalar(1), Scalar(0), Scalar(0));  // upside down: roll pi
  } else {
    q_arc.coeffs() /= n;
  }
  return q_yaw * q_arc;
}

/// Attitude whose body z is `z_w` (unit, z_w.z() > -1) and whose heading is
/// `yaw_rad`: q = q_z(yaw) (x) q_arc, with q_arc the shortest arc from e_z to
/// R_z(yaw)^T z_w (a rotation about a horizontal axis of the heading frame).
/// Non-singular for every thrust direction except straight down.
template <typename Scalar>
inline Quaternion<Scalar> attitude_from_thrust_direction(const Vector3<Scalar>& z_w,
                                                         Scalar yaw_rad) {
  return attitude_from_thrust_direction_half(z_w, std::cos(yaw_rad / Scalar(2)),
                                             std::sin(yaw_rad / Scalar(2)));
}

template <typename Scalar>
class PositionController {
 public:
  using State = model::QuadrotorState<Scalar>;

  /// Accepted input ranges (header comment).
  static constexpr Scalar kMaxPosition = Scalar(1e5);       // m
  static constexpr Scalar kMaxVelocity = Scalar(1e3);       // m/s
  static constexpr Scalar kMaxAcceleration = Scalar(1e3);   // m/s^2
  static constexpr Scalar kMaxYaw = Scalar(1e4);            // rad
  static constexpr Scalar kMaxYawRate = Scalar(1e3);        // rad/s
  static constexpr Scalar kMinMass = Scalar(1e-3);          // kg
  static constexpr Scalar kMaxMass = Scalar(1e3);           // kg

  PositionController() { reset(model::QuadrotorParams<Scalar>{}.mass_kg); }

  /// Adopts gains and limits (validated; unchanged on failure).
  Status configure(const PositionGains<Scalar>& g, const PositionLimits<Scalar>& l) {
    Status s = g.validate();
    if (s != Status::kOk) return s;
    s = l.validate();
    if (s != Status::kOk) return s;
    gains_ = g;
    limits_ = l;
    tan_max_tilt_ = std::tan(l.max_tilt_rad);
    return Status::kOk;
  }

  /// Clears the integrator and sets the held command to level hover with
  /// mass `hover_mass_kg` (the command returned until a valid update).
  void reset(Scalar hover_mass_kg) {
    integral_.setZero();
    last_ = PositionCommand<Scalar>{};
    const Scalar m = (is_finite(hover_mass_kg) && hover_mass_kg > Scalar(0))
                         ? hover_mass_kg : model::QuadrotorParams<Scalar>{}.mass_kg;
    last_.thrust_w = Vector3<Scalar>(Scalar(0), Scalar(0), m * kGravity<Scalar>);
    last_.thrust_n = last_.thrust_w.z();
  }

  void set_integrator_enabled(bool on) { gains_.integrator_enabled = on; }
  bool integrator_enabled() const { return gains_.integrator_enabled; }

  /// One update with mass `mass_kg` over `dt_s`. On bad input (non-finite
  /// state/setpoint/mass, mass <= 0, dt <= 0, outside the header comment's
  /// ranges) returns the Status, leaves the
  /// integrator unchanged and writes the last valid command (initially level
  /// hover) to `out`.
  Status update(const State& x, const PositionSetpoint<Scalar>& sp, Scalar mass_kg, Scalar dt_s,
                PositionCommand<Scalar>& out) {
    const Status st = check(x, sp, mass_kg, dt_s);
    if (st != Status::kOk) {
      out = last_;
      return st;
    }
    update_checked(x, sp, mass_kg, dt_s);
    out = last_;
    return Status::kOk;
  }

  /// The same with the mass read from a MassPolicy (payload/mass_policy.hpp).
  template <typename MassPolicy,
            typename = std::enable_if_t<!std::is_arithmetic<MassPolicy>::value>>
  Status update(const State& x, const PositionSetpoint<Scalar>& sp, const MassPolicy& mass,
                Scalar dt_s, PositionCommand<Scalar>& out) {
    static_assert(payload::is_mass_policy_v<MassPolicy, Scalar>,
                  "MassPolicy must provide Scalar mass_kg() const");
    return update(x, sp, mass.mass_kg(), dt_s, out);
  }

  /// Collective thrust for the current attitude: the desired thrust vector
  /// projected on body z (Mellinger & Kumar 2011, eq. (6): u1 = f_des . z_B),
  /// clamped to the thrust limits. Lets an attitude-rate stage refresh T
  /// between position updates.
  Scalar collective_thrust_n(const Vector3<Scalar>& thrust_w, const Quaternion<Scalar>& q_wb) const {
    const Vector3<Scalar> z_b_w = q_wb * Vector3<Scalar>::UnitZ();
    return clamp(thrust_w.dot(z_b_w), limits_.min_thrust_n, limits_.max_thrust_n);
  }

  const Vector3<Scalar>& integral_m_s2() const { return integral_; }
  const PositionCommand<Scalar>& last_command() const { return last_; }
  const PositionGains<Scalar>& gains() const { return gains_; }
  const PositionLimits<Scalar>& limits() const { return limits_; }

 private:
  template <typename, typename, typename>
  friend class Cascade;

  /// Every member update_checked() writes: the cascade saves only this before
  /// a step, to put it back when an intermediate turns out non-finite.
  struct Memory {
    Vector3<Scalar> integral;
    PositionCommand<Scalar> last;
    Scalar cached_yaw_rad, cos_half_yaw, sin_half_yaw;
  };
  Memory memory() const {
    return Memory{integral_, last_, cached_yaw_rad_, cos_half_yaw_, sin_half_yaw_};
  }
  void restore_memory(const Memory& m) {
    integral_ = m.integral;
    last_ = m.last;
    cached_yaw_rad_ = m.cached_yaw_rad;
    cos_half_yaw_ = m.cos_half_yaw;
    sin_half_yaw_ = m.sin_half_yaw;
  }

  /// update() after its checks passed (the cascade checks once for all stages).
  void update_checked(const State& x, const PositionSetpoint<Scalar>& sp, Scalar mass_kg,
                      Scalar dt_s) {
    const Vector3<Scalar> e_p = sp.p_w - x.p_w;
    const Vector3<Scalar> e_v = sp.v_w - x.v_w;
    Vector3<Scalar> i_new = integral_;
    if (gains_.integrator_enabled) {
      i_new = (integral_ + gains_.ki.cwiseProduct(e_p) * dt_s)
                  .cwiseMax(-gains_.integral_limit_m_s2)
                  .cwiseMin(gains_.integral_limit_m_s2);
    }
    PositionCommand<Scalar> cmd;
    cmd.a_cmd_w = sp.a_w + gains_.kp.cwiseProduct(e_p) + gains_.kd.cwiseProduct(e_v);
    if (gains_.integrator_enabled) cmd.a_cmd_w += i_new;

    // Desired thrust vector, paper eq. (3): m s'' = -m g e_z + f.
    Vector3<Scalar> f = mass_kg * (cmd.a_cmd_w + Vector3<Scalar>(Scalar(0), Scalar(0), kGravity<Scalar>));
    std::uint8_t sat = kPositionSaturationNone;
    if (f.z() < limits_.min_thrust_n) {
      f.z() = limits_.min_thrust_n;
      sat |= kPositionSaturationThrustLow;
    } else if (f.z() > limits_.max_thrust_n) {
      f.z() = limits_.max_thrust_n;
      sat |= kPositionSaturationThrustHigh;
    }
    // Horizontal budget: tilt cone and the total-thrust sphere.
    const Scalar xy2 = f.x() * f.x() + f.y() * f.y();
    const Scalar xy_tilt = f.z() * tan_max_tilt_;
    const Scalar xy_thrust2 = limits_.max_thrust_n * limits_.max_thrust_n - f.z() * f.z();
    const Scalar xy_max2 = min_of(xy_tilt * xy_tilt, max_of(xy_thrust2, Scalar(0)));
    if (xy2 > xy_max2) {
      const Scalar k = std::sqrt(xy_max2 / xy2);
      f.x() *= k;
      f.y() *= k;
      sat |= kPositionSaturationHorizontal;
    }
    cmd.thrust_w = f;
    cmd.thrust_n = f.norm();
    if (!exactly_equal(sp.yaw_rad, cached_yaw_rad_)) {  // trig only when the heading changes
      cached_yaw_rad_ = sp.yaw_rad;
      cos_half_yaw_ = std::cos(sp.yaw_rad / Scalar(2));
      sin_half_yaw_ = std::sin(sp.yaw_rad / Scalar(2));
    }
    cmd.q_des_wb = attitude_from_thrust_direction_half(Vector3<Scalar>(f / cmd.thrust_n),
                                                       cos_half_yaw_, sin_half_yaw_);
    cmd.yaw_rate_rad_s = sp.yaw_rate_rad_s;
    cmd.saturation = sat;

    // Conditional integration: on a limited axis the integrator may only shrink.
    if (gains_.integrator_enabled) {
      const bool lim[3] = {(sat & kPositionSaturationHorizontal) != 0,
                           (sat & kPositionSaturationHorizontal) != 0,
                           (sat & (kPositionSaturationThrustLow | kPositionSaturationThrustHigh)) != 0};
      for (int k = 0; k < 3; ++k) {
        if (!lim[k] || std::abs(i_new(k)) < std::abs(integral_(k))) integral_(k) = i_new(k);
      }
    }
    last_ = cmd;
  }

  static Status check(const State& x, const PositionSetpoint<Scalar>& sp, Scalar mass_kg,
                      Scalar dt_s) {
    if (!is_finite(dt_s) || !(dt_s > Scalar(0))) return Status::kNonPositiveStep;
    if (!all_finite(x.p_w) || !all_finite(x.v_w) || !all_finite(sp.p_w) || !all_finite(sp.v_w) ||
        !all_finite(sp.a_w) || !is_finite(sp.yaw_rad) || !is_finite(sp.yaw_rate_rad_s) ||
        !is_finite(mass_kg)) {
      return Status::kNonFinite;
    }
    if (!(mass_kg > Scalar(0))) return Status::kInvalidParameter;
    if (!all_within(x.p_w, kMaxPosition) || !all_within(sp.p_w, kMaxPosition) ||
        !all_within(x.v_w, kMaxVelocity) || !all_within(sp.v_w, kMaxVelocity) ||
        !all_within(sp.a_w, kMaxAcceleration) || !within(sp.yaw_rad, kMaxYaw) ||
        !within(sp.yaw_rate_rad_s, kMaxYawRate) || !within(mass_kg, kMinMass, kMaxMass)) {
      return Status::kOutOfRange;
    }
    return Status::kOk;
  }

  PositionGains<Scalar> gains_{};
  PositionLimits<Scalar> limits_{};
  Scalar tan_max_tilt_ = std::tan(PositionLimits<Scalar>{}.max_tilt_rad);
  Vector3<Scalar> integral_ = Vector3<Scalar>::Zero();
  PositionCommand<Scalar> last_{};
  Scalar cached_yaw_rad_ = Scalar(0);
  Scalar cos_half_yaw_ = Scalar(1);
  Scalar sin_half_yaw_ = Scalar(0);
};

}  // namespace pvcoat::control
