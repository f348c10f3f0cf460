// pvcoat/aero/ground_effect.hpp — the Cheeseman–Bennett ground-effect model
// the paper uses, paper eq. (5):
//   T_in / T_out = 1 - rho (r / (4 h))^2
// (Cheeseman & Bennett, "The effect of the ground on a helicopter rotor in
// forward flight", ARC R&M 3021, 1955, with rho = 1; the quadcopter form with a
// fitted rho is the paper's reference "7260521autolanding"; the paper fits
// rho = 5.71 for its vehicle).
// T_in: commanded thrust, T_out: thrust produced in ground effect, r: rotor
// radius, h: vertical height of the rotor above the surface.
//
// Accepted ranges (kInvalidParameter / kOutOfRange outside): rho in [0, 100]
// (Cheeseman & Bennett: 1, the paper's fit: 5.71), r in [1e-3, 10] m, and for
// the checked eq. (5) h >= 1e-3 m as well as above the singular height. Then
// (r / 4h)^2 <= 6.25e6 and rho (r / 4h)^2 is finite: rho = 0 with r = 1e308,
// or h = 1e-300 m, gave 0 * inf = NaN.
#pragma once

#include <cmath>

#include "pvcoat/core/finite.hpp"
#include "pvcoat/core/scalar.hpp"
#include "pvcoat/core/status.hpp"

namespace pvcoat::aero {

template <typename Scalar>
struct GroundEffectParams {
  /// Fitted coefficient (paper Sec. IV-A: rho = 5.71 by least squares).
  Scalar rho = Scalar(5.71);
  /// Propeller radius r (paper Sec. IV-A: 10 cm).
  Scalar rotor_radius_m = Scalar(0.10);

  Status validate() const {
    if (!is_finite(rho) || !is_finite(rotor_radius_m)) return Status::kNonFinite;
    if (!(rho >= Scalar(0)) || !(rotor_radius_m > Scalar(0))) return Status::kInvalidParameter;
    if (!(rho <= kMaxRho) || !within(rotor_radius_m, kMinRadius, kMaxRadius)) {
      return Status::kInvalidParameter;
    }
    return Status::kOk;
  }
  /// Accepted ranges (header comment).
  static constexpr Scalar kMaxRho = Scalar(100);
  static constexpr Scalar kMinRadius = Scalar(1e-3);  // m
  static constexpr Scalar kMaxRadius = Scalar(10);    // m
  static constexpr Scalar kMinHeight = Scalar(1e-3);  // m
  /// Height below which eq. (5) reaches 0 (the model's singularity): r sqrt(rho) / 4.
  Scalar singular_height_m() const { return rotor_radius_m * std::sqrt(rho) / Scalar(4); }
  /// The model's regressor x(h) = (r / 4h)^2, so that eq. (5) reads 1 - rho x.
  Scalar regressor(Scalar h_m) const { return square(rotor_radius_m / (Scalar(4) * h_m)); }
};

/// T_in / T_out at height h, paper eq. (5), unchecked (may be <= 0 below the
/// singular height).
template <typename Scalar>
inline Scalar cheeseman_bennett_ratio(Scalar h_m, Scalar rotor_radius_m, Scalar rho) {
  return Scalar(1) - rho * square(rotor_radius_m / (Scalar(4) * h_m));
}

/// Checked eq. (5): kNonFinite for NaN/Inf, kInvalidParameter for bad params,
/// kOutOfRange for h at or below the singular height (the model predicts no
/// finite T_out there) or below 1 mm. `ratio` is written only on kOk.
template <typename Scalar>
inline Status cheeseman_bennett_ratio(Scalar h_m, const GroundEffectParams<Scalar>& p,
                                      Scalar& ratio) {
  const Status s = p.validate();
  if (s != Status::kOk) return s;
  if (!is_finite(h_m)) return Status::kNonFinite;
  if (!(h_m > p.singular_height_m()) || !(h_m >= GroundEffectParams<Scalar>::kMinHeight)) {
    return Status::kOutOfRange;
  }
  ratio = cheeseman_bennett_ratio(h_m, p.rotor_radius_m, p.rho);
  return Status::kOk;
}

}  // namespace pvcoat::aero
