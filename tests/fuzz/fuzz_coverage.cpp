// tests/fuzz/fuzz_coverage.cpp — libFuzzer target for the coverage planner
// (planning/coverage_path.hpp, trapezoidal_profile.hpp, liquid_budget.hpp,
// sweep_spacing.hpp, cascade_setpoint.hpp).
//
// The first byte picks float or double and the entry point; the panel comes
// from Panel::from_centre or from_corners with fuzzed numbers, the options
// and the start from fuzz_input.hpp (ranged, IEEE specials, raw bits).
// Invariants:
//  - A rejected plan / liquid plan / profile leaves the callee and its outputs
//    byte for byte as they were (core/status.hpp).
//  - On kOk every sample (position, velocity, acceleration, yaw) is finite;
//    |v| <= the fastest speed asked and |a| <= max_accel (the profile is the
//    time-optimal one under exactly those bounds, trapezoidal_profile.hpp), so
//    positions between two samples move by at most v_max dt (a setpoint the
//    vehicle can follow); legs follow each other in time without gaps; the
//    valve windows are ordered, open before they close, and lie inside their
//    sweep leg (the valve is closed on turns, approach and exit), so inside
//    the plan's duration; sweep setpoints are standoff_m from the fitted plane
//    along its normal (the jet's geometry, coverage_path.hpp); the spacing is
//    at most the swath (every panel point within half a swath of a sweep).
//  - The liquid plan on kOk / kCapacityFull: fed sweeps' speeds inside
//    [v_min, v_max'] (L2), finite non-negative films, the release within the
//    budget (the tank cannot give more than it holds), a finite max film; and
//    its speeds plan a coverage path that again meets every invariant above.
//  - Rows (a PanelArray of up to 4 panels into a path for 3: fuzzed panels,
//    or one panel repeated with fuzzed in-plane offsets, a real row): on kOk
//    the spans partition the valve windows in time order, a sweep's windows
//    are disjoint (the valve shuts over every gap), each lies inside its sweep
//    leg, and every sample is finite and within the speed and acceleration
//    bounds; a rejection leaves the path as it was; an empty row is
//    kNotInitialized and more panels than MaxPanels kCapacityFull.
//  - Sweep spacing: a CV finite and >= 0; a maximal spacing in (0, 10] m whose
//    CV meets the target (the definition of the result).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <type_traits>

#include "fuzz/fuzz_input.hpp"
#include "pvcoat/geometry/panel.hpp"
#include "pvcoat/geometry/panel_array.hpp"
#include "pvcoat/payload/blowdown_model.hpp"
#include "pvcoat/payload/nozzle_layout.hpp"
#include "pvcoat/payload/spray_footprint.hpp"
#include "pvcoat/planning/cascade_setpoint.hpp"
#include "pvcoat/planning/coverage_path.hpp"
#include "pvcoat/planning/liquid_budget.hpp"
#include "pvcoat/planning/sweep_spacing.hpp"
#include "pvcoat/planning/trapezoidal_profile.hpp"

