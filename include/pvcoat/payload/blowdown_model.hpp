// pvcoat/payload/blowdown_model.hpp — liquid pushed out of a closed,
// pressurised tank by its own expanding gas ("blowdown").
//
// Orifice flow (ISO 5167-1:2003 eq. (1); velocity-of-approach factor 1 since
// the nozzle is far smaller than the tank):
//   Q = Cd A sqrt(2 dP / rho_fluid),  dP = p - p_amb                     (B1)
// The gas takes the volume the liquid leaves, u = V_c - V_l, and follows a
// polytropic law (Cengel & Boles, "Thermodynamics", Sec. 4-2):
//   p u^n = p_0 u_0^n,  n = 1 isothermal, n = 1.4 adiabatic air           (B2)
// so that du/dt = Q. Isothermal (n = 1) has a closed form, derived here:
// with beta = p_0 u_0 / p_amb (the gas volume at which the overpressure is
// gone) and kappa = Cd A sqrt(2 p_amb / rho),
//   du/dt = kappa sqrt(beta/u - 1);  u = beta sin^2(theta) gives
//   t(u) = (beta / kappa) [theta - sin(theta) cos(theta)] + const          (B3)
// Advancing u by an open time tau solves (B3) for u with a safeguarded Newton
// iteration on Delta u, written in difference form (sin(theta1 - theta0) and
// r1 - r0 with r = sqrt(u (beta - u))) so that short steps keep full relative
// precision in float. Loop-rate steps (tau q / u below ~1e-4) use the Taylor
// series of that same exact solution to tau^4, which equals it to the rounding
// of u and costs one sqrt instead of five. For n != 1 the pair (u, p) is integrated with fixed-step
// RK4 (du/dt = Q, dp/dt = -n p Q / u, the time derivative of (B2)), which needs
// no pow() per stage and is stable: the right-hand side is bounded and
// decreasing as the tank drains.
//
// Jet reaction (momentum flux of the jet, v_jet = sqrt(2 dP / rho), ideal
// nozzle): F = rho Q v_jet = 2 Cd A dP.                                    (B4)
#pragma once

#include <cmath>
#include <type_traits>

#include "pvcoat/core/scalar.hpp"
#include "pvcoat/core/status.hpp"
#include "pvcoat/payload/tank_spec.hpp"

namespace pvcoat::payload {

template <typename Scalar>
struct BlowdownParams {
  /// Discharge coefficient times orifice area (m^2). Default: a 0.6 mm jet
  /// orifice with the sharp-edged Cd = 0.62: 0.62 * pi * (0.3e-3)^2 = 1.75e-7.
  Scalar cd_area_m2 = Scalar(1.75e-7);
  /// n of (B2); 1 selects the closed form.
  Scalar polytropic_exponent = Scalar(1);
  /// Largest RK4 step (s) when n != 1, in [1e-6, 1] s; 10 ms keeps the RK4
  /// error far below the 1e-3 relative of the closed-form comparison in the
  /// tests. At most 1e5 steps are taken per advance() (bounded work), so open
  /// times beyond 1e5 max_step_s use longer steps.
  Scalar max_step_s = Scalar(0.01);

  Status validate() const {
    if (!std::isfinite(cd_area_m2) || !std::isfinite(polytropic_exponent) ||
        !std::isfinite(max_step_s)) {
      return Status::kNonFinite;
    }
    // Cd A in [1e-12, 1e-2] m^2 (a 1 um to an 11 cm orifice): beyond it the
    // flow Cd A sqrt(2 dP / rho) overflowed for a finite Cd A.
    if (!(cd_area_m2 >= Scalar(1e-12)) || !(cd_area_m2 <= Scalar(1e-2)) ||
        !(polytropic_exponent >= Scalar(1)) ||
        !(polytropic_exponent <= Scalar(1.67)) || !(max_step_s >= Scalar(1e-6)) ||
        !(max_step_s <= Scalar(1))) {
      return Status::kInvalidParameter;
    }
    return Status::kOk;
  }
};

/// Gas side of the tank: volume (m^3) and absolute pressure (Pa).
template <typename Scalar>
struct GasState {
  Scalar gas_m3 = Scalar(0);
  Scalar pressure_pa = Scalar(0);
};

template <typename Scalar>
class BlowdownModel {
 public:
  using State = GasState<Scalar>;

  BlowdownModel() { configure(TankSpec<Scalar>{}, BlowdownParams<Scalar>{}); }

