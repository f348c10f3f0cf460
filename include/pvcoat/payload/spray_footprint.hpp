// pvcoat/payload/spray_footprint.hpp — the flight side's model of one
// nozzle's footprint, and its identification from the card test.
//
// Model: the volume across the track from a nozzle at height h above the
// surface is a Gaussian of the lateral offset x,
//     f(x; h) = exp(-(x - mu)^2 / (2 sigma(h)^2)) / (sqrt(2 pi) sigma(h))   (fraction per m),
//     sigma(h) = sigma0 + growth h,
// i.e. a width that grows linearly with height as a cone's does, plus the
// orifice's own width. Gaussian lateral patterns are the usual summary of a
// single nozzle in boom-overlap studies (e.g. Wolf & Smith 1979, "Effect of
// nozzle spacing on spray distribution", Trans. ASAE; Nuyttens et al. 2007
// report patterns of this bell shape). It is NOT the world's model: the world
// (sim/spray_deposit.hpp) throws a compact cone with droplet classes and
// drift; this side knows only what a card test shows.
//
// fit_spray_footprint: rows (h, x, v) from a card test at one or more
// heights (sim::simulate_card_test, or a real patternator); per height a
// Levenberg-Marquardt fit (Madsen, Nielsen, Tingleff 2004, Sec. 3.2) of
// v_i = A (Phi((x_i + w/2 - mu) / sigma) - Phi((x_i - w/2 - mu) / sigma)) — the
// Gaussian integrated over a bin of width w, so wide bins do not inflate
// sigma — then a weighted least-squares line sigma_k = sigma0 + growth h_k
// (kAffine, needs two heights at least 2 cm apart; a negative intercept falls
// back to the line through the origin) or sigma_k = growth h_k
// (kProportional, one height suffices). Status::kDegenerate when the test
// cannot determine the footprint: a height with fewer than `min_bins` bins or
// fewer than 3 bins above 3 reading-sigmas (all zero, a footprint inside one
// bin), too few heights, or a linearised relative 1-sigma of `growth` above
// `max_relative_sd`. kNonFinite for NaN/Inf; kInvalidParameter for null
// arrays, heights <= 0 or bad options; kCapacityFull past kMaxHeights heights
// or kMaxBins bins per height. Rows of one height must be consecutive.
//
// Work space: 3 kMaxBins scalars on the stack; nothing allocates.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "pvcoat/core/finite.hpp"
#include "pvcoat/core/scalar.hpp"
#include "pvcoat/core/status.hpp"

namespace pvcoat::payload {

template <typename Scalar>
struct SprayFootprint {
  Scalar sigma0_m = Scalar(0);
  Scalar growth = Scalar(0.05);  // d sigma / d h

