// pvcoat/payload/blowdown_fit.hpp — bench-test identification of the flow
// models from what a user can measure: the liquid volume left in the tank
// (scale or graduated container) at times t since the valve was opened.
//
// fit_constant_flow: the paper's procedure (Sec. IV-C): the flow f of eq. (7)
//   is the volume ejected over an initial interval at 240 kPa divided by its
//   length; here the least-squares slope of V(t) over t <= window_s.
// fit_blowdown: Cd A (which nobody can measure with a ruler: the vena
//   contracta and the valve's own restriction set it) and optionally the
//   initial overpressure (a tyre gauge on a Schrader valve reads +-10 kPa) by
//   Levenberg-Marquardt (Madsen, Nielsen, Tingleff, "Methods for non-linear
//   least squares problems", 2004, Sec. 3.2) on the volume residuals of
//   BlowdownModel, in log-parameters (both are positive). The parameters are
//   "not determined" (Status::kDegenerate) when the linearised 1-sigma of
//   either exceeds `max_relative_sd` of its value, with the noise taken as the
//   larger of the stated reading noise and the fit's residual: e.g. a test
//   that only sees the first few ml fixes Cd A sqrt(p_0) (the initial flow)
//   but not p_0 and Cd A apart.
//
// No allocation: samples are passed as two arrays of n <= kMaxSamples values,
// t ascending; the fit keeps 5 kMaxSamples scalars of work space on the stack
// (20 KB in double for the default 512).
#pragma once

#include <cmath>
#include <cstddef>

#include "pvcoat/core/scalar.hpp"
#include "pvcoat/core/status.hpp"
#include "pvcoat/payload/blowdown_model.hpp"
#include "pvcoat/payload/tank_spec.hpp"

namespace pvcoat::payload {

/// f of paper eq. (7) (m^3/s) from the samples with t <= window_s. Samples
/// must lie in |t| <= 1e6 s and |V| <= 1 m^3 (a 1000 kg tank) and the result
/// must be finite, else kOutOfRange: a 1e308 m^3 reading gave f = inf behind kOk.
template <typename Scalar>
Result<Scalar> fit_constant_flow(const Scalar* t_s, const Scalar* liquid_m3, std::size_t n,
                                 Scalar window_s) {
  if (t_s == nullptr || liquid_m3 == nullptr) return Result<Scalar>::failure(Status::kInvalidParameter);
  if (!std::isfinite(window_s)) return Result<Scalar>::failure(Status::kNonFinite);
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(t_s[i]) || !std::isfinite(liquid_m3[i])) {
      return Result<Scalar>::failure(Status::kNonFinite);
    }
    if (!(std::abs(t_s[i]) <= Scalar(1e6)) || !(std::abs(liquid_m3[i]) <= Scalar(1))) {
      return Result<Scalar>::failure(Status::kOutOfRange);
    }
  }
  // Two-pass mean-centred regression: no cancellation in the sums.
  Scalar st = Scalar(0), sv = Scalar(0);
  std::size_t m = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(t_s[i]) || !std::isfinite(liquid_m3[i])) {
      return Result<Scalar>::failure(Status::kNonFinite);
    }
    if (i > 0 && t_s[i] < t_s[i - 1]) return Result<Scalar>::failure(Status::kOutOfOrder);
    if (t_s[i] <= window_s) {
      st += t_s[i];
      sv += liquid_m3[i];
      ++m;
    }
  }
  if (m < 2) return Result<Scalar>::failure(Status::kDegenerate);
  const Scalar tm = st / Scalar(m), vm = sv / Scalar(m);
  Scalar stt = Scalar(0), stv = Scalar(0);
  for (std::size_t i = 0; i < n && t_s[i] <= window_s; ++i) {
    stt += (t_s[i] - tm) * (t_s[i] - tm);
    stv += (t_s[i] - tm) * (liquid_m3[i] - vm);
  }
  if (!(stt > Scalar(0))) return Result<Scalar>::failure(Status::kDegenerate);
  const Scalar f = -stv / stt;
  if (!(f > Scalar(0))) return Result<Scalar>::failure(Status::kDegenerate);
  if (!std::isfinite(f)) return Result<Scalar>::failure(Status::kOutOfRange);
  return Result<Scalar>::success(f);
}

template <typename Scalar>
struct BlowdownFitOptions {
  /// Also identify the initial overpressure (else the nominal tank's is kept).
  bool fit_initial_pressure = true;
  /// n of the model that is fitted (1: isothermal closed form).
  Scalar polytropic_exponent = Scalar(1);
  /// 1-sigma of one volume reading (m^3): a 1 g scale reading is 1 ml of water.
  Scalar sigma_volume_m3 = Scalar(1e-6);
  /// Largest accepted relative 1-sigma of an identified parameter.
  Scalar max_relative_sd = Scalar(0.1);
  int max_iterations = 60;
};

template <typename Scalar>
struct BlowdownFit {
  TankSpec<Scalar> tank{};            // nominal, with the identified initial pressure
  BlowdownParams<Scalar> params{};    // identified Cd A, the given n
  Scalar sigma_cd_area_rel = Scalar(0);  // linearised relative 1-sigma
  Scalar sigma_pressure_rel = Scalar(0); // 0 when not fitted
  Scalar rms_residual_m3 = Scalar(0);
  int iterations = 0;
};

