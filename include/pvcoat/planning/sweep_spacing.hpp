// pvcoat/planning/sweep_spacing.hpp — how far apart the sweeps may be for a
// given uniformity, from the identified footprint (payload/spray_footprint.hpp)
// and the nozzle layout (payload/nozzle_layout.hpp).
//
// One pass of the layout at height h leaves across the track
//     P(x) = sum_n share_n f(x - y_n; h),
// y_n the nozzle's offset across the track (its body offset projected on
// `cross_track_b`, body y by default: the bar across the track). Parallel
// passes d apart leave the periodic D(x) = sum_k P(x - k d); its coefficient
// of variation over one period,
//     CV(d) = std_x D / mean_x D,   mean_x D = 1 / d exactly,
// is the uniformity figure of agricultural practice (ASABE S386.2 / ISO
// 5682-1 patternator tests; "effective swath" = the largest spacing with CV
// at most 10-15 % for broadcast spraying, up to 25 % for some uses). D is
// sampled at `samples` points of the period (a Riemann sum of a periodic
// function of a smooth integrand: exponentially accurate once the step is
// below sigma). The passes are taken infinitely many: the panel's edges
// (the first and last half-spacing) are not part of this figure.
//
// Tracking error (SweepSpacingOptions::cross_track_sigma_m = sigma_e > 0):
// each pass lands displaced across the track by its own e_k ~ N(0, sigma_e^2),
// independent between passes (the conservative case: a gust that pushes two
// neighbours alike leaves no gap). The figure is then the RMS over those
// errors of the period's CV,
//     CV_e(d)^2 = (var_x E[D] + mean_x Var[D]) / (mean_x E[D])^2,
// with, for the Gaussian footprint (products and convolutions of Gaussians
// are Gaussians: g(x - a; s) g(x - b; s) = g(a - b; s sqrt 2) g(x - (a + b) / 2; s / sqrt 2)),
//     E[P](x)   = sum_n share_n g(x - y_n; sqrt(s^2 + sigma_e^2)),
//     E[P^2](x) = sum_n,m share_n share_m g(y_n - y_m; s sqrt 2) g(x - (y_n + y_m) / 2; sqrt(s^2 / 2 + sigma_e^2)),
//     Var[D](x) = sum_k (E[P^2] - E[P]^2)(x - k d).
// The mean pattern alone (E[D]) would be smoother than any flown one; the
// variance term is what the gaps and double strips between misplaced
// neighbours add. sigma_e is the vehicle's across-track tracking RMSE in the
// wind it will fly in, from its own flight logs (sim::CoatingReport::rmse_y_cm
// in simulation).
//
// max_spacing_for_cv returns the largest d such that CV(d') <= target for
// every d' in [d - tol, d + tol] (tol: the spacing error the sweeps must
// tolerate). A single nozzle's CV rises with d, so that is its first crossing
// less tol; a bar's is not monotonic: it dips to ~0 where d equals the bar's
// own pitch times its nozzle count (the passes continue the comb, as booms
// are driven in agriculture), and the window keeps d off the knife edges of
// that dip. Scanned in steps of sigma / 16 from sigma / 8 up to twice the
// pass's reach (9 sigma beyond its outer nozzle), then bisected to 1e-4
// relative.
#pragma once

#include <cmath>

#include "pvcoat/core/finite.hpp"
#include "pvcoat/core/scalar.hpp"
#include "pvcoat/core/status.hpp"
#include "pvcoat/core/types.hpp"
#include "pvcoat/payload/nozzle_layout.hpp"
#include "pvcoat/payload/spray_footprint.hpp"