  /// Validates and adopts both; unchanged on failure.
  Status configure(const TankSpec<Scalar>& tank, const BlowdownParams<Scalar>& params) {
    Status s = tank.validate();
    if (s != Status::kOk) return s;
    s = params.validate();
    if (s != Status::kOk) return s;
    tank_ = tank;
    params_ = params;
    isothermal_ = exactly_equal(params.polytropic_exponent, Scalar(1));
    vc_ = tank.container_volume_m3;
    u0_ = tank.initial_gas_m3();
    p0_ = tank.initial_gauge_pressure_pa + tank.ambient_pressure_pa;
    pa_ = tank.ambient_pressure_pa;
    kq_ = params.cd_area_m2 * std::sqrt(Scalar(2) / tank.fluid_density_kg_m3);
    // Gas volume at which p = p_amb (B2); the flow stops there or at V_c.
    const Scalar u_stall =
        u0_ * std::pow(p0_ / pa_, Scalar(1) / params.polytropic_exponent);
    u_end_ = u_stall < vc_ ? u_stall : vc_;
    beta_ = p0_ * u0_ / pa_;
    inv_beta_ = Scalar(1) / beta_;
    k2b_ = kq_ * kq_ * pa_ * beta_;  // kappa^2 beta
    kappa_ = kq_ * std::sqrt(pa_);
    return Status::kOk;
  }

  const TankSpec<Scalar>& tank() const { return tank_; }
  const BlowdownParams<Scalar>& params() const { return params_; }

  State initial_state() const { return State{u0_, p0_}; }
  /// The state holding `liquid_m3` of liquid, from the gas law (B2) and the fill.
  State state_at_liquid(Scalar liquid_m3) const {
    Scalar u = vc_ - liquid_m3;
    if (u < u0_) u = u0_;  // never more liquid than the fill
    if (u > vc_) u = vc_;
    return State{u, gas_pressure_pa(u)};
  }
  /// p(u) from (B2).
  Scalar gas_pressure_pa(Scalar gas_m3) const {
    if (isothermal_) return p0_ * (u0_ / gas_m3);
    return p0_ * std::pow(u0_ / gas_m3, params_.polytropic_exponent);
  }

  Scalar liquid_m3(const State& x) const { return held_liquid_m3(vc_ - x.gas_m3); }
  Scalar gauge_pressure_pa(const State& x) const { return x.pressure_pa - pa_; }
  /// Liquid still held when the overpressure is gone (m^3, (B2) at p = p_amb;
  /// 0 when the liquid runs out first): what the valve can never release.
  Scalar stall_liquid_m3() const { return held_liquid_m3(vc_ - u_end_); }
  /// True once the liquid is gone or the overpressure with it.
  bool exhausted(const State& x) const { return !(x.gas_m3 < u_end_); }
  bool empty(const State& x) const { return !(x.gas_m3 < vc_); }
  /// Liquid flow (m^3/s) with the valve open, (B1).
  Scalar flow_m3_s(const State& x) const {
    const Scalar dp = x.pressure_pa - pa_;
    if (!(dp > Scalar(0)) || empty(x)) return Scalar(0);
    return kq_ * std::sqrt(dp);
  }
  /// Reaction force of the jet (N) with the valve open, (B4).
  Scalar jet_force_n(const State& x) const {
    const Scalar dp = x.pressure_pa - pa_;
    if (!(dp > Scalar(0)) || empty(x)) return Scalar(0);
    return Scalar(2) * params_.cd_area_m2 * dp;
  }

  /// The state after the valve has been open for `open_s` more seconds.
  State advance(const State& x, Scalar open_s) const {
    if (!(open_s > Scalar(0)) || exhausted(x)) return x;
    return isothermal_ ? advance_isothermal(x, open_s) : advance_rk4(x, open_s);
  }

  /// Open time (s) that takes the isothermal tank from `liquid_from_m3` down to
  /// `liquid_to_m3` (B3); for n != 1 it integrates the same ODE in gas
  /// volume with Simpson's rule. Negative if the tank cannot get there; 0
  /// for no change.
  Scalar open_time_between_s(Scalar liquid_from_m3, Scalar liquid_to_m3) const {
    const Scalar ua = vc_ - liquid_from_m3;
    const Scalar ub = vc_ - liquid_to_m3;
    if (!(ub <= u_end_) || !(ua >= u0_) || !(ub >= ua)) return Scalar(-1);
    // No liquid to release takes no time; (B3) in difference form is 0 / 0 at
    // the stall volume (cos theta = 0 at u = beta), e.g. for an empty tank at
    // zero overpressure.
    if (!(ub > ua)) return Scalar(0);
    if (isothermal_) return (beta_ / kappa_) * g_iso(ua, ub - ua);
    // dt = du / Q(u), Simpson with 200 panels (offline use).
    const int n = 200;
    const Scalar h = (ub - ua) / Scalar(n);
    Scalar sum = Scalar(0);
    for (int i = 0; i <= n; ++i) {
      const Scalar u = ua + h * Scalar(i);
      const Scalar w = (i == 0 || i == n) ? Scalar(1) : (i % 2 ? Scalar(4) : Scalar(2));
      const Scalar q = kq_ * std::sqrt(gas_pressure_pa(u) - pa_);
      if (!(q > Scalar(0))) return Scalar(-1);
      sum += w / q;
    }
    return sum * h / Scalar(3);
  }