namespace detail {
/// Residuals r_i = V_model(t_i) - V_i and their sum of squares for log-parameters.
template <typename Scalar>
bool blowdown_ssr(const TankSpec<Scalar>& nominal, Scalar n_poly, Scalar log_cda,
                  Scalar log_p0, const Scalar* t, const Scalar* v, std::size_t n, Scalar* r,
                  Scalar& ssr) {
  TankSpec<Scalar> tank = nominal;
  tank.initial_gauge_pressure_pa = std::exp(log_p0);
  BlowdownParams<Scalar> bp;
  bp.cd_area_m2 = std::exp(log_cda);
  bp.polytropic_exponent = n_poly;
  BlowdownModel<Scalar> model;
  if (model.configure(tank, bp) != Status::kOk) return false;
  GasState<Scalar> x = model.initial_state();
  Scalar t_prev = Scalar(0);
  ssr = Scalar(0);
  for (std::size_t i = 0; i < n; ++i) {
    x = model.advance(x, t[i] - t_prev);
    t_prev = t[i];
    const Scalar ri = model.liquid_m3(x) - v[i];
    if (r != nullptr) r[i] = ri;
    ssr += ri * ri;
  }
  return std::isfinite(ssr);
}
}  // namespace detail

/// Identifies Cd A (and the initial overpressure) from bench samples: t_s[i]
/// seconds after the open command, liquid_m3[i] left in the tank. `nominal`
/// holds what the user knows (container, fill, density, pump reading).
template <typename Scalar, std::size_t kMaxSamples = 512>
Result<BlowdownFit<Scalar>> fit_blowdown(const TankSpec<Scalar>& nominal, const Scalar* t_s,
                                          const Scalar* liquid_m3, std::size_t n,
                                          const BlowdownFitOptions<Scalar>& opt = {}) {
  using R = Result<BlowdownFit<Scalar>>;
  if (t_s == nullptr || liquid_m3 == nullptr) return R::failure(Status::kInvalidParameter);
  Status s = nominal.validate();
  if (s != Status::kOk) return R::failure(s);
  if (!std::isfinite(opt.sigma_volume_m3) || !std::isfinite(opt.max_relative_sd) ||
      !std::isfinite(opt.polytropic_exponent)) {
    return R::failure(Status::kNonFinite);
  }
  if (!(opt.sigma_volume_m3 > Scalar(0)) || !(opt.max_relative_sd > Scalar(0)) ||
      opt.max_iterations < 1 || n > kMaxSamples) {
    return R::failure(Status::kInvalidParameter);
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(t_s[i]) || !std::isfinite(liquid_m3[i])) return R::failure(Status::kNonFinite);
    if (t_s[i] < Scalar(0) || (i > 0 && t_s[i] < t_s[i - 1])) return R::failure(Status::kOutOfOrder);
  }
  const int np = opt.fit_initial_pressure ? 2 : 1;
  if (n < std::size_t(np + 1)) return R::failure(Status::kDegenerate);
  // No visible outflow: nothing to identify.
  const Scalar drop = nominal.initial_liquid_m3 - liquid_m3[n - 1];
  if (!(drop > Scalar(3) * opt.sigma_volume_m3) || !(t_s[n - 1] > Scalar(0))) {
    return R::failure(Status::kDegenerate);
  }

  // Initial guess: the initial flow, from the first ~20 % of the drop, through (B1).
  std::size_t k = 0;
  while (k + 1 < n && nominal.initial_liquid_m3 - liquid_m3[k] < Scalar(0.2) * drop) ++k;
  if (!(t_s[k] > Scalar(0))) return R::failure(Status::kDegenerate);
  const Scalar f0 = (nominal.initial_liquid_m3 - liquid_m3[k]) / t_s[k];
  const Scalar p0 = nominal.initial_gauge_pressure_pa;
  if (!(f0 > Scalar(0)) || !(p0 > Scalar(0))) return R::failure(Status::kDegenerate);
  Scalar th[2] = {std::log(f0 / std::sqrt(Scalar(2) * p0 / nominal.fluid_density_kg_m3)),
                  std::log(p0)};

  Scalar r[kMaxSamples], rp[kMaxSamples], rm[kMaxSamples];
  Scalar J[2][kMaxSamples];
  Scalar ssr;
  if (!detail::blowdown_ssr(nominal, opt.polytropic_exponent, th[0], th[1], t_s, liquid_m3, n, r, ssr)) {
    return R::failure(Status::kNotConverged);
  }
  // Central differences; step ~ eps^(1/3) balances truncation and rounding.
  const Scalar h = std::cbrt(ScalarTraits<Scalar>::kEpsilon) * Scalar(4);
  Scalar lambda = Scalar(1e-3);
  Scalar A[2][2] = {{0, 0}, {0, 0}};
  int it = 0;
  bool converged = false;
  for (; it < opt.max_iterations && !converged; ++it) {
    Scalar dummy;
    for (int j = 0; j < np; ++j) {
      Scalar tp[2] = {th[0], th[1]}, tm[2] = {th[0], th[1]};
      tp[j] += h;
      tm[j] -= h;
      if (!detail::blowdown_ssr(nominal, opt.polytropic_exponent, tp[0], tp[1], t_s, liquid_m3, n, rp, dummy) ||
          !detail::blowdown_ssr(nominal, opt.polytropic_exponent, tm[0], tm[1], t_s, liquid_m3, n, rm, dummy)) {
        return R::failure(Status::kNotConverged);
      }
      for (std::size_t i = 0; i < n; ++i) J[j][i] = (rp[i] - rm[i]) / (Scalar(2) * h);
    }
    Scalar g[2] = {0, 0};
    for (int a = 0; a < np; ++a) {
      for (int b = 0; b < np; ++b) {
        Scalar acc = Scalar(0);
        for (std::size_t i = 0; i < n; ++i) acc += J[a][i] * J[b][i];
        A[a][b] = acc;
      }
      for (std::size_t i = 0; i < n; ++i) g[a] += J[a][i] * r[i];
    }
    // Damped step until the SSR falls (or the damping says we are at the minimum).
    bool accepted = false;
    for (int tries = 0; tries < 20 && !accepted; ++tries) {
      Scalar d[2] = {0, 0};
      const Scalar a00 = A[0][0] * (Scalar(1) + lambda);
      if (np == 1) {
        if (!(a00 > Scalar(0))) return R::failure(Status::kDegenerate);
        d[0] = -g[0] / a00;
      } else {
        const Scalar a11 = A[1][1] * (Scalar(1) + lambda), a01 = A[0][1];
        const Scalar det = a00 * a11 - a01 * a01;
        if (!(det > Scalar(0))) return R::failure(Status::kDegenerate);
        d[0] = -(a11 * g[0] - a01 * g[1]) / det;
        d[1] = -(a00 * g[1] - a01 * g[0]) / det;
      }
      // Keep a step within a factor e of the current values.
      for (int j = 0; j < np; ++j) d[j] = clamp(d[j], Scalar(-1), Scalar(1));
      Scalar ssr_new;
      if (detail::blowdown_ssr(nominal, opt.polytropic_exponent, th[0] + d[0], th[1] + d[1], t_s,
                               liquid_m3, n, rp, ssr_new) &&
          ssr_new <= ssr) {
        const Scalar dn = std::abs(d[0]) + std::abs(d[1]);
        th[0] += d[0];
        th[1] += d[1];
        const Scalar rel = (ssr - ssr_new) / (ssr > Scalar(0) ? ssr : Scalar(1));
        ssr = ssr_new;
        for (std::size_t i = 0; i < n; ++i) r[i] = rp[i];
        lambda = lambda * Scalar(0.3) > Scalar(1e-9) ? lambda * Scalar(0.3) : Scalar(1e-9);
        accepted = true;
        converged = dn < Scalar(100) * ScalarTraits<Scalar>::kEpsilon ||
                    rel < Scalar(10) * ScalarTraits<Scalar>::kEpsilon;
      } else {
        lambda *= Scalar(10);
      }
    }
    if (!accepted) converged = true;  // no descent direction left: at the minimum
  }
  if (!converged) return R::failure(Status::kNotConverged);

  // Linearised covariance of the log-parameters: sigma^2 (J^T J)^-1.
  const Scalar dof = Scalar(n) - Scalar(np);
  Scalar sigma2 = ssr / dof;
  if (sigma2 < opt.sigma_volume_m3 * opt.sigma_volume_m3) sigma2 = opt.sigma_volume_m3 * opt.sigma_volume_m3;
  BlowdownFit<Scalar> out;
  if (np == 1) {
    if (!(A[0][0] > Scalar(0))) return R::failure(Status::kDegenerate);
    out.sigma_cd_area_rel = std::sqrt(sigma2 / A[0][0]);
  } else {
    const Scalar det = A[0][0] * A[1][1] - A[0][1] * A[0][1];
    if (!(det > Scalar(0))) return R::failure(Status::kDegenerate);
    out.sigma_cd_area_rel = std::sqrt(sigma2 * A[1][1] / det);
    out.sigma_pressure_rel = std::sqrt(sigma2 * A[0][0] / det);
  }
  if (!(out.sigma_cd_area_rel <= opt.max_relative_sd) || !(out.sigma_pressure_rel <= opt.max_relative_sd)) {
    return R::failure(Status::kDegenerate);
  }
  out.tank = nominal;
  out.tank.initial_gauge_pressure_pa = std::exp(th[1]);
  out.params.cd_area_m2 = std::exp(th[0]);
  out.params.polytropic_exponent = opt.polytropic_exponent;
  out.rms_residual_m3 = std::sqrt(ssr / Scalar(n));
  out.iterations = it;
  if (out.tank.validate() != Status::kOk || out.params.validate() != Status::kOk) {
    return R::failure(Status::kNotConverged);
  }
  return R::success(out);
}

}  // namespace pvcoat::payload