  Scalar sigma_m(Scalar h_m) const { return sigma0_m + growth * h_m; }
  /// Fraction of a nozzle's volume per metre across the track at offset x_m.
  Scalar lateral_density_per_m(Scalar x_m, Scalar h_m) const {
    const Scalar s = sigma_m(h_m);
    return std::exp(-Scalar(0.5) * square(x_m / s)) / (std::sqrt(Scalar(2) * kPi<Scalar>) * s);
  }
  /// Fraction of the volume in the bin [x - w/2, x + w/2].
  Scalar bin_fraction(Scalar x_m, Scalar w_m, Scalar h_m) const {
    const Scalar s = sigma_m(h_m) * std::sqrt(Scalar(2));
    return Scalar(0.5) * (std::erf((x_m + Scalar(0.5) * w_m) / s) - std::erf((x_m - Scalar(0.5) * w_m) / s));
  }
  /// kNonFinite; kInvalidParameter for sigma0 < 0, growth < 0 or both 0.
  Status validate() const {
    if (!is_finite(sigma0_m) || !is_finite(growth)) return Status::kNonFinite;
    if (sigma0_m < Scalar(0) || growth < Scalar(0) || !(sigma0_m + growth > Scalar(0))) {
      return Status::kInvalidParameter;
    }
    return Status::kOk;
  }
};

enum class FootprintGrowth : std::uint8_t { kAffine, kProportional };

template <typename Scalar>
struct SprayFootprintFitOptions {
  FootprintGrowth growth = FootprintGrowth::kAffine;
  Scalar bin_width_m = Scalar(0.005);
  Scalar sigma_volume_m3 = Scalar(0.01e-6);  // reading noise of one bin
  Scalar max_relative_sd = Scalar(0.1);
  int min_bins = 5;
  int max_iterations = 60;
};

template <typename Scalar, std::size_t kMaxHeights = 16>
struct SprayFootprintFit {
  SprayFootprint<Scalar> footprint{};
  int heights = 0;
  std::array<Scalar, kMaxHeights> h_m{};        // per height of the test
  std::array<Scalar, kMaxHeights> sigma_m{};    // its fitted Gaussian sigma
  std::array<Scalar, kMaxHeights> centre_m{};   // its fitted centre
  Scalar growth_rel_sd = Scalar(0);             // linearised relative 1-sigma of growth
  Scalar rms_residual_rel = Scalar(0);          // RMS bin residual / volume of its height
};

namespace detail {

template <typename Scalar>
Scalar std_normal_cdf(Scalar z) {
  return Scalar(0.5) * std::erfc(-z / std::sqrt(Scalar(2)));
}
template <typename Scalar>
Scalar std_normal_pdf(Scalar z) {
  return std::exp(Scalar(-0.5) * z * z) / std::sqrt(Scalar(2) * kPi<Scalar>);
}

/// Residuals of the bin-integrated Gaussian (A, mu, s) and optionally the Jacobian rows.
template <typename Scalar>
Scalar gauss_bins(const Scalar* x, const Scalar* y, std::size_t n, Scalar w, const Scalar th[3], Scalar* r,
                  Scalar (*J)[3]) {
  Scalar ssr = Scalar(0);
  for (std::size_t i = 0; i < n; ++i) {
    const Scalar z1 = (x[i] - Scalar(0.5) * w - th[1]) / th[2], z2 = (x[i] + Scalar(0.5) * w - th[1]) / th[2];
    const Scalar P = std_normal_cdf(z2) - std_normal_cdf(z1);
    const Scalar p1 = std_normal_pdf(z1), p2 = std_normal_pdf(z2);
    const Scalar ri = th[0] * P - y[i];
    if (r != nullptr) r[i] = ri;
    if (J != nullptr) {
      J[i][0] = P;
      J[i][1] = th[0] * (p1 - p2) / th[2];
      J[i][2] = th[0] * (p1 * z1 - p2 * z2) / th[2];
    }
    ssr += ri * ri;
  }
  return ssr;
}

/// Solves the 3 x 3 symmetric positive system A d = b by Cholesky; false if not positive.
template <typename Scalar>
bool solve3(const Scalar A[3][3], const Scalar b[3], Scalar d[3]) {
  Scalar L[3][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j <= i; ++j) {
      Scalar s = A[i][j];
      for (int k = 0; k < j; ++k) s -= L[i][k] * L[j][k];
      if (i == j) {
        if (!(s > Scalar(0))) return false;
        L[i][i] = std::sqrt(s);
      } else {
        L[i][j] = s / L[j][j];
      }
    }
  }
  Scalar z[3];
  for (int i = 0; i < 3; ++i) {
    Scalar s = b[i];
    for (int k = 0; k < i; ++k) s -= L[i][k] * z[k];
    z[i] = s / L[i][i];
  }
  for (int i = 2; i >= 0; --i) {
    Scalar s = z[i];
    for (int k = i + 1; k < 3; ++k) s -= L[k][i] * d[k];
    d[i] = s / L[i][i];
  }
  return std::isfinite(d[0]) && std::isfinite(d[1]) && std::isfinite(d[2]);
}

/// One height: fits (A, mu, sigma) to y = v / sum(v). Returns the Status;
/// sigma, its variance and the centre through the outputs.
template <typename Scalar, std::size_t kMaxBins>
Status fit_one_height(const Scalar* x, const Scalar* v, std::size_t n, const SprayFootprintFitOptions<Scalar>& opt,
                      Scalar& sigma, Scalar& var_sigma, Scalar& centre, Scalar& rms_rel) {
  if (n < static_cast<std::size_t>(opt.min_bins) || n < 4) return Status::kDegenerate;
  const Scalar thr = Scalar(3) * opt.sigma_volume_m3;
  Scalar vs = Scalar(0);
  int strong = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (v[i] > Scalar(0)) vs += v[i];
    strong += v[i] > thr ? 1 : 0;
  }
  if (strong < 3 || !(vs > thr)) return Status::kDegenerate;
  std::array<Scalar, kMaxBins> y{}, r{}, rt{};
  for (std::size_t i = 0; i < n; ++i) y[i] = v[i] / vs;
  // Start from the moments of the positive readings.
  Scalar m1 = Scalar(0), m2 = Scalar(0);
  for (std::size_t i = 0; i < n; ++i) {
    if (y[i] > Scalar(0)) m1 += y[i] * x[i];
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (y[i] > Scalar(0)) m2 += y[i] * square(x[i] - m1);
  }
  const Scalar w = opt.bin_width_m;
  Scalar s2 = m2 - w * w / Scalar(12);  // Sheppard's correction of the binned variance
  if (!(s2 > square(Scalar(0.25) * w))) s2 = square(Scalar(0.25) * w);
  Scalar th[3] = {Scalar(1), m1, std::sqrt(s2)};
  Scalar J[kMaxBins][3];
  Scalar ssr = gauss_bins(x, y.data(), n, w, th, r.data(), J);
  Scalar lambda = Scalar(1e-3);
  bool converged = false;
  for (int it = 0; it < opt.max_iterations && !converged; ++it) {
    Scalar A[3][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}}, g[3] = {0, 0, 0};
    for (std::size_t i = 0; i < n; ++i) {
      for (int a = 0; a < 3; ++a) {
        g[a] -= J[i][a] * r[i];
        for (int b = 0; b < 3; ++b) A[a][b] += J[i][a] * J[i][b];
      }
    }
    bool accepted = false;
    for (int tries = 0; tries < 30 && !accepted; ++tries) {
      Scalar Ad[3][3];
      for (int a = 0; a < 3; ++a) {
        for (int b = 0; b < 3; ++b) Ad[a][b] = A[a][b] * (a == b ? Scalar(1) + lambda : Scalar(1));
      }
      Scalar d[3];
      if (!solve3(Ad, g, d)) {
        lambda *= Scalar(10);
        continue;
      }
      const Scalar tn[3] = {th[0] + d[0], th[1] + d[1], th[2] + d[2]};
      if (!(tn[2] > Scalar(0.05) * w) || !(tn[0] > Scalar(0))) {
        lambda *= Scalar(10);
        continue;
      }
      const Scalar ssr_new = gauss_bins(x, y.data(), n, w, tn, rt.data(), static_cast<Scalar(*)[3]>(nullptr));
      if (std::isfinite(ssr_new) && ssr_new <= ssr) {
        const Scalar rel = (ssr - ssr_new) / (ssr > Scalar(0) ? ssr : Scalar(1));
        const Scalar step = std::abs(d[1]) + std::abs(d[2]);
        for (int a = 0; a < 3; ++a) th[a] = tn[a];
        ssr = gauss_bins(x, y.data(), n, w, th, r.data(), J);
        lambda = lambda * Scalar(0.3) > Scalar(1e-9) ? lambda * Scalar(0.3) : Scalar(1e-9);
        accepted = true;
        converged = rel < Scalar(100) * ScalarTraits<Scalar>::kEpsilon ||
                    step < Scalar(1e3) * ScalarTraits<Scalar>::kEpsilon * th[2];
      } else {
        lambda *= Scalar(10);
      }
    }
    if (!accepted) converged = true;  // no descent left: at the minimum
  }
  if (!converged) return Status::kNotConverged;
  // Linearised covariance, noise the larger of the stated reading noise and the residual.
  Scalar A[3][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
  for (std::size_t i = 0; i < n; ++i) {
    for (int a = 0; a < 3; ++a) {
      for (int b = 0; b < 3; ++b) A[a][b] += J[i][a] * J[i][b];
    }
  }
  Scalar noise2 = ssr / Scalar(n - 3);
  const Scalar stated = square(opt.sigma_volume_m3 / vs);
  if (noise2 < stated) noise2 = stated;
  const Scalar e2[3] = {Scalar(0), Scalar(0), Scalar(1)};
  Scalar c2[3];
  if (!solve3(A, e2, c2)) return Status::kDegenerate;
  sigma = th[2];
  var_sigma = noise2 * c2[2];
  centre = th[1];
  rms_rel = std::sqrt(ssr / Scalar(n));
  return Status::kOk;
}

}  // namespace detail