namespace {

using pvcoat::Status;
using pvcoat::fuzz::Input;
using pvcoat::fuzz::as;
using pvcoat::fuzz::num;
using pvcoat::fuzz::vec3;
using pvcoat::fuzz::eps;
using pvcoat::fuzz::finite;
using pvcoat::fuzz::Snapshot;
namespace pl = pvcoat::planning;

constexpr int kLegs = 48;  // small, so that kCapacityFull is reachable



template <typename Scalar>
pvcoat::geometry::Panel<Scalar> make_panel(Input& in) {
  using V = pvcoat::Vector3<Scalar>;
  pvcoat::geometry::Panel<Scalar> p;
  if (in.integer(0, 3) == 0) {
    std::array<V, 4> c;
    for (auto& x : c) x = vec3<Scalar>(in, -3.0, 3.0);
    (void)p.from_corners(c);
  } else {
    const double far = in.flag() ? 1e5 : 20.0;
    const V centre = vec3<Scalar>(in, -far, far);
    const Scalar w = num<Scalar>(in, 0.01, 3.0), l = num<Scalar>(in, 0.01, 4.0);
    const Scalar tilt = num<Scalar>(in, 0.0, 1.3), yaw = num<Scalar>(in, -3.2, 3.2);
    (void)p.from_centre(centre, w, l, tilt, yaw);
  }
  return p;
}

template <typename Scalar>
pl::CoverageOptions<Scalar> make_options(Input& in) {
  pl::CoverageOptions<Scalar> o;
  if (in.flag()) return o;  // the defaults
  o.swath_m = num<Scalar>(in, 0.01, 1.0);
  o.standoff_m = num<Scalar>(in, 0.05, 2.0);
  o.overrun_m = num<Scalar>(in, 0.0, 1.0);
  o.approach_height_m = num<Scalar>(in, 0.0, 2.0);
  o.exit_climb_m = num<Scalar>(in, 0.0, 2.0);
  o.sweep_speed_m_s = num<Scalar>(in, 0.01, 2.0);
  o.transit_speed_m_s = num<Scalar>(in, 0.01, 3.0);
  o.max_accel_m_s2 = num<Scalar>(in, 0.01, 5.0);
  o.open_lead_s = num<Scalar>(in, 0.0, 0.3);
  o.close_lead_s = num<Scalar>(in, 0.0, 0.3);
  o.yaw_rad = num<Scalar>(in, -4.0, 4.0);
  o.jet = in.flag() ? pl::JetDirection::kPanelNormal : pl::JetDirection::kWorldVertical;
  o.first_sweep = in.integer(-1, 40);
  o.sweep_limit = in.integer(-1, 40);
  return o;
}

/// Every invariant of a planned path (header comment). `speeds` are the
/// per-sweep cruise speeds used, or nullptr for opt.sweep_speed_m_s.
template <typename Scalar, int L>
void check_path(const pl::CoveragePath<Scalar, L>& path, const pvcoat::geometry::Panel<Scalar>& panel,
                const pvcoat::Vector3<Scalar>& start, const pl::CoverageOptions<Scalar>& opt, const Scalar* speeds,
                Input& in) {
  using V = pvcoat::Vector3<Scalar>;
  PVCOAT_FUZZ_CHECK(path.valid());
  const Scalar T = path.duration_s();
  PVCOAT_FUZZ_CHECK(finite(T) && T > Scalar(0));
  PVCOAT_FUZZ_CHECK(path.leg_count() >= 1 && path.leg_count() <= L);
  PVCOAT_FUZZ_CHECK(path.sweep_count() >= 1 && path.flown_sweep_count() >= 1);
  PVCOAT_FUZZ_CHECK(path.first_sweep() + path.flown_sweep_count() <= path.sweep_count());
  PVCOAT_FUZZ_CHECK(finite(path.sweep_spacing_m()) && path.sweep_spacing_m() > Scalar(0));
  PVCOAT_FUZZ_CHECK(path.sweep_spacing_m() <= opt.swath_m * (Scalar(1) + Scalar(1e-3)));
  // Fastest speed asked anywhere.
  Scalar v_max = std::max(opt.transit_speed_m_s, opt.sweep_speed_m_s);
  if (speeds != nullptr) {
    for (int k = path.first_sweep(); k < path.first_sweep() + path.flown_sweep_count(); ++k) {
      v_max = std::max(v_max, speeds[k]);
    }
  }
  const Scalar a_max = opt.max_accel_m_s2;
  const Scalar rel = Scalar(1) + Scalar(64) * eps<Scalar>();
  // Legs: contiguous in time, within their own bounds.
  Scalar t_end = Scalar(0);
  int sweeps_seen = 0;
  for (int i = 0; i < path.leg_count(); ++i) {
    const auto& leg = path.leg(i);
    PVCOAT_FUZZ_CHECK(leg.start_w.allFinite() && leg.dir_w.allFinite() && finite(leg.t0_s));
    PVCOAT_FUZZ_CHECK(std::abs(leg.dir_w.norm() - Scalar(1)) <= Scalar(16) * eps<Scalar>());
    PVCOAT_FUZZ_CHECK(std::abs(leg.t0_s - t_end) <= Scalar(64) * eps<Scalar>() * (T + Scalar(1)));
    const auto& pr = leg.profile;
    PVCOAT_FUZZ_CHECK(finite(pr.duration_s) && pr.duration_s > Scalar(0));
    PVCOAT_FUZZ_CHECK(pr.a_m_s2 <= a_max * rel);
    const Scalar asked = leg.kind == pl::LegKind::kSweep
                             ? (speeds != nullptr ? speeds[leg.sweep] : opt.sweep_speed_m_s)
                             : opt.transit_speed_m_s;
    PVCOAT_FUZZ_CHECK(pr.v_peak_m_s <= asked * rel);
    if (leg.kind == pl::LegKind::kSweep) ++sweeps_seen;
    t_end = leg.t0_s + pr.duration_s;
  }
  PVCOAT_FUZZ_CHECK(sweeps_seen == path.flown_sweep_count());
  PVCOAT_FUZZ_CHECK(std::abs(t_end - T) <= Scalar(64) * eps<Scalar>() * (T + Scalar(1)));
  // Valve windows: ordered, open < close, inside their sweep leg.
  Scalar prev_close = -std::numeric_limits<Scalar>::infinity();
  for (int k = 0; k < path.flown_sweep_count(); ++k) {
    const auto& w = path.valve_window(k);
    PVCOAT_FUZZ_CHECK(finite(w.open_cmd_s) && finite(w.close_cmd_s) && finite(w.flow_s) && finite(w.on_panel_m));
    PVCOAT_FUZZ_CHECK(w.open_cmd_s < w.close_cmd_s);
    PVCOAT_FUZZ_CHECK(w.open_cmd_s >= Scalar(0) && w.close_cmd_s <= T);
    PVCOAT_FUZZ_CHECK(w.open_cmd_s >= prev_close);
    PVCOAT_FUZZ_CHECK(w.flow_s >= Scalar(0) && w.on_panel_m > Scalar(0));
    PVCOAT_FUZZ_CHECK(w.sweep == path.first_sweep() + k);
    prev_close = w.close_cmd_s;
    // Half way through the window: valve open, on a sweep leg, standoff_m off the plane.
    const Scalar tm = Scalar(0.5) * (w.open_cmd_s + w.close_cmd_s);
    pl::CoverageSample<Scalar> s;
    PVCOAT_FUZZ_CHECK(path.sample(tm, s) == Status::kOk);
    PVCOAT_FUZZ_CHECK(s.valve_open && s.kind == pl::LegKind::kSweep);
    Scalar scale = Scalar(1);
    for (const auto& c : panel.corners_w()) scale = std::max(scale, c.cwiseAbs().maxCoeff());
    const Scalar d = panel.plane().signed_distance_m(s.p_w);
    PVCOAT_FUZZ_CHECK(std::abs(d - opt.standoff_m) <=
                      Scalar(1e3) * eps<Scalar>() * (scale + opt.standoff_m / panel.plane().normal_w.z()));
  }
  // Samples on a grid and at fuzzed times: finite, within the bounds, Lipschitz.
  const int n = 96;
  V p_prev = start;
  Scalar t_prev = -Scalar(1);
  Scalar pos_scale = start.cwiseAbs().maxCoeff() + Scalar(1);
  for (const auto& c : panel.corners_w()) pos_scale = std::max(pos_scale, c.cwiseAbs().maxCoeff());
  pos_scale += opt.approach_height_m + opt.exit_climb_m + opt.standoff_m / panel.plane().normal_w.z();
  for (int i = 0; i <= n + 8; ++i) {
    Scalar t = i <= n ? -Scalar(1) + (T + Scalar(2)) * static_cast<Scalar>(i) / static_cast<Scalar>(n)
                      : num<Scalar>(in, -1.0, static_cast<double>(T) + 1.0);
    pl::CoverageSample<Scalar> s;
    s.yaw_rad = Scalar(-7);
    const Snapshot<pl::CoverageSample<Scalar>> sb(s);
    const Status st = path.sample(t, s);
    if (!finite(t)) {
      PVCOAT_FUZZ_CHECK(st == Status::kNonFinite && sb.same(s));
      continue;
    }
    PVCOAT_FUZZ_CHECK(st == Status::kOk);
    PVCOAT_FUZZ_CHECK(s.p_w.allFinite() && s.v_w.allFinite() && s.a_w.allFinite());
    PVCOAT_FUZZ_CHECK(finite(s.yaw_rad) && finite(s.yaw_rate_rad_s));
    PVCOAT_FUZZ_CHECK(s.v_w.norm() <= v_max * (Scalar(1) + Scalar(1e-4)));
    PVCOAT_FUZZ_CHECK(s.a_w.norm() <= a_max * (Scalar(1) + Scalar(1e-4)));
    PVCOAT_FUZZ_CHECK(s.finished == (t >= T));
    PVCOAT_FUZZ_CHECK(s.leg >= 0 && s.leg < path.leg_count());
    if (s.valve_open) PVCOAT_FUZZ_CHECK(s.kind == pl::LegKind::kSweep);
    const auto sp = pl::to_position_setpoint(s);
    PVCOAT_FUZZ_CHECK(sp.p_w == s.p_w && sp.v_w == s.v_w && sp.a_w == s.a_w);
    if (i <= n) {
      if (t > t_prev) {
        PVCOAT_FUZZ_CHECK((s.p_w - p_prev).norm() <=
                          v_max * (t - t_prev) * (Scalar(1) + Scalar(1e-3)) + Scalar(1e3) * eps<Scalar>() * pos_scale);
      }
      p_prev = s.p_w;
      t_prev = t;
    }
  }
}

template <typename Scalar>
void coverage(Input& in) {
  using V = pvcoat::Vector3<Scalar>;
  using Path = pl::CoveragePath<Scalar, kLegs>;
  static Path path;  // large: static storage, as a flight stack would keep it
  path = Path{};
  const auto panel = make_panel<Scalar>(in);
  // A valid earlier plan, so that a rejection has something to keep.
  if (in.flag()) {
    pvcoat::geometry::Panel<Scalar> p0;
    PVCOAT_FUZZ_CHECK(p0.from_centre(V(0, 0, 0), Scalar(1), Scalar(1), Scalar(0.1)) == Status::kOk);
    pl::CoverageOptions<Scalar> o0;
    o0.swath_m = Scalar(0.2);
    PVCOAT_FUZZ_CHECK(path.plan(p0, V(0, 0, 1), o0) == Status::kOk);
  }
  const V start = panel.valid() ? V(panel.corners_w()[0] + vec3<Scalar>(in, -3.0, 3.0)) : vec3<Scalar>(in, -3.0, 3.0);
  const auto opt = make_options<Scalar>(in);
  std::array<Scalar, kLegs> speeds;
  const bool with_speeds = in.flag();
  const int n_speeds = with_speeds ? in.integer(0, kLegs) : 0;
  for (auto& v : speeds) v = with_speeds ? num<Scalar>(in, 0.01, 2.0) : Scalar(0);
  const Snapshot<Path> before(path);
  const Status s = path.plan(panel, start, opt, with_speeds ? speeds.data() : nullptr, n_speeds);
  if (s != Status::kOk) {
    PVCOAT_FUZZ_CHECK(before.same(path));
    if (!panel.valid()) PVCOAT_FUZZ_CHECK(s == Status::kNotInitialized);
    return;
  }
  check_path(path, panel, start, opt, with_speeds ? speeds.data() : nullptr, in);
}

template <typename Scalar>
void row(Input& in) {
  using V = pvcoat::Vector3<Scalar>;
  using Path = pl::CoveragePath<Scalar, kLegs, 3>;
  static Path path;
  path = Path{};
  pvcoat::geometry::PanelArray<Scalar, 4> panels;
  const auto first = make_panel<Scalar>(in);
  const int n = in.integer(0, 4);
  const bool copies = in.flag();
  for (int j = 0; j < n; ++j) {
    if (copies && first.valid()) {
      const auto& c = first.corners_w();
      const V off = Scalar(j) * (num<Scalar>(in, -3.0, 3.0) * (c[1] - c[0]) + num<Scalar>(in, -0.5, 0.5) * (c[3] - c[0]));
      std::array<V, 4> cj = c;
      for (auto& x : cj) x += off;
      (void)panels.add_from_corners(cj);
    } else {
      const auto p = make_panel<Scalar>(in);
      if (p.valid()) (void)panels.add(p);
    }
  }
  if (in.flag()) {  // a valid earlier plan, so that a rejection has something to keep
    pvcoat::geometry::Panel<Scalar> p0;
    PVCOAT_FUZZ_CHECK(p0.from_centre(V(0, 0, 0), Scalar(1), Scalar(1), Scalar(0.1)) == Status::kOk);
    pl::CoverageOptions<Scalar> o0;
    o0.swath_m = Scalar(0.2);
    PVCOAT_FUZZ_CHECK(path.plan(p0, V(0, 0, 1), o0) == Status::kOk);
  }
  const V start = first.valid() && in.flag() ? V(first.corners_w()[0] + vec3<Scalar>(in, -3.0, 3.0))
                                              : vec3<Scalar>(in, -5.0, 5.0);
  auto opt = make_options<Scalar>(in);
  if (in.flag()) opt.row_flatness_m = num<Scalar>(in, -0.1, 1.1);
  const Snapshot<Path> before(path);
  const Status s = path.plan(panels, start, opt);
  if (s != Status::kOk) {
    PVCOAT_FUZZ_CHECK(before.same(path));
    if (panels.panel_count() == 0) PVCOAT_FUZZ_CHECK(s == Status::kNotInitialized);
    if (panels.panel_count() > 3) PVCOAT_FUZZ_CHECK(s == Status::kCapacityFull);
    return;
  }
  PVCOAT_FUZZ_CHECK(panels.panel_count() >= 1 && panels.panel_count() <= 3);
  const Scalar T = path.duration_s();
  PVCOAT_FUZZ_CHECK(path.valid() && finite(T) && T > Scalar(0));
  PVCOAT_FUZZ_CHECK(path.flown_sweep_count() >= 1 && path.first_sweep() + path.flown_sweep_count() <= path.sweep_count());
  int next_window = 0;
  for (int k = 0; k < path.flown_sweep_count(); ++k) {
    const auto& sp = path.sweep_span(k);
    PVCOAT_FUZZ_CHECK(sp.sweep == path.first_sweep() + k && sp.first_window == next_window);
    PVCOAT_FUZZ_CHECK(sp.window_count >= 1 && sp.window_count <= panels.panel_count());
    Scalar on = Scalar(0);
    for (int m = sp.first_window; m < sp.first_window + sp.window_count; ++m) {
      const auto& w = path.valve_window(m);
      PVCOAT_FUZZ_CHECK(w.sweep == sp.sweep && finite(w.on_s_m) && w.on_s_m >= Scalar(0));
      PVCOAT_FUZZ_CHECK(finite(w.on_panel_m) && w.on_panel_m > Scalar(0) && finite(w.flow_s) && w.flow_s >= Scalar(0));
      PVCOAT_FUZZ_CHECK(w.open_cmd_s < w.close_cmd_s && w.open_cmd_s >= Scalar(0) && w.close_cmd_s <= T);
      if (m > 0) {  // shut between two crossings of one sweep, closed between sweeps
        const Scalar prev = path.valve_window(m - 1).close_cmd_s;
        PVCOAT_FUZZ_CHECK(m > sp.first_window ? w.open_cmd_s > prev : w.open_cmd_s >= prev);
      }
      pl::CoverageSample<Scalar> smp;
      PVCOAT_FUZZ_CHECK(path.sample(Scalar(0.5) * (w.open_cmd_s + w.close_cmd_s), smp) == Status::kOk);
      PVCOAT_FUZZ_CHECK(smp.valve_open && smp.kind == pl::LegKind::kSweep);
      on += w.on_panel_m;
    }
    PVCOAT_FUZZ_CHECK(std::abs(on - sp.on_panel_m) <= Scalar(64) * eps<Scalar>() * (sp.on_panel_m + Scalar(1)));
    next_window += sp.window_count;
  }
  PVCOAT_FUZZ_CHECK(next_window == path.valve_window_count());
  const Scalar v_max = std::max(opt.transit_speed_m_s, opt.sweep_speed_m_s), a_max = opt.max_accel_m_s2;
  for (int i = 0; i <= 64; ++i) {
    pl::CoverageSample<Scalar> smp;
    PVCOAT_FUZZ_CHECK(path.sample(T * static_cast<Scalar>(i) / Scalar(64), smp) == Status::kOk);
    PVCOAT_FUZZ_CHECK(smp.p_w.allFinite() && smp.v_w.allFinite() && smp.a_w.allFinite());
    PVCOAT_FUZZ_CHECK(smp.v_w.norm() <= v_max * (Scalar(1) + Scalar(1e-4)));
    PVCOAT_FUZZ_CHECK(smp.a_w.norm() <= a_max * (Scalar(1) + Scalar(1e-4)));
    if (smp.valve_open) PVCOAT_FUZZ_CHECK(smp.kind == pl::LegKind::kSweep);
  }
}

template <typename Scalar>
void liquid(Input& in) {
  using V = pvcoat::Vector3<Scalar>;
  using Path = pl::CoveragePath<Scalar, kLegs>;
  static Path path, replanned;
  path = Path{};
  const auto panel = make_panel<Scalar>(in);
  const V start = panel.valid() ? V(panel.corners_w()[0] + vec3<Scalar>(in, -3.0, 3.0)) : vec3<Scalar>(in, -3.0, 3.0);
  auto opt = make_options<Scalar>(in);
  const int first = opt.first_sweep;
  opt.first_sweep = 0;
  opt.sweep_limit = 0;
  if (path.plan(panel, start, opt) != Status::kOk) return;
  opt.first_sweep = first;
  pvcoat::payload::TankSpec<Scalar> tank;
  pvcoat::payload::BlowdownParams<Scalar> bp;
  if (in.flag()) {
    tank.initial_liquid_m3 = num<Scalar>(in, 0.0, 240e-6);
    tank.initial_gauge_pressure_pa = num<Scalar>(in, 0.0, 5e5);
    bp.cd_area_m2 = num<Scalar>(in, 1e-9, 1e-6);
    // n != 1 integrates by Simpson (200 times the closed form): rare, to keep the rate up.
    bp.polytropic_exponent = in.integer(0, 15) != 0 ? Scalar(1) : num<Scalar>(in, 1.0, 1.67);
  }
  pvcoat::payload::BlowdownModel<Scalar> model;
  if (model.configure(tank, bp) != Status::kOk) return;
  pl::ApplicationOptions<Scalar> app;
  app.policy = in.flag() ? pl::LiquidPolicy::kTargetFilm : pl::LiquidPolicy::kFitTank;
  if (in.flag()) {
    app.film_um = num<Scalar>(in, 1.0, 200.0);
    app.min_sweep_speed_m_s = num<Scalar>(in, 0.001, 0.5);
    app.max_sweep_speed_m_s = num<Scalar>(in, 0.1, 3.0);
    app.reserve_fraction = num<Scalar>(in, 0.0, 0.9);
    app.settle_s = num<Scalar>(in, 0.0, 2.0);
  }
  const Scalar liquid_m3 = num<Scalar>(in, 0.0, 240e-6);
  const Scalar flow_scale = in.flag() ? Scalar(1) : num<Scalar>(in, 0.1, 3.0);
  using Plan = pl::LiquidPlan<Scalar, kLegs>;
  static Plan lp;
  lp = Plan{};
  lp.max_film_um = Scalar(-7);
  const Snapshot<Plan> before(lp);
  const Status s = pl::plan_liquid(path, opt, model, liquid_m3, flow_scale, app, lp);
  if (s != Status::kOk && s != Status::kCapacityFull) {
    PVCOAT_FUZZ_CHECK(before.same(lp));
    return;
  }
  const int remaining = lp.sweeps - lp.first_sweep;
  PVCOAT_FUZZ_CHECK(lp.sweeps == path.sweep_count() && lp.first_sweep == opt.first_sweep);
  PVCOAT_FUZZ_CHECK(lp.sweeps_fed >= 0 && lp.sweeps_fed <= remaining);
  PVCOAT_FUZZ_CHECK((s == Status::kOk) == (lp.sweeps_fed == remaining));
  PVCOAT_FUZZ_CHECK(lp.speed_limited >= 0 && lp.speed_limited <= lp.sweeps_fed && lp.loads >= 0);
  PVCOAT_FUZZ_CHECK(finite(lp.planned_film_um) && finite(lp.max_film_um) && finite(lp.release_m3) &&
                    finite(lp.budget_m3) && finite(lp.max_speed_m_s) && finite(lp.max_flow_ratio) &&
                    finite(lp.min_flow_ratio));
  PVCOAT_FUZZ_CHECK(lp.max_film_um >= Scalar(0) && lp.planned_film_um >= Scalar(0) && lp.budget_m3 >= Scalar(0));
  PVCOAT_FUZZ_CHECK(lp.release_m3 >= Scalar(0) && lp.release_m3 <= lp.budget_m3 * (Scalar(1) + Scalar(1e-4)));
  PVCOAT_FUZZ_CHECK(lp.max_flow_ratio >= Scalar(0) && lp.min_flow_ratio >= Scalar(0));
  const Scalar v_max = lp.max_speed_m_s;
  PVCOAT_FUZZ_CHECK(v_max >= Scalar(1e-3) && v_max <= app.max_sweep_speed_m_s);
  const Scalar v_min = std::min(app.min_sweep_speed_m_s, v_max);
  for (int k = 0; k < lp.sweeps; ++k) {
    const Scalar v = lp.speed_m_s[static_cast<std::size_t>(k)];
    PVCOAT_FUZZ_CHECK(finite(v) && v >= v_min * (Scalar(1) - Scalar(1e-4)) && v <= v_max * (Scalar(1) + Scalar(1e-4)));
  }
  for (int k = lp.first_sweep; k < lp.first_sweep + lp.sweeps_fed; ++k) {
    const Scalar f = lp.film_um[static_cast<std::size_t>(k)];
    PVCOAT_FUZZ_CHECK(finite(f) && f >= Scalar(0));
  }
  // The speeds plan a path meeting every invariant (the mission's next step).
  opt.sweep_limit = s == Status::kOk ? 0 : lp.sweeps_fed;
  if (lp.sweeps_fed == 0) return;
  replanned = Path{};
  const Status s2 = replanned.plan(panel, start, opt, lp.speed_m_s.data(), kLegs);
  if (s2 == Status::kOk) check_path(replanned, panel, start, opt, lp.speed_m_s.data(), in);
}

template <typename Scalar>
void profile(Input& in) {
  pl::TrapezoidalProfile<Scalar> p;
  if (in.flag()) PVCOAT_FUZZ_CHECK(p.plan(Scalar(1), Scalar(1), Scalar(1)) == Status::kOk);
  const Scalar L = num<Scalar>(in, 0.0, 100.0), v = num<Scalar>(in, 1e-3, 10.0), a = num<Scalar>(in, 1e-3, 10.0);
  const Snapshot<pl::TrapezoidalProfile<Scalar>> before(p);
  if (p.plan(L, v, a) != Status::kOk) {
    PVCOAT_FUZZ_CHECK(before.same(p));
    return;
  }
  PVCOAT_FUZZ_CHECK(finite(p.duration_s) && p.duration_s >= Scalar(0));
  PVCOAT_FUZZ_CHECK(p.v_peak_m_s <= v * (Scalar(1) + Scalar(8) * eps<Scalar>()));
  // Rest to rest: s(T) = L; the time-optimal duration is at least L / v and 2 sqrt(L / a).
  Scalar s, sd, sdd;
  p.sample(p.duration_s, s, sd, sdd);
  // (up to rounding: a denormal length has a zero-duration profile)
  PVCOAT_FUZZ_CHECK(std::abs(s - L) <= Scalar(64) * eps<Scalar>() * L + std::numeric_limits<Scalar>::min() &&
                    sd == Scalar(0));
  PVCOAT_FUZZ_CHECK(p.duration_s * v >= L * (Scalar(1) - Scalar(1e-4)) - std::numeric_limits<Scalar>::min());
  const int n = 32;
  Scalar s_prev = Scalar(0);
  for (int i = 0; i <= n; ++i) {
    const Scalar t = p.duration_s * static_cast<Scalar>(i) / static_cast<Scalar>(n);
    p.sample(t, s, sd, sdd);
    PVCOAT_FUZZ_CHECK(finite(s) && finite(sd) && finite(sdd));
    PVCOAT_FUZZ_CHECK(sd >= -Scalar(64) * eps<Scalar>() * v && sd <= v * (Scalar(1) + Scalar(1e-4)));
    PVCOAT_FUZZ_CHECK(std::abs(sdd) <= a * (Scalar(1) + Scalar(1e-4)));
    PVCOAT_FUZZ_CHECK(s >= s_prev - Scalar(64) * eps<Scalar>() * (L + Scalar(1)));  // never backwards
    PVCOAT_FUZZ_CHECK(s <= L * (Scalar(1) + Scalar(64) * eps<Scalar>()) + Scalar(64) * eps<Scalar>());
    s_prev = s;
    const Scalar tb = p.time_at(s);
    PVCOAT_FUZZ_CHECK(finite(tb) && tb >= Scalar(0) && tb <= p.duration_s * (Scalar(1) + Scalar(64) * eps<Scalar>()));
  }
}

template <typename Scalar>
void spacing(Input& in) {
  pvcoat::payload::SprayFootprint<Scalar> fp;
  fp.sigma0_m = num<Scalar>(in, 0.0, 0.05);
  fp.growth = num<Scalar>(in, 0.0, 0.2);
  const Scalar h = num<Scalar>(in, 0.05, 2.0);
  pl::SweepSpacingOptions<Scalar> opt;
  opt.samples = in.integer(0, 40);  // the work is linear in it; 8 is the least accepted
  opt.spacing_tolerance_m = num<Scalar>(in, 0.0, 0.02);
  opt.cross_track_sigma_m = in.flag() ? Scalar(0) : num<Scalar>(in, 0.0, 0.05);
  if (in.flag()) {
    const Scalar ang = num<Scalar>(in, 0.0, 6.3);
    opt.cross_track_b = pvcoat::Vector2<Scalar>(std::cos(ang), std::sin(ang));
  }
  pvcoat::payload::NozzleBar<Scalar, 4> bar;
  (void)bar.configure(in.integer(1, 4), num<Scalar>(in, 0.005, 0.2));
  const bool use_bar = in.flag();
  const Scalar d = num<Scalar>(in, 0.005, 0.5);
  const auto cv = use_bar ? pl::cross_track_cv(fp, bar, h, d, opt)
                          : pl::cross_track_cv(fp, pvcoat::payload::SingleJet<Scalar>{}, h, d, opt);
  if (cv.ok()) PVCOAT_FUZZ_CHECK(finite(cv.value) && cv.value >= Scalar(0));
  const Scalar target = num<Scalar>(in, 0.01, 0.5);
  const auto best = use_bar ? pl::max_spacing_for_cv(fp, bar, h, target, opt)
                            : pl::max_spacing_for_cv(fp, pvcoat::payload::SingleJet<Scalar>{}, h, target, opt);
  if (!best.ok()) return;
  PVCOAT_FUZZ_CHECK(finite(best.value) && best.value > Scalar(0) && best.value <= Scalar(10));
  const auto at = use_bar ? pl::cross_track_cv(fp, bar, h, best.value, opt)
                          : pl::cross_track_cv(fp, pvcoat::payload::SingleJet<Scalar>{}, h, best.value, opt);
  PVCOAT_FUZZ_CHECK(at.ok() && finite(at.value));
  PVCOAT_FUZZ_CHECK(at.value <= target * (Scalar(1) + Scalar(1e-3)) + Scalar(1e-4));
}

template <typename Scalar>
void run(Input& in, int mode) {
  switch (mode) {
    case 0: coverage<Scalar>(in); break;
    case 1: row<Scalar>(in); break;
    case 2: liquid<Scalar>(in); break;
    case 3: profile<Scalar>(in); break;
    default: spacing<Scalar>(in); break;
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Input in(data, size);
  const int sel = in.integer(0, 9);
  if (sel < 5) {
    run<float>(in, sel);
  } else {
    run<double>(in, sel - 5);
  }
  return 0;
}
