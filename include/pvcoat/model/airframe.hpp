// pvcoat/model/airframe.hpp — where the four rotors are and which way they
// turn: the one statement of the airframe that the mixer (allocation/), the
// dynamics (model/), the rotor layout of the ground-effect models (aero/, sim/)
// all derive from (through QuadrotorParams).
//
// Frames: body x forward, y left, z up (FLU). A rotor turning CLOCKWISE seen
// from above (its angular velocity along -z_b) drags the body the other way:
// its reaction torque on the body is +k_m w^2 about z_b; counter-clockwise
// gives -k_m w^2 (paper eq. (2), third row: rotors 0 and 2 give +z).
// Rotor i's thrust k_f w_i^2 acts along +z_b at p_i, so its torque is
// p_i x (0, 0, F_i) = (y_i F_i, -x_i F_i, 0) plus the reaction torque.
//
// Default: the paper's layout exactly (Fig. 3, eq. (2)) — rotors 0 front-right,
// 1 back-right, 2 back-left, 3 front-left at (+-l/sqrt2, +-l/sqrt2, 0) from
// QuadrotorParams::arm_length_m, spins CW, CCW, CW, CCW. Positions given
// explicitly (explicit_positions) replace the arm; arm_length_m is then unused.
//
// px4_quad_x(): PX4's generic quadcopter X (PX4-Autopilot
// src/lib/mixer/MultirotorMixer/geometries/quad_x.toml; positions there are
// body FRD and directions seen from above): motor 1 front-right CCW, motor 2
// rear-left CCW, motor 3 front-left CW, motor 4 rear-right CW, on unit-length
// 45-degree arms. Here in FLU and scaled to the arm: pvcoat rotor i = PX4
// motor i + 1, so the cascade's omega_rad_s(i) goes to PX4's output Motor(i+1).
//
// What the mixer needs (QuadrotorParams::validate checks it, kInvalidParameter
// otherwise): two rotors of each spin, and the geometry balanced so that the
// four wrench directions decouple:
//   sum p_i = 0, sum s_i p_i = 0 (x, y), sum x_i y_i = 0,
// (s_i = +1 CW, -1 CCW), within 1e-6 of the largest |p|^2. Then the rows of the
// allocation matrix (model/rotor_wrench.hpp) are orthogonal, a common force on
// all four rotors changes only thrust and the pattern s_i changes only yaw —
// the two facts the mixer's exact saturation priority rests on
// (allocation/mixer.hpp). X, H, + and PX4's X frames all satisfy it; a frame
// with the centre of mass off the rotors' centroid does not (it would need a
// general pseudo-inverse allocation, as PX4's control allocator has).
#pragma once

#include <array>
#include <cmath>
#include <cstdint>

#include "pvcoat/core/finite.hpp"
#include "pvcoat/core/status.hpp"
#include "pvcoat/core/types.hpp"

namespace pvcoat::model {

/// Seen from above (looking down -z_b).
enum class RotorSpin : std::int8_t { kClockwise = 1, kCounterClockwise = -1 };

template <typename Scalar>
struct Airframe {
  /// false: the paper's X from QuadrotorParams::arm_length_m (header comment).
  bool explicit_positions = false;
  /// Rotor hub positions, body FLU (m), used when explicit_positions.
  std::array<Vector3<Scalar>, 4> position_b{Vector3<Scalar>::Zero(), Vector3<Scalar>::Zero(),
                                            Vector3<Scalar>::Zero(), Vector3<Scalar>::Zero()};
  std::array<RotorSpin, 4> spin{RotorSpin::kClockwise, RotorSpin::kCounterClockwise,
                                RotorSpin::kClockwise, RotorSpin::kCounterClockwise};

  /// +1 for a rotor whose reaction torque is +z_b (clockwise), -1 otherwise.
  Scalar yaw_sign(int i) const {
    return spin[static_cast<std::size_t>(i)] == RotorSpin::kClockwise ? Scalar(1) : Scalar(-1);
  }