namespace pvcoat::planning {

template <typename Scalar>
struct SweepSpacingOptions {
  Vector2<Scalar> cross_track_b = Vector2<Scalar>(Scalar(0), Scalar(1));  // unit, body xy
  int samples = 256;
  /// Spacing error between adjacent sweeps the spacing must tolerate (m):
  /// CV <= target over [d - tol, d + tol]. 5 mm is a stated default, a tenth
  /// of the paper's 7 cm sweep spacing; 0 asks for the exact spacing.
  Scalar spacing_tolerance_m = Scalar(0.005);
  /// Standard deviation of each pass's own across-track error (m; 0: passes
  /// exactly where planned). See the header comment.
  Scalar cross_track_sigma_m = Scalar(0);
};

namespace detail {
template <typename Scalar, typename Layout>
Scalar pass_profile(const payload::SprayFootprint<Scalar>& fp, const Layout& layout, Scalar h, Scalar x,
                    const Vector2<Scalar>& axis) {
  Scalar p = Scalar(0);
  for (int n = 0; n < layout.count(); ++n) {
    const Scalar y = layout.offset_b(n).template head<2>().dot(axis);
    p += layout.flow_share(n) * fp.lateral_density_per_m(x - y, h);
  }
  return p;
}
template <typename Scalar>
Scalar gaussian(Scalar x, Scalar s) {
  return std::exp(-Scalar(0.5) * square(x / s)) / (std::sqrt(Scalar(2) * kPi<Scalar>) * s);
}
/// CV_e(d) of the header comment in closed form (Poisson summation): E[D]
/// has the Fourier coefficients c_j = exp(-2 pi^2 j^2 s1^2 / d^2) S_j / d,
/// S_j = sum_n share_n exp(-2 pi i j y_n / d), s1^2 = s^2 + sigma_e^2, so
/// var_x E[D] = sum_{j != 0} |c_j|^2 (Parseval); and the mean over a period of
/// a d-periodic sum is the integral of one term over the line divided by d,
/// mean_x Var[D] = sum_n,m share_n share_m (g(y_nm; s sqrt 2) - g(y_nm; s1 sqrt 2)) / d.
template <typename Scalar, typename Layout>
Scalar cv_with_tracking_error(const payload::SprayFootprint<Scalar>& fp, const Layout& layout, Scalar h, Scalar d,
                              const SweepSpacingOptions<Scalar>& opt) {
  const Scalar s = fp.sigma_m(h), se = opt.cross_track_sigma_m;
  const Scalar s1 = std::sqrt(s * s + se * se);
  const Scalar two_pi = Scalar(2) * kPi<Scalar>;
  // exp(-4 pi^2 j^2 s1^2 / d^2) < exp(-46) ~ 1e-20 beyond j = 1.08 d / s1.
  const int jmax = static_cast<int>(std::ceil(Scalar(1.1) * d / s1)) + 1;
  Scalar var_mean = Scalar(0);  // d^2 var_x E[D]
  for (int j = 1; j <= jmax; ++j) {
    Scalar re = Scalar(0), im = Scalar(0);
    for (int n = 0; n < layout.count(); ++n) {
      const Scalar ph = two_pi * Scalar(j) * layout.offset_b(n).template head<2>().dot(opt.cross_track_b) / d;
      re += layout.flow_share(n) * std::cos(ph);
      im -= layout.flow_share(n) * std::sin(ph);
    }
    var_mean += Scalar(2) * std::exp(-square(two_pi * Scalar(j) * s1 / d)) * (re * re + im * im);
  }
  Scalar var_pass = Scalar(0);  // d mean_x Var[D]
  for (int n = 0; n < layout.count(); ++n) {
    const Scalar yn = layout.offset_b(n).template head<2>().dot(opt.cross_track_b);
    for (int m = 0; m < layout.count(); ++m) {
      const Scalar ynm = yn - layout.offset_b(m).template head<2>().dot(opt.cross_track_b);
      var_pass += layout.flow_share(n) * layout.flow_share(m) *
                  (gaussian(ynm, s * std::sqrt(Scalar(2))) - gaussian(ynm, s1 * std::sqrt(Scalar(2))));
    }
  }
  const Scalar cv2 = var_mean + d * var_pass;  // (var_x E[D] + mean_x Var[D]) / (1 / d)^2
  return std::sqrt(cv2 > Scalar(0) ? cv2 : Scalar(0));
}
template <typename Scalar, typename Layout>
Scalar cv_unchecked(const payload::SprayFootprint<Scalar>& fp, const Layout& layout, Scalar h, Scalar d,
                    const SweepSpacingOptions<Scalar>& opt) {
  if (opt.cross_track_sigma_m > Scalar(0)) return cv_with_tracking_error(fp, layout, h, d, opt);
  const Scalar s = fp.sigma_m(h);
  Scalar reach = Scalar(9) * s;  // exp(-40): no pass farther than this contributes
  for (int n = 0; n < layout.count(); ++n) {
    const Scalar y = std::abs(layout.offset_b(n).template head<2>().dot(opt.cross_track_b));
    if (Scalar(9) * s + y > reach) reach = Scalar(9) * s + y;
  }
  const int kmax = static_cast<int>(std::ceil(reach / d)) + 1;
  Scalar sum = Scalar(0), sum2 = Scalar(0);
  for (int i = 0; i < opt.samples; ++i) {
    const Scalar x = d * (Scalar(i) + Scalar(0.5)) / Scalar(opt.samples);
    Scalar D = Scalar(0);
    for (int k = -kmax; k <= kmax; ++k) D += pass_profile(fp, layout, h, x - Scalar(k) * d, opt.cross_track_b);
    sum += D;
    sum2 += D * D;
  }
  const Scalar mean = sum / Scalar(opt.samples);
  Scalar var = sum2 / Scalar(opt.samples) - mean * mean;
  if (var < Scalar(0)) var = Scalar(0);
  return std::sqrt(var) / mean;
}
/// How far from its track one pass lays liquid: 9 sigma beyond the outer
/// nozzle (exp(-40)). The CV sums the 2 reach / d + 1 passes that reach a point.
template <typename Scalar, typename Layout>
Scalar pass_reach(const payload::SprayFootprint<Scalar>& fp, const Layout& layout, Scalar h,
                  const SweepSpacingOptions<Scalar>& opt) {
  Scalar y_max = Scalar(0);
  for (int n = 0; n < layout.count(); ++n) {
    const Scalar y = std::abs(layout.offset_b(n).template head<2>().dot(opt.cross_track_b));
    y_max = y > y_max ? y : y_max;
  }
  return Scalar(9) * fp.sigma_m(h) + y_max;
}
template <typename Scalar, typename Layout>
Status check_inputs(const payload::SprayFootprint<Scalar>& fp, const Layout& layout, Scalar h,
                    const SweepSpacingOptions<Scalar>& opt) {
  static_assert(payload::is_nozzle_layout_v<Layout, Scalar>, "Layout must be a NozzleLayout");
  const Status s = fp.validate();
  if (s != Status::kOk) return s;
  if (!is_finite(h) || !all_finite(opt.cross_track_b) || !is_finite(opt.cross_track_sigma_m)) {
    return Status::kNonFinite;
  }
  if (!within(opt.cross_track_sigma_m, Scalar(0), Scalar(1))) return Status::kInvalidParameter;
  if (!(h > Scalar(0)) || !(h <= Scalar(100)) || opt.samples < 8 || opt.samples > 65536 ||
      !(std::abs(opt.cross_track_b.norm() - Scalar(1)) <= ScalarTraits<Scalar>::kUnitNormBand) ||
      layout.count() < 1) {
    return Status::kInvalidParameter;
  }
  // sigma0 + growth h can overflow to inf or underflow to 0 for valid parts
  // (the densities 0 everywhere, the CV 0 / 0), and the densities ~ 1 / sigma
  // square to inf below 1e-154 m in double. 1 um is below any droplet.
  const Scalar sg = fp.sigma_m(h);
  if (!is_finite(sg) || !(sg >= Scalar(1e-6))) return Status::kOutOfRange;
  return Status::kOk;
}
}  // namespace detail

/// CV across the track of passes `spacing_m` apart at height h_m. kNonFinite;
/// kInvalidParameter for an invalid footprint or layout, h outside (0, 100] m,
/// spacing outside (0, 10] m or bad options; kOutOfRange for a sigma at h that
/// is not a finite number of at least 1 um, or a spacing below 1e-3 sigma or above
/// `samples` sigma (the Riemann sum needs a step below sigma: beyond it every
/// sample could miss the passes, and the closed form's terms grow as d / sigma),
/// or below 1e-4 of the pass's reach (over 2e4 passes per sample: bounded work).
template <typename Scalar, typename Layout>
Result<Scalar> cross_track_cv(const payload::SprayFootprint<Scalar>& fp, const Layout& layout, Scalar h_m,
                              Scalar spacing_m, const SweepSpacingOptions<Scalar>& opt = {}) {
  const Status s = detail::check_inputs(fp, layout, h_m, opt);
  if (s != Status::kOk) return Result<Scalar>::failure(s);
  if (!is_finite(spacing_m)) return Result<Scalar>::failure(Status::kNonFinite);
  if (!(spacing_m > Scalar(0)) || !(spacing_m <= Scalar(10))) return Result<Scalar>::failure(Status::kInvalidParameter);
  const Scalar sg = fp.sigma_m(h_m);
  if (!(spacing_m >= Scalar(1e-3) * sg) || !(spacing_m <= static_cast<Scalar>(opt.samples) * sg) ||
      !(detail::pass_reach(fp, layout, h_m, opt) <= Scalar(1e4) * spacing_m)) {
    return Result<Scalar>::failure(Status::kOutOfRange);
  }
  return Result<Scalar>::success(detail::cv_unchecked(fp, layout, h_m, spacing_m, opt));
}

/// Largest spacing with CV <= target_cv that tolerates a spacing error of
/// +-opt.spacing_tolerance_m (see the header comment). Also kInvalidParameter
/// for a target outside (0, 1] or a tolerance outside [0, 1] m; kOutOfRange as
/// cross_track_cv for sigma and the reach (at the scan's first spacing, sigma /
/// 8: a bar over 1e3 sigma wide), or when the scan would take more than 1e4
/// steps of sigma / 16 (samples above 625: the work stays bounded); kDegenerate when no
/// spacing from sigma / 8 up to `samples` sigma (cross_track_cv's range) meets
/// the target over its window.
template <typename Scalar, typename Layout>
Result<Scalar> max_spacing_for_cv(const payload::SprayFootprint<Scalar>& fp, const Layout& layout, Scalar h_m,
                                  Scalar target_cv, const SweepSpacingOptions<Scalar>& opt = {}) {
  using R = Result<Scalar>;
  const Status s = detail::check_inputs(fp, layout, h_m, opt);
  if (s != Status::kOk) return R::failure(s);
  if (!is_finite(target_cv) || !is_finite(opt.spacing_tolerance_m)) return R::failure(Status::kNonFinite);
  if (!(target_cv > Scalar(0)) || !(target_cv <= Scalar(1)) || !within(opt.spacing_tolerance_m, Scalar(0), Scalar(1))) {
    return R::failure(Status::kInvalidParameter);
  }
  const Scalar sg = fp.sigma_m(h_m), tol = opt.spacing_tolerance_m;
  // Beyond the pass's full width (twice its reach) passes no longer overlap.
  const Scalar r0 = Scalar(9) * (sg + opt.cross_track_sigma_m);
  Scalar reach = r0;
  for (int n = 0; n < layout.count(); ++n) {
    const Scalar y = std::abs(layout.offset_b(n).template head<2>().dot(opt.cross_track_b));
    if (r0 + y > reach) reach = r0 + y;
  }
  const Scalar step = sg / Scalar(16), d0 = sg / Scalar(8);
  Scalar d_max = Scalar(2) * reach + tol > Scalar(10) ? Scalar(10) : Scalar(2) * reach + tol;
  // No farther than cross_track_cv computes: `samples` sigma.
  const Scalar d_sampled = static_cast<Scalar>(opt.samples) * sg;
  d_max = d_max < d_sampled ? d_max : d_sampled;
  if (!(d_max - d0 <= Scalar(1e4) * step) || !(detail::pass_reach(fp, layout, h_m, opt) <= Scalar(1e4) * d0)) {
    return R::failure(Status::kOutOfRange);
  }
  const int n_grid = static_cast<int>(std::floor((d_max - d0) / step)) + 1;  // the last point at most d_max
  const auto ok_at = [&](Scalar d) { return detail::cv_unchecked(fp, layout, h_m, d, opt) <= target_cv; };
  // Window [d - tol, d + tol] checked on the grid and at its ends; the
  // largest grid spacing whose window holds, then bisected up to the next.
  if (!(tol <= d_max)) return R::failure(Status::kDegenerate);  // no window fits (and tol / step fits an int)
  const int w = static_cast<int>(std::ceil(tol / step));
  int run = 0, best = -1;  // consecutive ok grid points ending at i
  for (int i = 0; i < n_grid; ++i) {
    const Scalar d = d0 + Scalar(i) * step;
    const bool ok = ok_at(d);
    run = ok ? run + 1 : 0;
    // Grid point c = i - w is the centre of a window whose upper end is d.
    const int c = i - w;
    if (c >= 0 && run >= 2 * w + 1 && (d0 + Scalar(c) * step - tol) >= d0 &&
        ok_at(d0 + Scalar(c) * step + tol) && ok_at(d0 + Scalar(c) * step - tol)) {
      best = c;
    }
  }
  if (best < 0) return R::failure(Status::kDegenerate);
  // The grid window reaches up to a step past tol: the edge is within two steps.
  // No farther than d_max: the grid (by ceil) and the bisection went past 10 m.
  Scalar lo = d0 + Scalar(best) * step, hi = lo + Scalar(2) * step < d_max ? lo + Scalar(2) * step : d_max;
  while (hi - lo > Scalar(1e-4) * lo) {
    const Scalar mid = Scalar(0.5) * (lo + hi);
    (ok_at(mid + tol) && ok_at(mid) ? lo : hi) = mid;
  }
  return R::success(lo);
}

/// Sweeps needed over a strip of length_m at spacing_m: ceil(length / spacing).
template <typename Scalar>
Result<int> sweep_count(Scalar length_m, Scalar spacing_m) {
  if (!is_finite(length_m) || !is_finite(spacing_m)) return Result<int>::failure(Status::kNonFinite);
  if (!(length_m > Scalar(0)) || !(spacing_m > Scalar(0))) return Result<int>::failure(Status::kInvalidParameter);
  const Scalar n = std::ceil(length_m / spacing_m);
  if (!(n <= Scalar(1e6))) return Result<int>::failure(Status::kOutOfRange);
  return Result<int>::success(static_cast<int>(n));
}

}  // namespace pvcoat::planning
