// pvcoat/planning/trapezoidal_profile.hpp — rest-to-rest motion along one
// straight leg with a speed and an acceleration bound: accelerate at a_max,
// cruise at v_max, decelerate at a_max (or a triangle when the leg is too
// short to reach v_max). The time-optimal profile under |s'| <= v_max,
// |s''| <= a_max with s'(0) = s'(T) = 0 (e.g. Biagiotti & Melchiorri,
// "Trajectory Planning for Automatic Machines and Robots", Springer 2008,
// Sec. 3.2, eqs. (3.8)-(3.9)).
//
// Accepted ranges: length [0, 1e6] m (kOutOfRange above), v_max and a_max in
// [1e-6, 1e3] m/s and m/s^2 (kInvalidParameter outside). Then v_max^2 and
// a_max L stay below 1e12 and the duration below 2e12 s: finite in float, and
// the trapezoid/triangle choice never compares inf with inf.
#pragma once

#include <cmath>

#include "pvcoat/core/finite.hpp"
#include "pvcoat/core/status.hpp"

namespace pvcoat::planning {

template <typename Scalar>
struct TrapezoidalProfile {
  Scalar length_m = Scalar(0);
  Scalar a_m_s2 = Scalar(1);
  Scalar v_peak_m_s = Scalar(0);   // cruise speed actually reached
  Scalar t_acc_s = Scalar(0);      // duration of each ramp
  Scalar t_cruise_s = Scalar(0);
  Scalar duration_s = Scalar(0);

  /// kNonFinite; kInvalidParameter for length < 0 or v_max, a_max outside
  /// [1e-6, 1e3]; kOutOfRange for length > 1e6 m. Unchanged on failure.
  Status plan(Scalar length, Scalar v_max, Scalar a_max) {
    if (!is_finite(length) || !is_finite(v_max) || !is_finite(a_max)) return Status::kNonFinite;
    if (length < Scalar(0) || !within(v_max, Scalar(1e-6), Scalar(1e3)) ||
        !within(a_max, Scalar(1e-6), Scalar(1e3))) {
      return Status::kInvalidParameter;
    }
    if (length > Scalar(1e6)) return Status::kOutOfRange;
    TrapezoidalProfile p;
    p.length_m = length;
    p.a_m_s2 = a_max;
    if (v_max * v_max <= a_max * length) {  // ramps (each v^2 / 2a) fit: trapezoid
      p.v_peak_m_s = v_max;
      p.t_acc_s = v_max / a_max;
      p.t_cruise_s = (length - v_max * v_max / a_max) / v_max;
    } else {  // triangle: v_peak = sqrt(a L)
      p.v_peak_m_s = std::sqrt(a_max * length);
      p.t_acc_s = p.v_peak_m_s / a_max;
      p.t_cruise_s = Scalar(0);
    }
    p.duration_s = Scalar(2) * p.t_acc_s + p.t_cruise_s;
    *this = p;
    return Status::kOk;
  }

  /// Arc length, speed and acceleration at t (clamped to [0, duration]).
  void sample(Scalar t, Scalar& s, Scalar& sd, Scalar& sdd) const {
    const Scalar d_acc = Scalar(0.5) * a_m_s2 * t_acc_s * t_acc_s;
    if (!(t > Scalar(0))) {
      s = Scalar(0), sd = Scalar(0), sdd = Scalar(0);
    } else if (!(t < duration_s)) {
      // At rest at the end first: when the ramps are below the rounding of a
      // long duration, T = t_acc + t_cruise and the cruise branch took t = T.
      s = length_m, sd = Scalar(0), sdd = Scalar(0);
    } else if (t < t_acc_s) {
      s = Scalar(0.5) * a_m_s2 * t * t, sd = a_m_s2 * t, sdd = a_m_s2;
    } else if (t <= t_acc_s + t_cruise_s) {
      s = d_acc + v_peak_m_s * (t - t_acc_s), sd = v_peak_m_s, sdd = Scalar(0);
    } else {
      const Scalar tau = duration_s - t;
      s = length_m - Scalar(0.5) * a_m_s2 * tau * tau, sd = a_m_s2 * tau, sdd = -a_m_s2;
    }
  }

  /// The time at which arc length s (clamped to [0, length]) is reached.
  Scalar time_at(Scalar s) const {
    const Scalar d_acc = Scalar(0.5) * a_m_s2 * t_acc_s * t_acc_s;
    if (!(s > Scalar(0))) return Scalar(0);
    if (s >= length_m) return duration_s;
    if (s < d_acc) return std::sqrt(Scalar(2) * s / a_m_s2);
    if (s <= length_m - d_acc) return t_acc_s + (s - d_acc) / v_peak_m_s;
    return duration_s - std::sqrt(Scalar(2) * (length_m - s) / a_m_s2);
  }
};

}  // namespace pvcoat::planning
