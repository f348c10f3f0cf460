// pvcoat/core/scalar.hpp — per-scalar constants and tolerances.
//
// Components are templates on Scalar (float or double). Every tolerance that
// depends on the precision lives here, so that a float build does not inherit
// a threshold that only double can meet.
#pragma once

#include <cmath>
#include <limits>
#include <type_traits>

namespace pvcoat {

template <typename Scalar>
struct ScalarTraits {
  static_assert(std::is_floating_point<Scalar>::value,
                "pvcoat components are templates on float or double");
  /// Machine epsilon.
  static constexpr Scalar kEpsilon = std::numeric_limits<Scalar>::epsilon();
  /// Below this rotation angle (rad) SO(3) maps switch to their Taylor series;
  /// chosen so the truncated series is exact to machine precision
  /// (theta^4/120 < eps for the next term of sin(theta)/theta).
  static constexpr Scalar kSmallAngle =
      std::is_same<Scalar, float>::value ? Scalar(1e-2) : Scalar(1e-4);
  /// Relative tolerance for "is this a unit quaternion / rotation" checks.
  static constexpr Scalar kNormTolerance =
      std::is_same<Scalar, float>::value ? Scalar(1e-4) : Scalar(1e-10);
  /// Largest | |v| - 1 | accepted for a unit quaternion or direction that
  /// comes in from a caller (an estimate, a parameter): wide enough for one
  /// renormalised in float or after a few float operations, narrow enough that
  /// accepting it and normalising changes a rotation by under 1e-3 relative.
  /// The cascade normalises any quaternion with norm in [0.5, 2] instead
  /// (control/cascade.hpp: a controller must not refuse an estimate).
  static constexpr Scalar kUnitNormBand = Scalar(1e-3);
};

/// Standard gravity used throughout (paper eq. (3): g = 9.81 m/s^2).
template <typename Scalar>
constexpr Scalar kGravity = Scalar(9.81);

template <typename Scalar>
constexpr Scalar kPi = Scalar(3.14159265358979323846264338327950288);

/// Clamp without <algorithm> in hot paths; NaN in `x` propagates (callers check finiteness).
template <typename Scalar>
constexpr Scalar clamp(Scalar x, Scalar lo, Scalar hi) {
  return x < lo ? lo : (x > hi ? hi : x);
}

/// min / max of finite values (callers check finiteness): std::fmin / fmax
/// are calls into libm for their NaN rule, which a checked loop-rate path
/// never needs (about 13 instructions a call, inlined here to 1-2).
template <typename Scalar>
constexpr Scalar min_of(Scalar a, Scalar b) {
  return b < a ? b : a;
}
template <typename Scalar>
constexpr Scalar max_of(Scalar a, Scalar b) {
  return b > a ? b : a;
}

template <typename Scalar>
constexpr Scalar square(Scalar x) {
  return x * x;
}

// Exact floating-point equality where exactness is meant (a value that is
// exactly zero by construction, an input the caller passed through, ties in
// a sort). Flight stacks build with -Wfloat-equal (PX4 does); the comparison
// is made here once, with that warning off, so every other line stays
// clean under it and an accidental == on floats still warns.
#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wfloat-equal"
#endif
template <typename Scalar>
constexpr bool exactly_equal(Scalar a, Scalar b) {
  return a == b;
}
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif

}  // namespace pvcoat