  /// The balance conditions of the header comment for positions p (m).
  Status validate_layout(const std::array<Vector3<Scalar>, 4>& p) const {
    int cw = 0;
    for (int i = 0; i < 4; ++i) {
      const RotorSpin s = spin[static_cast<std::size_t>(i)];
      if (s != RotorSpin::kClockwise && s != RotorSpin::kCounterClockwise) {
        return Status::kInvalidParameter;
      }
      if (s == RotorSpin::kClockwise) ++cw;
      if (!all_finite(p[static_cast<std::size_t>(i)])) return Status::kNonFinite;
    }
    if (cw != 2) return Status::kInvalidParameter;
    Scalar r2_max = Scalar(0);
    Vector3<Scalar> sum = Vector3<Scalar>::Zero(), sum_s = Vector3<Scalar>::Zero();
    Scalar xy = Scalar(0), xx = Scalar(0), yy = Scalar(0);
    for (int i = 0; i < 4; ++i) {
      const Vector3<Scalar>& r = p[static_cast<std::size_t>(i)];
      const Scalar r_xy = std::sqrt(r.x() * r.x() + r.y() * r.y());
      // Same range as arm_length_m (quadrotor_params.hpp); z only within it.
      if (!(r_xy >= Scalar(1e-3)) || !(r_xy <= Scalar(10)) || !(std::abs(r.z()) <= Scalar(10))) {
        return Status::kInvalidParameter;
      }
      r2_max = std::fmax(r2_max, r_xy * r_xy);
      sum += r;
      sum_s += yaw_sign(i) * r;
      xy += r.x() * r.y();
      xx += r.x() * r.x();
      yy += r.y() * r.y();
    }
    const Scalar r_max = std::sqrt(r2_max), tol = Scalar(1e-6);
    if (!(std::abs(sum.x()) <= tol * r_max) || !(std::abs(sum.y()) <= tol * r_max) ||
        !(std::abs(sum_s.x()) <= tol * r_max) || !(std::abs(sum_s.y()) <= tol * r_max) ||
        !(std::abs(xy) <= tol * r2_max) || !(xx >= Scalar(1e-3) * r2_max) ||
        !(yy >= Scalar(1e-3) * r2_max)) {
      return Status::kInvalidParameter;
    }
    return Status::kOk;
  }
};

/// The paper's X with explicit positions (the same layout as the default).
template <typename Scalar>
inline Airframe<Scalar> paper_x_airframe(Scalar arm_length_m) {
  const Scalar a = arm_length_m / std::sqrt(Scalar(2));
  Airframe<Scalar> f;
  f.explicit_positions = true;
  f.position_b = {Vector3<Scalar>(a, -a, Scalar(0)), Vector3<Scalar>(-a, -a, Scalar(0)),
                  Vector3<Scalar>(-a, a, Scalar(0)), Vector3<Scalar>(a, a, Scalar(0))};
  return f;
}

/// PX4's quadcopter X (header comment) on arms of `arm_length_m`, PX4 motor order.
template <typename Scalar>
inline Airframe<Scalar> px4_quad_x(Scalar arm_length_m) {
  const Scalar a = arm_length_m / std::sqrt(Scalar(2));
  Airframe<Scalar> f;
  f.explicit_positions = true;
  // FRD (x, y) of quad_x.toml -> FLU (x, -y).
  f.position_b = {Vector3<Scalar>(a, -a, Scalar(0)),    // motor 1 front-right
                  Vector3<Scalar>(-a, a, Scalar(0)),    // motor 2 rear-left
                  Vector3<Scalar>(a, a, Scalar(0)),     // motor 3 front-left
                  Vector3<Scalar>(-a, -a, Scalar(0))};  // motor 4 rear-right
  f.spin = {RotorSpin::kCounterClockwise, RotorSpin::kCounterClockwise, RotorSpin::kClockwise,
            RotorSpin::kClockwise};
  return f;
}

}  // namespace pvcoat::model
