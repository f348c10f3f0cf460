// pvcoat/aero/rho_fit.hpp — least-squares identification of the ground-effect
// coefficient rho from hover samples, as the paper describes (Sec. IV-A):
// hover at several heights h_j, record the thrust T_in,j needed to hold the
// hover; at hover T_out = m g, so eq. (5) gives
//   T_in,j = m g (1 - rho x_j),   x_j = (r / (4 h_j))^2,
// linear in rho. Least squares on the thrust residual (N):
//   rho = sum_j (m g x_j)(m g - T_in,j) / sum_j (m g x_j)^2,
// with residual RMS sqrt(RSS / n) and standard error sqrt(RSS / (n - 1) / sum (m g x_j)^2).
#pragma once

#include <array>
#include <cmath>
#include <cstddef>

#include "pvcoat/core/finite.hpp"
#include "pvcoat/core/scalar.hpp"
#include "pvcoat/core/status.hpp"

namespace pvcoat::aero {

template <typename Scalar>
struct HoverSample {
  Scalar h_m = Scalar(0);          // vertical height of the rotors above the surface
  Scalar thrust_in_n = Scalar(0);  // commanded total thrust holding the hover
  Scalar weight_n = Scalar(0);     // m g at that time
};

template <typename Scalar>
struct RhoFit {
  Scalar rho = Scalar(0);
  Scalar residual_rms_n = Scalar(0);  // RMS of T_in - m g (1 - rho x)
  Scalar sigma_rho = Scalar(0);         // standard error of rho
  int samples = 0;
  int informative_samples = 0;        // samples with h <= max_informative_height_over_r * r
};

template <typename Scalar>
struct RhoFitOptions {
  /// Fewest samples accepted (one more than the parameter, for a residual).
  int min_samples = 3;
  /// A sample carries information on rho only close to the surface: at h = 5 r
  /// the paper's model changes thrust by rho / 400 = 1.4 % (rho = 5.71), about
  /// the hover-thrust noise of a small quadcopter; higher samples only pin the
  /// out-of-ground-effect thrust.
  Scalar max_informative_height_over_r = Scalar(5);
  /// Fewest samples at or below that height.
  int min_informative_samples = 2;
};

/// Accepted ranges: r in [1e-3, 10] m (GroundEffectParams' range, else
/// kInvalidParameter); per sample h in [1e-3, 1e3] m and T_in, m g in
/// (0, 1e7] N (the position loop's thrust bound), else kOutOfRange. Within
/// them x_j <= 6.3e13 N and every sum below is finite in float and double: a
/// sample at h = 1e308 m with m g = 1e308 N has x_j = 0, so it left rho
/// finite while its residual made the RMS inf behind kOk.
template <typename Scalar>
struct RhoFitRange {
  static constexpr Scalar kMinRadius = Scalar(1e-3);  // m
  static constexpr Scalar kMaxRadius = Scalar(10);    // m
  static constexpr Scalar kMinHeight = Scalar(1e-3);  // m
  static constexpr Scalar kMaxHeight = Scalar(1e3);   // m
  static constexpr Scalar kMaxForce = Scalar(1e7);    // N
};

/// Fits rho. kNonFinite for NaN/Inf; kInvalidParameter for r <= 0, h <= 0,
/// T_in <= 0 or m g <= 0, or r outside its range; kOutOfRange for a sample
/// outside the ranges above (or, as a backstop, a non-finite result);
/// kDegenerate for too few samples, too few close to the surface, or data
/// that show no ground effect (rho <= 0). `out` is written only on kOk.
template <typename Scalar>
inline Status fit_rho(const HoverSample<Scalar>* samples, int n, Scalar rotor_radius_m,
                      RhoFit<Scalar>& out,
                      const RhoFitOptions<Scalar>& opt = RhoFitOptions<Scalar>{}) {
  if (!is_finite(rotor_radius_m)) return Status::kNonFinite;
  using Range = RhoFitRange<Scalar>;
  if (!(rotor_radius_m > Scalar(0))) return Status::kInvalidParameter;
  if (!within(rotor_radius_m, Range::kMinRadius, Range::kMaxRadius)) return Status::kInvalidParameter;
  if (samples == nullptr || n < opt.min_samples || n < 2) return Status::kDegenerate;
  int informative = 0;
  Scalar sxx = Scalar(0), sxy = Scalar(0);
  for (int j = 0; j < n; ++j) {
    const HoverSample<Scalar>& s = samples[j];
    if (!is_finite(s.h_m) || !is_finite(s.thrust_in_n) || !is_finite(s.weight_n)) {
      return Status::kNonFinite;
    }
    if (!(s.h_m > Scalar(0)) || !(s.thrust_in_n > Scalar(0)) || !(s.weight_n > Scalar(0))) {
      return Status::kInvalidParameter;
    }
    if (!within(s.h_m, Range::kMinHeight, Range::kMaxHeight) || !(s.thrust_in_n <= Range::kMaxForce) ||
        !(s.weight_n <= Range::kMaxForce)) {
      return Status::kOutOfRange;
    }
    if (s.h_m <= opt.max_informative_height_over_r * rotor_radius_m) ++informative;
    const Scalar x = s.weight_n * square(rotor_radius_m / (Scalar(4) * s.h_m));  // m g x_j
    const Scalar y = s.weight_n - s.thrust_in_n;                                 // m g - T_in
    sxx += x * x;
    sxy += x * y;
  }
  if (informative < opt.min_informative_samples) return Status::kDegenerate;
  if (!(sxx > Scalar(0))) return Status::kDegenerate;
  const Scalar rho = sxy / sxx;
  if (!(rho > Scalar(0))) return Status::kDegenerate;
  // RSS recomputed from the residuals (syy - rho sxy would cancel).
  Scalar rss = Scalar(0);
  for (int j = 0; j < n; ++j) {
    const HoverSample<Scalar>& s = samples[j];
    const Scalar x = s.weight_n * square(rotor_radius_m / (Scalar(4) * s.h_m));
    rss += square(s.weight_n - s.thrust_in_n - rho * x);
  }
  RhoFit<Scalar> f;
  f.rho = rho;
  f.residual_rms_n = std::sqrt(rss / static_cast<Scalar>(n));
  f.sigma_rho = std::sqrt(rss / static_cast<Scalar>(n - 1) / sxx);
  // Unreachable within the ranges; kOk never carries a non-finite value.
  if (!is_finite(f.rho) || !is_finite(f.residual_rms_n) || !is_finite(f.sigma_rho)) {
    return Status::kOutOfRange;
  }
  f.samples = n;
  f.informative_samples = informative;
  out = f;
  return Status::kOk;
}

template <typename Scalar, std::size_t N>
inline Status fit_rho(const std::array<HoverSample<Scalar>, N>& samples, Scalar rotor_radius_m,
                      RhoFit<Scalar>& out,
                      const RhoFitOptions<Scalar>& opt = RhoFitOptions<Scalar>{}) {
  return fit_rho(samples.data(), static_cast<int>(N), rotor_radius_m, out, opt);
}

}  // namespace pvcoat::aero