 private:
  /// Sines of theta = asin(sqrt(u / beta)) and its cosine, (B3).
  struct Angle {
    Scalar s, c;
  };
  Angle angle(Scalar u) const {
    const Scalar x = u * inv_beta_;
    return Angle{std::sqrt(x), std::sqrt(clamp_unit(Scalar(1) - x))};
  }
  /// asin for the small arguments of loop-rate steps: Taylor series to x^9,
  /// truncation 0.0224 x^11 < 2.3e-19 x below |x| = 0.02 (Abramowitz & Stegun 4.4.40).
  static Scalar asin_fast(Scalar x) {
    if (std::abs(x) < Scalar(0.02)) {
      const Scalar x2 = x * x;
      return x * (Scalar(1) + x2 * (Scalar(1) / Scalar(6) +
                                    x2 * (Scalar(3) / Scalar(40) +
                                          x2 * (Scalar(5) / Scalar(112) + x2 * Scalar(35) / Scalar(1152)))));
    }
    return std::asin(clamp_unit(x));
  }
  /// (B3) in units of beta / kappa: G(u + du) - G(u), in difference form, for
  /// the angle a0 of u and a1 of u + du.
  Scalar g_iso(Scalar u, Scalar du, const Angle& a0, const Angle& a1) const {
    const Scalar b = beta_, x = du * inv_beta_;
    // sin(theta1 - theta0) = s1 c0 - s0 c1 = (du / b) / (s1 c0 + s0 c1)
    const Scalar sin_dtheta = x / (a1.s * a0.c + a0.s * a1.c);
    // s1 c1 - s0 c0 = (r1 - r0) / b, r1 - r0 = du (b - u - u1) / (r0 + r1), r = b s c
    const Scalar dsc = x * (b - u - (u + du)) * inv_beta_ / (a0.s * a0.c + a1.s * a1.c);
    return asin_fast(sin_dtheta) - dsc;
  }
  Scalar g_iso(Scalar u, Scalar du) const { return g_iso(u, du, angle(u), angle(u + du)); }
  static Scalar clamp_unit(Scalar x) { return clamp(x, Scalar(0), Scalar(1)); }

  State advance_isothermal(const State& x, Scalar open_s) const {
    const Scalar u = x.gas_m3;
    // Loop-rate steps: the Taylor expansion of the exact solution of (B3) to
    // tau^4, from the identity q q' = -kappa^2 beta / (2 u^2) (so u'' = -A/2,
    // u''' = A q / u, u'''' = -A (A / (2u) + 3 q^2 / u^2), A = kappa^2 beta / u^2).
    // The first omitted term is ~ u (tau q / u)^5: below the rounding of u
    // when tau q / u < kSeriesRatio (double (eps/4)^(1/5) = 4.5e-4, float
    // 0.027; a 2 ms step at the paper's 240 kPa has 8e-5). The terms also go
    // as powers of A tau / q (tau over the time scale q / |u''| of the stall),
    // which must be as small: near the stall q -> 0, and with tau q / u small
    // alone the -A tau^2 / 4 term made du < 0 (liquid flowing back in, e.g.
    // 1e-6 Pa of overpressure; 1e-4 at 2 ms and 240 kPa).
    const Scalar dp = x.pressure_pa - pa_;
    if (dp > Scalar(0)) {
      const Scalar q = kq_ * std::sqrt(dp);
      const Scalar inv_u = Scalar(1) / u;
      const Scalar ratio = open_s * q * inv_u;
      const Scalar series_max = std::is_same<Scalar, float>::value ? Scalar(0.02) : Scalar(4e-4);
      const Scalar a = k2b_ * inv_u * inv_u;
      if (ratio < series_max && a * open_s < series_max * q) {
        const Scalar t2 = open_s * open_s;
        const Scalar du = q * open_s - Scalar(0.25) * a * t2 +
                          a * q * open_s * t2 * inv_u / Scalar(6) -
                          a * (Scalar(0.5) * a * inv_u + Scalar(3) * q * q * inv_u * inv_u) * t2 * t2 /
                              Scalar(24);
        const Scalar u1 = u + du;
        if (u1 < u_end_) return State{u1, gas_pressure_pa(u1)};
      }
    }
    const Scalar du_max = u_end_ - u;
    const Scalar target = kappa_ * open_s / beta_;
    const Angle a0 = angle(u);
    // Second-order Taylor guess du = q tau + q q' tau^2 / 2 with q = kappa c / s
    // and q q' = -kappa^2 beta / (2 u^2); one Newton step usually finishes (the
    // guess is off by ~(tau / T_empty)^3 of du at loop rate).
    const Scalar q0 = kappa_ * a0.c / a0.s;
    Scalar du = q0 * open_s - Scalar(0.25) * square(kappa_ * open_s / u) * beta_;
    if (!(du > Scalar(0))) du = Scalar(0.5) * q0 * open_s;
    Scalar lo = Scalar(0), hi = du_max;
    bool hi_checked = false;
    if (!(du < du_max)) du = Scalar(0.5) * du_max;
    const Scalar tol = std::sqrt(ScalarTraits<Scalar>::kEpsilon);
    for (int it = 0; it < 60; ++it) {
      const Angle a1 = angle(u + du);
      const Scalar r = g_iso(u, du, a0, a1) - target;
      if (r > Scalar(0)) {
        hi = du;
        hi_checked = true;
      } else {
        lo = du;
      }
      // dG/du = (1 / beta) sqrt(u1 / (beta - u1)) = s1 / (beta c1).
      const Scalar slope = a1.s * inv_beta_ / a1.c;
      if (exactly_equal(r, Scalar(0))) break;
      Scalar next = (a1.c > Scalar(0) && std::isfinite(slope)) ? du - r / slope : Scalar(-1);
      if (!(next >= lo && next <= hi)) {
        if (!hi_checked) {
          // Newton wants to run past the end: is the end reached within tau?
          if (!(g_iso(u, du_max) > target)) return State{u_end_, gas_pressure_pa(u_end_)};
          hi_checked = true;
        }
        next = Scalar(0.5) * (lo + hi);
      }
      const Scalar step = next - du;
      du = next;
      if (std::abs(step) <= tol * du || hi - lo <= ScalarTraits<Scalar>::kEpsilon * u) break;
    }
    const Scalar u1 = u + du;
    return State{u1, gas_pressure_pa(u1)};
  }

