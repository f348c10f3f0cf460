// pvcoat/planning/liquid_budget.hpp — sweep speeds that lay a target film on
// the panel while the tank blows down, and whether the tank suffices.
//
// Film. The liquid released over sweep k lands, ideally, on the strip the
// sweep owns: its length over the panel L_k times the sweep spacing d. The
// mean wet film it leaves is h_k = dV_k / (d L_k) (volume over area; 1 um of
// film is 1 ml per m^2). The sweep's flow time is the impact point's crossing
// time L_k / v_k at cruise speed v_k (the valve leads equal the valve's
// delays: planning/coverage_path.hpp). A constant film h asks for
// dV_k = h d L_k, and the flight side's blowdown model
// (payload/blowdown_model.hpp, (B3)) gives the open time that releases it
// from the tank's state before the sweep, tau_k = t(V_k -> V_k - dV_k) / s_q
// (s_q: the flight side's flow scale, 1 without one), so
//     v_k = L_k / tau_k,                                              (L1)
// which falls with the pressure: the film stays constant while the tank
// empties.
//
// Speed limits. v_k is kept within [v_min, v_max'] with
//     v_max' = min(v_max, v*),  v*^2 / (2 a_max) + v* t_settle = overrun:  (L2)
// a rest-to-rest sweep accelerates over v^2 / (2 a_max) from its start, and
// it must cruise before the impact point reaches the panel (the overrun
// away), or the film would vary where it is still accelerating; t_settle
// (ApplicationOptions::settle_s) more at cruise lets the vehicle, which
// overshoots the cruise speed when the planned acceleration stops (its tilt
// lags the attitude command), settle before the valve opens. v* is the
// positive root, a (sqrt(t_settle^2 + 2 overrun / a) - t_settle); t_settle = 0
// gives sqrt(2 a_max overrun). A sweep held
// to a limit releases what the model gives for L_k / v_limit instead, and
// its film differs from h (speed_limited counts those sweeps).
//
// Nozzle size. A sweep held to a limit lays another film than planned (a
// trend across the panel in sweep order while the pressure falls). With the
// flow scaled by r every sweep of a constant film releases the same volume
// from the same tank state, so its open time scales by 1 / r and its speed
// (L1) by r; no fed sweep is held when
//     v_min / min_k v_k <= r <= v_max' / max_k v_k,                 (L3)
// v_k the unheld speeds (L1) at the asked film over the sweeps one tank
// feeds at it: the nozzles to fit (a smaller orifice, fewer nozzles) before
// the plan can hold that film (with held sweeps, kFitTank may have thinned
// the planned film to what the tank feeds at the limit, or to nothing).
//
// Budget. The tank releases liquid down to its stall volume (B2); the
// fraction `reserve_fraction` of that is not planned (the model's error).
// Sweeps are fed in order while the cumulative release stays within the
// budget. The cumulative release after every sweep is nondecreasing in h
// (unclamped it is h sum d L_j; a clamped sweep releases R(V) over a fixed
// time, and C + R(V0 - C) has the derivative Phi' = Q(after) / Q(before) > 0,
// the flow map's), so the thickest film one load feeds over every sweep,
// max_film_um, is found by bisection.
//
// Policies:
//   kTargetFilm — h = film_um; kCapacityFull when a sweep is not fed. The
//     plan still says what would do: max_film_um (a thinner film, one load),
//     sweeps_fed (fewer sweeps: CoverageOptions::sweep_limit), loads (a plan
//     split into tank loads: after a refill, plan again with
//     CoverageOptions::first_sweep = sweeps_fed and a full tank).
//   kFitTank — h = min(film_um, max_film_um): the target film if the load
//     feeds it, else the thickest film it feeds over every sweep;
//     kCapacityFull only if the speed limits leave no film that fits.
//
// Sweeps before CoverageOptions::first_sweep count as done (a resumed plan).
// The geometry comes from a CoveragePath planned over the whole panel
// (first_sweep 0, no limit) with the same options. Called once per plan:
// about 100 passes over the N sweeps, each sweep one model evaluation, a
// closed form for the isothermal model (17 us for the paper's panel,
// benchmarks/README.md) but Simpson's rule over 200 panels for n != 1, about
// 200 times that: inside CoatingMission it runs in the control step that
// enters Approach. No allocation.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>

#include "pvcoat/core/finite.hpp"
#include "pvcoat/core/scalar.hpp"
#include "pvcoat/core/status.hpp"
#include "pvcoat/payload/blowdown_model.hpp"
#include "pvcoat/planning/coverage_path.hpp"