/// Identifies the footprint from n card-test rows (h_m[i], x_m[i], volume_m3[i]).
template <typename Scalar, std::size_t kMaxHeights = 16, std::size_t kMaxBins = 512>
Result<SprayFootprintFit<Scalar, kMaxHeights>> fit_spray_footprint(const Scalar* h_m, const Scalar* x_m,
                                                                   const Scalar* volume_m3, std::size_t n,
                                                                   const SprayFootprintFitOptions<Scalar>& opt = {}) {
  using R = Result<SprayFootprintFit<Scalar, kMaxHeights>>;
  if (h_m == nullptr || x_m == nullptr || volume_m3 == nullptr) return R::failure(Status::kInvalidParameter);
  if (!is_finite(opt.bin_width_m) || !is_finite(opt.sigma_volume_m3) || !is_finite(opt.max_relative_sd)) {
    return R::failure(Status::kNonFinite);
  }
  if (!(opt.bin_width_m > Scalar(0)) || !(opt.sigma_volume_m3 > Scalar(0)) || !(opt.max_relative_sd > Scalar(0)) ||
      opt.min_bins < 1 || opt.max_iterations < 1) {
    return R::failure(Status::kInvalidParameter);
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (!is_finite(h_m[i]) || !is_finite(x_m[i]) || !is_finite(volume_m3[i])) return R::failure(Status::kNonFinite);
    if (!(h_m[i] > Scalar(0))) return R::failure(Status::kInvalidParameter);
    if (!(std::abs(x_m[i]) <= Scalar(100)) || !(h_m[i] <= Scalar(100)) || !(std::abs(volume_m3[i]) <= Scalar(1))) {
      return R::failure(Status::kOutOfRange);
    }
  }
  if (n == 0) return R::failure(Status::kDegenerate);
  SprayFootprintFit<Scalar, kMaxHeights> out;
  std::array<Scalar, kMaxHeights> var{};
  std::size_t i = 0;
  Scalar rms_max = Scalar(0);
  while (i < n) {
    std::size_t e = i;
    while (e < n && exactly_equal(h_m[e], h_m[i])) ++e;
    if (out.heights >= static_cast<int>(kMaxHeights) || e - i > kMaxBins) return R::failure(Status::kCapacityFull);
    Scalar sg, vsg, ctr, rms;
    const Status s = detail::fit_one_height<Scalar, kMaxBins>(x_m + i, volume_m3 + i, e - i, opt, sg, vsg, ctr, rms);
    if (s != Status::kOk) return R::failure(s);
    const std::size_t k = static_cast<std::size_t>(out.heights);
    out.h_m[k] = h_m[i];
    out.sigma_m[k] = sg;
    out.centre_m[k] = ctr;
    var[k] = vsg > ScalarTraits<Scalar>::kEpsilon * sg * sg ? vsg : ScalarTraits<Scalar>::kEpsilon * sg * sg;
    if (rms > rms_max) rms_max = rms;
    ++out.heights;
    i = e;
  }
  out.rms_residual_rel = rms_max;
  // Weighted line through the per-height sigmas.
  const int K = out.heights;
  Scalar sw = 0, sh = 0, ss = 0, shh = 0, shs = 0;
  Scalar h_lo = out.h_m[0], h_hi = out.h_m[0];
  for (int k = 0; k < K; ++k) {
    const std::size_t q = static_cast<std::size_t>(k);
    const Scalar wk = Scalar(1) / var[q];
    sw += wk;
    sh += wk * out.h_m[q];
    ss += wk * out.sigma_m[q];
    shh += wk * out.h_m[q] * out.h_m[q];
    shs += wk * out.h_m[q] * out.sigma_m[q];
    h_lo = out.h_m[q] < h_lo ? out.h_m[q] : h_lo;
    h_hi = out.h_m[q] > h_hi ? out.h_m[q] : h_hi;
  }
  Scalar s0 = Scalar(0), gr = Scalar(0), var_g = Scalar(0);
  int np = 1;
  if (opt.growth == FootprintGrowth::kAffine) {
    if (K < 2 || !(h_hi - h_lo >= Scalar(0.02))) return R::failure(Status::kDegenerate);
    // Centred in h: no cancellation between the sums.
    const Scalar hm = sh / sw, sm = ss / sw;
    Scalar a = 0, b = 0;
    for (int k = 0; k < K; ++k) {
      const std::size_t q = static_cast<std::size_t>(k);
      a += (out.h_m[q] - hm) * (out.h_m[q] - hm) / var[q];
      b += (out.h_m[q] - hm) * (out.sigma_m[q] - sm) / var[q];
    }
    if (!(a > Scalar(0))) return R::failure(Status::kDegenerate);
    gr = b / a;
    s0 = sm - gr * hm;
    var_g = Scalar(1) / a;
    np = 2;
  }
  // A negative intercept is no physical width: the cone through its apex fits
  // instead (clamping it to 0 would keep the slope of the wrong line).
  if (opt.growth == FootprintGrowth::kProportional || s0 < Scalar(0)) {
    s0 = Scalar(0);
    gr = shs / shh;
    var_g = Scalar(1) / shh;
    np = 1;
  }
  // Scatter of the sigmas beyond their own error bars widens the growth's.
  if (K > np) {
    Scalar chi2 = Scalar(0);
    for (int k = 0; k < K; ++k) {
      const std::size_t q = static_cast<std::size_t>(k);
      chi2 += square(out.sigma_m[q] - (s0 + gr * out.h_m[q])) / var[q];
    }
    const Scalar red = chi2 / Scalar(K - np);
    if (red > Scalar(1)) var_g *= red;
  }
  if (!(gr > Scalar(0))) return R::failure(Status::kDegenerate);
  out.growth_rel_sd = std::sqrt(var_g) / gr;
  if (!(out.growth_rel_sd <= opt.max_relative_sd)) return R::failure(Status::kDegenerate);
  out.footprint.sigma0_m = s0;
  out.footprint.growth = gr;
  if (out.footprint.validate() != Status::kOk) return R::failure(Status::kNotConverged);
  (void)ss;
  return R::success(out);
}

}  // namespace pvcoat::payload