  State advance_rk4(const State& x, Scalar open_s) const {
    // The step count is bounded before the conversion: a clock jump (open
    // since t = 0, now Unix time 1.7e9 s) gives 1.7e11 steps, beyond any int.
    const Scalar steps = std::ceil(open_s / params_.max_step_s);
    const bool capped = steps > Scalar(100000);  // bounded work; only offline calls get here
    const int n = capped ? 100000 : (steps >= Scalar(1) ? static_cast<int>(steps) : 1);
    // With capped (long) steps one RK4 step can jump past the stall volume of
    // (B2), where the flow has stopped; the gas volume never exceeds u_end.
    const Scalar u_limit = capped ? u_end_ : vc_;
    const Scalar h = open_s / Scalar(n);
    const Scalar np = params_.polytropic_exponent;
    Scalar u = x.gas_m3, p = x.pressure_pa;
    const auto q = [&](Scalar pp) {
      const Scalar dp = pp - pa_;
      return dp > Scalar(0) ? kq_ * std::sqrt(dp) : Scalar(0);
    };
    for (int i = 0; i < n; ++i) {
      const Scalar q1 = q(p), dp1 = -np * p * q1 / u;
      const Scalar u2 = u + Scalar(0.5) * h * q1, p2 = p + Scalar(0.5) * h * dp1;
      const Scalar q2 = q(p2), dp2 = -np * p2 * q2 / u2;
      const Scalar u3 = u + Scalar(0.5) * h * q2, p3 = p + Scalar(0.5) * h * dp2;
      const Scalar q3 = q(p3), dp3 = -np * p3 * q3 / u3;
      const Scalar u4 = u + h * q3, p4 = p + h * dp3;
      const Scalar q4 = q(p4), dp4 = -np * p4 * q4 / u4;
      u += h / Scalar(6) * (q1 + Scalar(2) * (q2 + q3) + q4);
      p += h / Scalar(6) * (dp1 + Scalar(2) * (dp2 + dp3) + dp4);
      if (!(u < u_limit)) return State{u_limit, gas_pressure_pa(u_limit)};
      if (!(p > pa_)) return State{u, pa_};
    }
    return State{u, p};
  }

  TankSpec<Scalar> tank_{};
  BlowdownParams<Scalar> params_{};
  bool isothermal_ = true;
  Scalar vc_ = Scalar(0), u0_ = Scalar(0), p0_ = Scalar(0), pa_ = Scalar(0);
  Scalar kq_ = Scalar(0), u_end_ = Scalar(0), beta_ = Scalar(0), inv_beta_ = Scalar(0);
  Scalar kappa_ = Scalar(0), k2b_ = Scalar(0);
};

}  // namespace pvcoat::payload