namespace pvcoat::planning {

enum class LiquidPolicy : std::uint8_t { kTargetFilm, kFitTank };

template <typename Scalar>
struct ApplicationOptions {
  LiquidPolicy policy = LiquidPolicy::kFitTank;
  /// Target mean wet film over the panel (um = ml/m^2), in (0, 1e4].
  Scalar film_um = Scalar(40);
  /// Sweep cruise speed limits (m/s), 1e-3 <= min < max <= 100.
  Scalar min_sweep_speed_m_s = Scalar(0.05);
  Scalar max_sweep_speed_m_s = Scalar(1.0);
  /// Share of the releasable liquid kept out of the plan, in [0, 0.9].
  Scalar reserve_fraction = Scalar(0.05);
  /// Time at cruise before the impact point reaches the panel (s), in
  /// [0, 10]: (L2). The cascade's default loops settle a speed overshoot in
  /// about 1 / (zeta wn) = 0.8 s (control/position_controller.hpp, xy).
  Scalar settle_s = Scalar(0);

  Status validate() const {
    const Scalar v[] = {film_um, min_sweep_speed_m_s, max_sweep_speed_m_s, reserve_fraction, settle_s};
    for (Scalar x : v) {
      if (!is_finite(x)) return Status::kNonFinite;
    }
    if (!(film_um > Scalar(0)) || !(film_um <= Scalar(1e4)) || !(min_sweep_speed_m_s >= Scalar(1e-3)) ||
        !(max_sweep_speed_m_s > min_sweep_speed_m_s) || !(max_sweep_speed_m_s <= Scalar(100)) ||
        !within(reserve_fraction, Scalar(0), Scalar(0.9)) || !within(settle_s, Scalar(0), Scalar(10)) ||
        (policy != LiquidPolicy::kTargetFilm && policy != LiquidPolicy::kFitTank)) {
      return Status::kInvalidParameter;
    }
    return Status::kOk;
  }
};

/// Speeds and budget of one plan; arrays indexed by the panel's sweep index.
template <typename Scalar, int MaxSweeps>
struct LiquidPlan {
  static constexpr std::size_t kCap = static_cast<std::size_t>(MaxSweeps);
  std::array<Scalar, kCap> speed_m_s{};  // cruise speed of each sweep
  std::array<Scalar, kCap> film_um{};    // mean film the model predicts on each fed sweep's strip
  int sweeps = 0;          // sweeps of the panel
  int first_sweep = 0;     // sweeps before it were already flown
  int sweeps_fed = 0;      // from first_sweep on, how many this load feeds (index first + fed is the resume point)
  int speed_limited = 0;   // fed sweeps held to a speed limit (film != film_um there)
  int loads = 0;           // loads the remaining sweeps need at film_um: this one, then full tanks; 0: a sweep needs more than a tank
  Scalar planned_film_um = Scalar(0);  // h the speeds follow
  Scalar max_film_um = Scalar(0);      // thickest film this load feeds over every remaining sweep (0: none)
  Scalar release_m3 = Scalar(0);       // liquid the fed sweeps release
  Scalar budget_m3 = Scalar(0);        // releasable liquid less the reserve
  Scalar max_speed_m_s = Scalar(0);    // v_max' of (L2)
  /// (L3): the nozzles' flow may be at most this many times the present one
  /// (min_flow_ratio: at least) for no sweep to be held to a speed limit at
  /// the ASKED film (ApplicationOptions::film_um), over the sweeps one tank
  /// feeds at it; 0 when it feeds none.
  Scalar max_flow_ratio = Scalar(0);
  Scalar min_flow_ratio = Scalar(0);
};

namespace detail {

/// (L3): the unheld speeds along the tank's course when every sweep releases
/// its share of film h (as it does once no sweep is held), over the sweeps
/// the budget feeds that way.
template <typename Scalar, int MaxLegs, int MaxPanels, int MaxSweeps>
void unheld_flow_ratios(const CoveragePath<Scalar, MaxLegs, MaxPanels>& path, const payload::BlowdownModel<Scalar>& model,
                        Scalar v0_m3, Scalar budget_m3, Scalar flow_scale, Scalar h_m, Scalar v_min, Scalar v_max,
                        int first, LiquidPlan<Scalar, MaxSweeps>& out) {
  const Scalar d = path.sweep_spacing_m();
  Scalar V = v0_m3, release = Scalar(0);
  Scalar v_hi = Scalar(0), v_lo = std::numeric_limits<Scalar>::infinity();
  for (int k = first; k < path.sweep_count(); ++k) {
    const Scalar L = path.sweep_span(k).on_panel_m;
    const Scalar dv = h_m * d * L;
    const Scalar t = model.open_time_between_s(V, V - dv);
    if (!(t > Scalar(0)) || !(release + dv <= budget_m3)) break;
    const Scalar v = L * flow_scale / t;
    v_hi = std::fmax(v_hi, v);
    v_lo = std::fmin(v_lo, v);
    release += dv;
    V -= dv;
  }
  const bool any = v_hi > Scalar(0);
  out.max_flow_ratio = any ? v_max / v_hi : Scalar(0);
  out.min_flow_ratio = any ? v_min / v_lo : Scalar(0);
}

/// One pass over the sweeps at film h from liquid V0 (L1), writing speeds and
/// films when `out` is given. Returns the sweeps fed; `release` their total.
template <typename Scalar, int MaxLegs, int MaxPanels, int MaxSweeps>
int feed_sweeps(const CoveragePath<Scalar, MaxLegs, MaxPanels>& path, const payload::BlowdownModel<Scalar>& model,
                Scalar v0_m3, Scalar budget_m3, Scalar flow_scale, Scalar h_m, Scalar v_min, Scalar v_max,
                int first, Scalar& release, int& limited, LiquidPlan<Scalar, MaxSweeps>* out) {
  const Scalar d = path.sweep_spacing_m();
  Scalar V = v0_m3;
  release = Scalar(0);
  limited = 0;
  int fed = 0;
  for (int k = first; k < path.sweep_count(); ++k) {
    const Scalar L = path.sweep_span(k).on_panel_m;
    const Scalar dv_target = h_m * d * L;
    const Scalar t_model = model.open_time_between_s(V, V - dv_target);
    if (!(t_model >= Scalar(0))) break;  // the film asks for liquid beyond the stall (B2)
    Scalar v = t_model > Scalar(0) ? L * flow_scale / t_model : v_max;
    Scalar dv = dv_target;
    bool clamp = false;
    if (!(t_model > Scalar(0)) || v > v_max) {
      v = v_max;
      clamp = true;
    } else if (v < v_min) {
      v = v_min;
      clamp = true;
    }
    if (clamp) {
      // A speed limit: the release over L / v from this state.
      const auto x1 = model.advance(model.state_at_liquid(V), flow_scale * L / v);
      dv = V - model.liquid_m3(x1);
    }
    if (!(dv > Scalar(0)) || !(release + dv <= budget_m3)) break;  // nothing left to release, or past the budget
    if (clamp) ++limited;
    release += dv;
    V -= dv;
    if (out != nullptr) {
      out->speed_m_s[static_cast<std::size_t>(k)] = v;
      out->film_um[static_cast<std::size_t>(k)] = Scalar(1e6) * dv / (d * L);
    }
    ++fed;
  }
  return fed;
}

}  // namespace detail

/// Speeds (L1) and budget for the sweeps of `path` from coverage.first_sweep
/// on, with `liquid_m3` in the tank now and the flow scale s_q (in [1e-3, 1e3];
/// 1 if the flight side has none). kNotInitialized for a path not planned over the
/// whole panel; kNonFinite / kInvalidParameter for bad inputs or options;
/// kOutOfRange when first_sweep is not a sweep of the path or (L2) leaves
/// below 1 mm/s (an overrun too short to reach a cruise); kCapacityFull as
/// the policies say. `out` is written on kOk and kCapacityFull (then it says
/// what would fit), untouched otherwise.
template <typename Scalar, int MaxLegs, int MaxPanels, int MaxSweeps>
Status plan_liquid(const CoveragePath<Scalar, MaxLegs, MaxPanels>& path, const CoverageOptions<Scalar>& coverage,
                   const payload::BlowdownModel<Scalar>& model, Scalar liquid_m3, Scalar flow_scale,
                   const ApplicationOptions<Scalar>& opt, LiquidPlan<Scalar, MaxSweeps>& out) {
  static_assert(MaxSweeps >= 1, "a liquid plan needs room for one sweep");
  if (!path.valid() || path.first_sweep() != 0 || path.flown_sweep_count() != path.sweep_count()) {
    return Status::kNotInitialized;
  }
  if (!is_finite(liquid_m3) || !is_finite(flow_scale)) return Status::kNonFinite;
  Status s = opt.validate();
  if (s != Status::kOk) return s;
  if ((s = coverage.validate()) != Status::kOk) return s;
  // s_q is a correction near 1: at 1e-308 the speeds L s_q / tau underflowed
  // to 0 and max_flow_ratio = v_max / 0 was inf behind kCapacityFull.
  if (!(liquid_m3 >= Scalar(0)) || !within(flow_scale, Scalar(1e-3), Scalar(1e3))) return Status::kInvalidParameter;
  if (path.sweep_count() > MaxSweeps) return Status::kCapacityFull;
  const int first = coverage.first_sweep;
  if (first >= path.sweep_count()) return Status::kOutOfRange;

  LiquidPlan<Scalar, MaxSweeps> p;
  p.sweeps = path.sweep_count();
  p.first_sweep = first;
  // (L2): cruise before the impact point reaches the panel.
  // (L2): the positive root of v^2 / (2 a) + v t = overrun.
  const Scalar a_max = coverage.max_accel_m_s2, t_settle = opt.settle_s;
  const Scalar v_cruise =
      t_settle > Scalar(0)
          ? a_max * (std::sqrt(t_settle * t_settle + Scalar(2) * coverage.overrun_m / a_max) - t_settle)
          : std::sqrt(Scalar(2) * a_max * coverage.overrun_m);
  const Scalar v_max = v_cruise < opt.max_sweep_speed_m_s ? v_cruise : opt.max_sweep_speed_m_s;
  const Scalar v_min = opt.min_sweep_speed_m_s < v_max ? opt.min_sweep_speed_m_s : v_max;
  if (!(v_max >= Scalar(1e-3))) return Status::kOutOfRange;  // no overrun to reach a cruise in
  p.max_speed_m_s = v_max;
  const Scalar v0 = model.liquid_m3(model.state_at_liquid(liquid_m3));
  const Scalar releasable = v0 - model.stall_liquid_m3();
  p.budget_m3 = releasable > Scalar(0) ? (Scalar(1) - opt.reserve_fraction) * releasable : Scalar(0);
  const int remaining = p.sweeps - first;

  auto fed_at = [&](Scalar h_m, Scalar& rel, int& lim) {
    return detail::feed_sweeps<Scalar, MaxLegs, MaxPanels, MaxSweeps>(path, model, v0, p.budget_m3, flow_scale, h_m, v_min,
                                                           v_max, first, rel, lim, nullptr);
  };
  // max_film_um: bisection on the largest h feeding every remaining sweep.
  Scalar area = Scalar(0);
  for (int k = first; k < p.sweeps; ++k) area += path.sweep_spacing_m() * path.sweep_span(k).on_panel_m;
  Scalar rel = Scalar(0);
  int lim = 0;
  Scalar h_lo = Scalar(0), h_hi = p.budget_m3 / area;
  if (fed_at(h_lo, rel, lim) < remaining) {
    p.max_film_um = Scalar(0);
  } else {
    for (int i = 0; i < 30 && fed_at(h_hi, rel, lim) >= remaining; ++i) {
      h_lo = h_hi;  // speed floors release less than the film asks: larger h may still fit
      h_hi *= Scalar(2);
    }
    for (int i = 0; i < 60 && h_hi - h_lo > ScalarTraits<Scalar>::kEpsilon * h_hi; ++i) {
      const Scalar mid = Scalar(0.5) * (h_lo + h_hi);
      if (fed_at(mid, rel, lim) >= remaining) h_lo = mid; else h_hi = mid;
    }
    p.max_film_um = Scalar(1e6) * h_lo;
  }

  const Scalar target_m = opt.film_um * Scalar(1e-6);
  p.planned_film_um =
      opt.policy == LiquidPolicy::kFitTank && p.max_film_um < opt.film_um ? p.max_film_um : opt.film_um;
  const Scalar h = p.planned_film_um * Scalar(1e-6);
  for (int k = 0; k < p.sweeps; ++k) p.speed_m_s[static_cast<std::size_t>(k)] = v_max;  // unfed: any valid speed
  p.sweeps_fed = detail::feed_sweeps<Scalar, MaxLegs, MaxPanels, MaxSweeps>(path, model, v0, p.budget_m3, flow_scale, h,
                                                                 v_min, v_max, first, p.release_m3,
                                                                 p.speed_limited, &p);
  detail::unheld_flow_ratios(path, model, v0, p.budget_m3, flow_scale, target_m, v_min, v_max, first, p);

  // Loads at the target film: this one, then full tanks from where it stops.
  const Scalar full = model.liquid_m3(model.initial_state());
  const Scalar full_budget = (Scalar(1) - opt.reserve_fraction) * (full - model.stall_liquid_m3());
  int at = first + detail::feed_sweeps<Scalar, MaxLegs, MaxPanels, MaxSweeps>(path, model, v0, p.budget_m3, flow_scale,
                                                                   target_m, v_min, v_max, first, rel, lim,
                                                                   nullptr);
  p.loads = 1;
  while (at < p.sweeps) {
    const int n = detail::feed_sweeps<Scalar, MaxLegs, MaxPanels, MaxSweeps>(path, model, full, full_budget, flow_scale,
                                                                  target_m, v_min, v_max, at, rel, lim, nullptr);
    if (n == 0) {
      p.loads = 0;
      break;
    }
    at += n;
    ++p.loads;
  }
  out = p;
  return p.sweeps_fed == remaining ? Status::kOk : Status::kCapacityFull;
}

}  // namespace pvcoat::planning
