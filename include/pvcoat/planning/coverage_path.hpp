// pvcoat/planning/coverage_path.hpp — the coating flight over one panel or a
// row of panels: boustrophedon sweeps along the panel's short side (a row's
// axis), stepped along its long side (across the row), at a fixed distance
// from the fitted plane, with approach and exit legs, a trapezoidal speed
// profile per leg and the valve schedule.
//
// Paper Sec. III (Control): "a simple coverage trajectory based on the corner
// positions of the PV panel", "waypoints at a fixed distance from the fitted
// panel plane"; Sec. V-D / Fig. 11: sweeps along the short side (x), the long
// side coordinate (y) increases monotonically "to avoid recoating of
// previously coated areas", and on a sloped panel the height increases
// monotonically, i.e. the sweeps start at the lower edge.
//
// Geometry (world frame, z up). The panel's in-plane frame is u along the
// short side (sweep direction), v along the long side (step direction, uphill
// on a sloped panel), n its normal; (u, v, n) right-handed. With the long side
// L split into N = ceil(L / swath) strips of width L / N <= swath, sweep k
// runs along v_k = (k + 1/2) L / N, so every point of the panel is within half
// a strip, hence within half a swath, of a sweep line. A sweep runs across the
// panel's u-interval at v_k plus `overrun_m` at both ends, so the turns happen
// off the panel and the valve can open before the edge.
//
// Jet: the nozzle points down the body z axis and the vehicle flies nearly
// level, so the jet lands straight below it (JetDirection::kWorldVertical):
// the setpoint over the impact point q is q + (standoff / n_z) z_w, which is
// still `standoff_m` from the plane along its normal. kPanelNormal puts the
// setpoint at q + standoff n instead (a nozzle tilted with the panel).
//
// Rows (a geometry::PanelArray, or any Surface with several panels): the
// panels share one plane (its normal is the mean of theirs; every corner
// within row_flatness_m of it, else kDegenerate) and u is the principal axis
// of the panel centres in that plane, so one sweep line crosses the whole row.
// The strips span the union of the panels along v; each sweep flies from the
// first panel edge to the last plus the overrun, and the valve opens once per
// panel crossing (crossings that touch or overlap are merged) and is closed
// over every gap between panels; a gap too narrow for the two leads is
// kOutOfRange. A Panel alone is planned in its own frame as described above.
//
// Valve (paper Sec. II-B: a solenoid valve to the nozzle): the command opens
// `open_lead_s` before the impact point crosses onto the panel and closes
// `close_lead_s` before it leaves, so that the valve's opening delay and the
// jet's flight time (payload/valve_timer.hpp models the former) put liquid
// exactly over the panel. The valve is closed on every turn, approach and exit
// leg; a lead too long for the overrun is rejected (kOutOfRange).
//
// Timing: every leg is rest to rest (trapezoidal_profile.hpp), so velocity is
// continuous and zero at the corners and |a| <= a_max everywhere.
//
// Speed: one cruise speed for every sweep (sweep_speed_m_s), or one per
// sweep given to plan() (planning/liquid_budget.hpp makes them follow the
// tank's predicted flow, so the film stays constant while the pressure falls).
//
// Tank loads: first_sweep / sweep_limit plan only sweeps [first, first +
// limit) of the panel's N (same sweep lines, same indices), so that a plan
// split into tank loads resumes with the sweep after the last one flown.
//
// Accepted option ranges (kInvalidParameter outside; finite is checked first):
//   swath_m [1e-3, 10] m, standoff_m [1e-3, 100] m, overrun_m [0, 100] m,
//   approach_height_m and exit_climb_m [0, 1e3] m, speeds and max_accel
//   [1e-3, 100] (m/s, m/s^2), valve leads [0, 1] s, |yaw_rad| <= 1e4 rad,
//   first_sweep and sweep_limit >= 0 (0: to the last sweep), row_flatness_m
//   [0, 1] m; a first_sweep at or past the panel's last sweep is kOutOfRange.
// The number of sweeps is compared with MaxLegs in floating point, before any
// conversion to int (kCapacityFull). The start and the panel corners must lie
// within 1e5 m of the world origin per axis and every leg within the profile's
// 1e6 m (trapezoidal_profile.hpp), and the plan's duration T resolved to 1 ms
// by the Scalar (T eps <= 1e-3 s: 2.3 h in float); kOutOfRange otherwise.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <type_traits>

#include "pvcoat/core/finite.hpp"
#include "pvcoat/core/scalar.hpp"
#include "pvcoat/core/status.hpp"
#include "pvcoat/core/types.hpp"
#include "pvcoat/geometry/panel.hpp"
#include "pvcoat/geometry/surface.hpp"
#include "pvcoat/planning/trapezoidal_profile.hpp"

namespace pvcoat::planning {

enum class JetDirection : std::uint8_t { kWorldVertical, kPanelNormal };
enum class LegKind : std::uint8_t { kApproach, kSweep, kTurn, kExit };

template <typename Scalar>
struct CoverageOptions {
  Scalar swath_m = Scalar(0.07);        // paper Sec. V-D: 7 cm between sweeps
  Scalar standoff_m = Scalar(0.25);     // paper Sec. V-B: 25 cm reference height
  Scalar overrun_m = Scalar(0.15);      // sweep extension past each panel edge
  Scalar approach_height_m = Scalar(0.5);  // extra height of the approach transit over the first sweep start
  Scalar exit_climb_m = Scalar(0.5);    // vertical climb after the last sweep
  Scalar sweep_speed_m_s = Scalar(0.3);
  Scalar transit_speed_m_s = Scalar(0.5);
  Scalar max_accel_m_s2 = Scalar(1.0);
  Scalar open_lead_s = Scalar(0.05);
  Scalar close_lead_s = Scalar(0.05);
  Scalar yaw_rad = Scalar(0);           // constant heading along the path
  JetDirection jet = JetDirection::kWorldVertical;
  int first_sweep = 0;   // first sweep (of the whole panel's) this plan flies
  int sweep_limit = 0;   // at most this many sweeps; 0: all from first_sweep
  // A row's largest corner distance from the panels' common plane (m): rows
  // are flown at one standoff, so a step between panels beyond this is refused.
  Scalar row_flatness_m = Scalar(0.03);

  Status validate() const {
    const Scalar v[] = {swath_m, standoff_m, overrun_m, approach_height_m, exit_climb_m,
                        sweep_speed_m_s, transit_speed_m_s, max_accel_m_s2, open_lead_s,
                        close_lead_s, yaw_rad, row_flatness_m};
    for (Scalar x : v) {
      if (!is_finite(x)) return Status::kNonFinite;
    }
    if (!(swath_m > Scalar(0)) || !(standoff_m > Scalar(0)) || overrun_m < Scalar(0) ||
        approach_height_m < Scalar(0) || exit_climb_m < Scalar(0) || !(sweep_speed_m_s > Scalar(0)) ||
        !(transit_speed_m_s > Scalar(0)) || !(max_accel_m_s2 > Scalar(0)) || open_lead_s < Scalar(0) ||
        close_lead_s < Scalar(0) || open_lead_s > Scalar(1) || close_lead_s > Scalar(1) ||
        first_sweep < 0 || sweep_limit < 0) {
      return Status::kInvalidParameter;
    }
    // Physical ranges of the header comment.
    if (!within(swath_m, Scalar(1e-3), Scalar(10)) || !within(standoff_m, Scalar(1e-3), Scalar(100)) ||
        !(overrun_m <= Scalar(100)) || !(approach_height_m <= Scalar(1e3)) ||
        !(exit_climb_m <= Scalar(1e3)) || !within(sweep_speed_m_s, Scalar(1e-3), Scalar(100)) ||
        !within(transit_speed_m_s, Scalar(1e-3), Scalar(100)) ||
        !within(max_accel_m_s2, Scalar(1e-3), Scalar(100)) || !within(yaw_rad, Scalar(1e4)) ||
        !within(row_flatness_m, Scalar(0), Scalar(1))) {
      return Status::kInvalidParameter;
    }
    return Status::kOk;
  }
};

template <typename Scalar>
struct Leg {
  Vector3<Scalar> start_w = Vector3<Scalar>::Zero();
  Vector3<Scalar> dir_w = Vector3<Scalar>::UnitX();  // unit
  TrapezoidalProfile<Scalar> profile{};
  Scalar t0_s = Scalar(0);
  LegKind kind = LegKind::kApproach;
  int sweep = -1;  // sweep index for kSweep legs
};

/// A valve command interval [open_cmd_s, close_cmd_s) for one panel crossing
/// of a sweep, and what the liquid budget needs of it.
template <typename Scalar>
struct ValveWindow {
  Scalar open_cmd_s = Scalar(0);
  Scalar close_cmd_s = Scalar(0);
  /// Time the impact point takes to cross the panel (s): the valve's flow
  /// time when the leads equal its opening and closing delays.
  Scalar flow_s = Scalar(0);
  Scalar on_panel_m = Scalar(0);  // length of the sweep line over the panel
  Scalar on_s_m = Scalar(0);      // arc length along the sweep leg where the crossing starts
  int sweep = 0;                  // index among the panel's sweeps
};

/// One flown sweep: its index and its panel crossings (valve windows
/// [first_window, first_window + window_count)).
template <typename Scalar>
struct SweepSpan {
  int sweep = 0;
  int first_window = 0;
  int window_count = 0;
  Scalar on_panel_m = Scalar(0);  // sum of the crossings' lengths (m)
};

/// What the controller and the valve get at time t.
template <typename Scalar>
struct CoverageSample {
  Vector3<Scalar> p_w = Vector3<Scalar>::Zero();
  Vector3<Scalar> v_w = Vector3<Scalar>::Zero();
  Vector3<Scalar> a_w = Vector3<Scalar>::Zero();
  Scalar yaw_rad = Scalar(0);
  Scalar yaw_rate_rad_s = Scalar(0);
  bool valve_open = false;
  bool finished = false;   // t at or past the end (holding the exit point)
  int leg = 0;
  LegKind kind = LegKind::kApproach;
};

template <typename Scalar, int MaxLegs = 256, int MaxPanels = 8>
class CoveragePath {
  static_assert(MaxLegs >= 4, "a coverage path needs room for approach, one sweep and exit");
  static_assert(MaxPanels >= 1, "a coverage path needs room for one panel");
  static constexpr std::size_t kCap = static_cast<std::size_t>(MaxLegs);
  static constexpr Scalar kMaxCoordinate = Scalar(1e5);  // m, per axis

 public:
  using Sample = CoverageSample<Scalar>;

  /// Plans the coverage of `surface` (a Panel, or a PanelArray row of up to
  /// MaxPanels) starting from start_w. kNotInitialized for a surface without
  /// panels or with an invalid one; kNonFinite; kInvalidParameter for bad
  /// options; kCapacityFull when the sweeps need more than MaxLegs legs or
  /// valve windows, or the surface has more than MaxPanels panels;
  /// kOutOfRange when a valve lead does not fit in the overrun or in a gap, a
  /// point lies outside the ranges of the header comment or first_sweep is
  /// past the last sweep; kDegenerate when a sweep is too short to fly, a
  /// sweep line crosses no panel, or a row's panels are farther than
  /// row_flatness_m from their common plane. sweep_speeds_m_s, when given,
  /// holds n_speeds >= sweep_count() cruise speeds indexed by the sweep index
  /// (each in [1e-3, 100] m/s; kInvalidParameter if too few or out of range,
  /// kNonFinite). The previous plan is kept on failure.
  template <typename SurfaceT>
  Status plan(const SurfaceT& surface, const Vector3<Scalar>& start_w, const CoverageOptions<Scalar>& opt,
              const Scalar* sweep_speeds_m_s = nullptr, int n_speeds = 0) {
    static_assert(geometry::is_surface_v<SurfaceT>, "CoveragePath::plan takes a Surface (geometry/surface.hpp)");
    static_assert(std::is_same<typename SurfaceT::Scalar, Scalar>::value,
                  "the surface's Scalar must be the path's Scalar");
    const int n_panels = surface.panel_count();
    if (n_panels < 1) return Status::kNotInitialized;
    if (n_panels > MaxPanels) return Status::kCapacityFull;
    for (int j = 0; j < n_panels; ++j) {
      if (!surface.panel(j).valid()) return Status::kNotInitialized;
    }
    if (!all_finite(start_w)) return Status::kNonFinite;
    const Status os = opt.validate();
    if (os != Status::kOk) return os;
    if (!all_within(start_w, kMaxCoordinate)) return Status::kOutOfRange;
    for (int j = 0; j < n_panels; ++j) {
      for (const auto& corner : surface.panel(j).corners_w()) {
        if (!all_within(corner, kMaxCoordinate)) return Status::kOutOfRange;
      }
    }

    Vector3<Scalar> n, u, origin;
    if (n_panels == 1) {
      const auto& c = surface.panel(0).corners_w();
      n = surface.panel(0).plane().normal_w;
      u = short_side(c);
      origin = Scalar(0.25) * (c[0] + c[1] + c[2] + c[3]);
    } else {
      const Status rs = row_frame(surface, opt.row_flatness_m, n, u, origin);
      if (rs != Status::kOk) return rs;
    }
    u = (u - n * n.dot(u)).normalized();
    Vector3<Scalar> v = n.cross(u);
    std::array<std::array<Vector2<Scalar>, 4>, static_cast<std::size_t>(MaxPanels)> quads;
    auto to_uv = [&](const Vector3<Scalar>& p) {
      return Vector2<Scalar>((p - origin).dot(u), (p - origin).dot(v));
    };
    for (int j = 0; j < n_panels; ++j) {
      const auto& c = surface.panel(j).corners_w();
      for (std::size_t k = 0; k < 4; ++k) quads[idx(j)][k] = to_uv(c[k]);
    }
    Scalar v_lo = quads[0][0].y(), v_hi = quads[0][0].y();
    for (int j = 0; j < n_panels; ++j) {
      for (const auto& x : quads[idx(j)]) {
        v_lo = x.y() < v_lo ? x.y() : v_lo;
        v_hi = x.y() > v_hi ? x.y() : v_hi;
      }
    }
    // Step uphill (paper Fig. 11); on a level panel away from the start.
    const Scalar rise = v.z() * (v_hi - v_lo);
    const bool flip_v = std::abs(rise) > Scalar(0.01) ? rise < Scalar(0)
                                                      : to_uv(start_w).y() > Scalar(0.5) * (v_lo + v_hi);
    if (flip_v) {  // rotate the frame by 180 deg about n: (u, v) -> (-u, -v)
      u = -u;
      v = -v;
      for (int j = 0; j < n_panels; ++j) {
        for (auto& x : quads[idx(j)]) x = -x;
      }
      const Scalar t = v_lo;
      v_lo = -v_hi;
      v_hi = -t;
    }
    const Scalar length = v_hi - v_lo;
    const Scalar sweeps_needed = std::ceil(length / opt.swath_m - Scalar(1e-4));
    // Legs: up to 2 approach, n sweeps, n - 1 turns, 1 exit. Compared before
    // the conversion: the count may exceed any int (or be NaN).
    if (!(Scalar(2) * sweeps_needed + Scalar(2) <= Scalar(MaxLegs))) return Status::kCapacityFull;
    const int n_sweeps_needed = static_cast<int>(sweeps_needed);
    const int n_sweeps = n_sweeps_needed > 1 ? n_sweeps_needed : 1;
    const Scalar spacing = length / static_cast<Scalar>(n_sweeps);
    if (opt.first_sweep >= n_sweeps) return Status::kOutOfRange;
    const int first = opt.first_sweep;
    const int end = opt.sweep_limit > 0 && opt.sweep_limit < n_sweeps - first ? first + opt.sweep_limit : n_sweeps;
    if (sweep_speeds_m_s != nullptr) {
      if (n_speeds < n_sweeps) return Status::kInvalidParameter;
      for (int k = first; k < end; ++k) {
        const Scalar vk = sweep_speeds_m_s[k];
        if (!is_finite(vk)) return Status::kNonFinite;
        if (!within(vk, Scalar(1e-3), Scalar(100))) return Status::kInvalidParameter;
      }
    }

    const Scalar lift = opt.jet == JetDirection::kWorldVertical ? opt.standoff_m / n.z() : opt.standoff_m;
    const Vector3<Scalar> offset =
        opt.jet == JetDirection::kWorldVertical ? Vector3<Scalar>(lift * Vector3<Scalar>::UnitZ())
                                                : Vector3<Scalar>(lift * n);
    auto setpoint_at = [&](Scalar uu, Scalar vv) -> Vector3<Scalar> {
      return origin + uu * u + vv * v + offset;
    };
    // The first sweep starts at the u end nearer the start.
    bool forward = to_uv(start_w).x() <= Scalar(0);

    std::array<Leg<Scalar>, kCap> legs;
    std::array<ValveWindow<Scalar>, kCap> valve;
    std::array<SweepSpan<Scalar>, kCap> spans;
    int nl = 0, nv = 0, ns = 0;
    Scalar t = Scalar(0);
    Status st = Status::kOk;
    // Returns false when the leg is too short to fly (and was skipped).
    auto add_leg = [&](const Vector3<Scalar>& a, const Vector3<Scalar>& b, LegKind kind, int sweep,
                       Scalar vmax) {
      const Vector3<Scalar> d = b - a;
      const Scalar len = d.norm();
      if (!(len > Scalar(1e-6))) return false;  // nothing to fly
      Leg<Scalar>& leg = legs[static_cast<std::size_t>(nl++)];
      leg.start_w = a;
      leg.dir_w = d / len;
      leg.kind = kind;
      leg.sweep = sweep;
      leg.t0_s = t;
      const Status ps = leg.profile.plan(len, vmax, opt.max_accel_m_s2);
      if (ps != Status::kOk) st = ps;
      t += leg.profile.duration_s;
      return true;
    };

    Vector3<Scalar> prev = start_w;
    const Scalar vt = opt.transit_speed_m_s;
    for (int k = first; k < end; ++k) {
      const Scalar vk = v_lo + (static_cast<Scalar>(k) + Scalar(0.5)) * spacing;
      // The panels' u-intervals on this sweep line, in increasing u, merged
      // where they overlap (liquid lands once where footprints overlap).
      std::array<Vector2<Scalar>, static_cast<std::size_t>(MaxPanels)> iv;
      int n_iv = 0;
      for (int j = 0; j < n_panels; ++j) {
        Scalar lo = Scalar(0), hi = Scalar(0);
        if (!interval_at(quads[idx(j)], vk, lo, hi)) continue;
        int m = n_iv++;
        for (; m > 0 && iv[idx(m - 1)].x() > lo; --m) iv[idx(m)] = iv[idx(m - 1)];
        iv[idx(m)] = Vector2<Scalar>(lo, hi);
      }
      if (n_iv == 0) return Status::kDegenerate;
      int n_merged = 1;
      for (int m = 1; m < n_iv; ++m) {
        Vector2<Scalar>& last = iv[idx(n_merged - 1)];
        if (iv[idx(m)].x() <= last.y()) {
          last.y() = iv[idx(m)].y() > last.y() ? iv[idx(m)].y() : last.y();
        } else {
          iv[idx(n_merged++)] = iv[idx(m)];
        }
      }
      const Scalar u_lo = iv[0].x(), u_hi = iv[idx(n_merged - 1)].y();
      const Scalar ua = forward ? u_lo - opt.overrun_m : u_hi + opt.overrun_m;
      const Scalar ub = forward ? u_hi + opt.overrun_m : u_lo - opt.overrun_m;
      const Vector3<Scalar> a = setpoint_at(ua, vk), b = setpoint_at(ub, vk);
      if (k == first) {
        const Vector3<Scalar> above = a + opt.approach_height_m * Vector3<Scalar>::UnitZ();
        (void)add_leg(prev, above, LegKind::kApproach, -1, vt);
        (void)add_leg(above, a, LegKind::kApproach, -1, vt);
      } else {
        (void)add_leg(prev, a, LegKind::kTurn, -1, vt);
      }
      // A sweep lost to rounding (panel coordinates far from the origin) would
      // leave the panel uncoated and the valve window without a leg.
      const Scalar vs = sweep_speeds_m_s != nullptr ? sweep_speeds_m_s[k] : opt.sweep_speed_m_s;
      if (!add_leg(a, b, LegKind::kSweep, k, vs)) return Status::kDegenerate;
      if (st != Status::kOk) return st;
      const Leg<Scalar>& sw = legs[static_cast<std::size_t>(nl - 1)];
      SweepSpan<Scalar> span;
      span.sweep = k;
      span.first_window = nv;
      for (int m = 0; m < n_merged; ++m) {
        // Panel crossings in flight order; arc lengths where the impact point
        // crosses onto and off each one.
        const Vector2<Scalar>& x = iv[idx(forward ? m : n_merged - 1 - m)];
        const Scalar s_on = opt.overrun_m + (forward ? x.x() - u_lo : u_hi - x.y());
        const Scalar s_off = s_on + (x.y() - x.x());
        if (nv >= MaxLegs) return Status::kCapacityFull;
        ValveWindow<Scalar> w;
        w.open_cmd_s = sw.t0_s + sw.profile.time_at(s_on) - opt.open_lead_s;
        w.close_cmd_s = sw.t0_s + sw.profile.time_at(s_off) - opt.close_lead_s;
        w.flow_s = sw.profile.time_at(s_off) - sw.profile.time_at(s_on);
        w.on_panel_m = x.y() - x.x();
        w.on_s_m = s_on;
        w.sweep = k;
        // The valve must close over every gap (kOutOfRange when the leads
        // make it reopen before it has closed).
        const Scalar t_min = m == 0 ? sw.t0_s : valve[idx(nv - 1)].close_cmd_s;
        if (!(w.open_cmd_s >= t_min) || w.close_cmd_s > sw.t0_s + sw.profile.duration_s ||
            !(w.close_cmd_s > w.open_cmd_s) || (m > 0 && !(w.open_cmd_s > t_min))) {
          return Status::kOutOfRange;
        }
        valve[idx(nv++)] = w;
        span.on_panel_m = m == 0 ? w.on_panel_m : span.on_panel_m + w.on_panel_m;
      }
      span.window_count = n_merged;
      spans[idx(ns++)] = span;
      prev = b;
      forward = !forward;
    }
    (void)add_leg(prev, prev + opt.exit_climb_m * Vector3<Scalar>::UnitZ(), LegKind::kExit, -1, vt);
    if (st != Status::kOk) return st;
    if (nl == 0) return Status::kDegenerate;
    // Times are Scalars: past T eps = 1 ms the valve windows would be timed
    // coarser than the solenoid switches (float: plans longer than 2.3 h).
    if (!(t * std::numeric_limits<Scalar>::epsilon() <= Scalar(1e-3))) return Status::kOutOfRange;

    legs_ = legs;
    valve_ = valve;
    spans_ = spans;
    n_legs_ = nl;
    n_valve_ = nv;
    n_spans_ = ns;
    n_sweeps_ = n_sweeps;
    first_sweep_ = first;
    spacing_m_ = spacing;
    duration_s_ = t;
    u_w_ = u;
    v_w_ = v;
    end_w_ = prev + opt.exit_climb_m * Vector3<Scalar>::UnitZ();
    start_w_ = start_w;
    yaw_rad_ = opt.yaw_rad;
    valid_ = true;
    return Status::kOk;
  }

  /// Setpoint and valve state at t (s from the path start). Before 0 the start
  /// point, after the end the exit point (finished). kNotInitialized before a
  /// plan, kNonFinite for a bad t; `out` is written only on kOk.
  Status sample(Scalar t_s, Sample& out) const {
    if (!valid_) return Status::kNotInitialized;
    if (!is_finite(t_s)) return Status::kNonFinite;
    Sample smp;
    smp.yaw_rad = yaw_rad_;
    if (t_s <= Scalar(0)) {
      smp.p_w = start_w_;
      smp.kind = legs_[0].kind;
      out = smp;
      return Status::kOk;
    }
    if (t_s >= duration_s_) {
      smp.p_w = end_w_;
      smp.finished = true;
      smp.leg = n_legs_ - 1;
      smp.kind = LegKind::kExit;
      out = smp;
      return Status::kOk;
    }
    // Last leg with t0 <= t (binary search).
    int lo = 0, hi = n_legs_ - 1;
    while (lo < hi) {
      const int mid = (lo + hi + 1) / 2;
      if (legs_[idx(mid)].t0_s <= t_s) lo = mid; else hi = mid - 1;
    }
    const Leg<Scalar>& leg = legs_[idx(lo)];
    Scalar s, sd, sdd;
    leg.profile.sample(t_s - leg.t0_s, s, sd, sdd);
    smp.p_w = leg.start_w + s * leg.dir_w;
    smp.v_w = sd * leg.dir_w;
    smp.a_w = sdd * leg.dir_w;
    smp.leg = lo;
    smp.kind = leg.kind;
    smp.valve_open = valve_open(t_s);
    out = smp;
    return Status::kOk;
  }

  /// Commanded valve state at t: inside one of the sweep windows.
  bool valve_open(Scalar t_s) const {
    int lo = 0, hi = n_valve_ - 1;
    if (hi < 0 || !(t_s >= valve_[0].open_cmd_s)) return false;
    while (lo < hi) {
      const int mid = (lo + hi + 1) / 2;
      if (valve_[idx(mid)].open_cmd_s <= t_s) lo = mid; else hi = mid - 1;
    }
    return t_s < valve_[idx(lo)].close_cmd_s;
  }

  bool valid() const { return valid_; }
  Scalar duration_s() const { return duration_s_; }
  int leg_count() const { return n_legs_; }
  const Leg<Scalar>& leg(int i) const { return legs_[idx(i)]; }
  /// Sweeps of the whole panel; this plan flies flown_sweep_count() of them
  /// from first_sweep() (all unless the options limit it).
  int sweep_count() const { return n_sweeps_; }
  int first_sweep() const { return first_sweep_; }
  int flown_sweep_count() const { return n_spans_; }
  /// Distance between neighbouring sweep lines (m), <= the swath.
  Scalar sweep_spacing_m() const { return spacing_m_; }
  /// The k-th flown sweep's panel crossings, k in [0, flown_sweep_count()).
  const SweepSpan<Scalar>& sweep_span(int k) const { return spans_[idx(k)]; }
  /// Valve windows in time order, one per panel crossing of each flown sweep
  /// (one per sweep over a single panel), k in [0, valve_window_count()).
  int valve_window_count() const { return n_valve_; }
  const ValveWindow<Scalar>& valve_window(int k) const { return valve_[idx(k)]; }
  /// In-plane unit axes: sweep direction (short side) and step direction (long side).
  const Vector3<Scalar>& sweep_axis_w() const { return u_w_; }
  const Vector3<Scalar>& step_axis_w() const { return v_w_; }
  /// Time at which the approach legs end (the first sweep starts).
  Scalar approach_end_s() const {
    for (int i = 0; i < n_legs_; ++i) {
      if (legs_[idx(i)].kind != LegKind::kApproach) return legs_[idx(i)].t0_s;
    }
    return duration_s_;
  }

 private:
  static constexpr std::size_t idx(int i) { return static_cast<std::size_t>(i); }

  /// The common frame of a row (see the header comment): n the normalised sum
  /// of the panels' upward normals, origin the mean corner, u the principal
  /// axis of the panel centres in the plane (the panel's short side when the
  /// centres do not spread). kDegenerate when the normals cancel or a corner
  /// lies farther than flatness_m from the plane.
  template <typename SurfaceT>
  static Status row_frame(const SurfaceT& surface, Scalar flatness_m, Vector3<Scalar>& n, Vector3<Scalar>& u,
                          Vector3<Scalar>& origin) {
    const int np = surface.panel_count();
    Vector3<Scalar> ns = Vector3<Scalar>::Zero(), o = Vector3<Scalar>::Zero();
    for (int j = 0; j < np; ++j) {
      const Vector3<Scalar>& nj = surface.panel(j).plane().normal_w;
      ns += nj.z() < Scalar(0) ? Vector3<Scalar>(-nj) : nj;
      for (const auto& c : surface.panel(j).corners_w()) o += c;
    }
    const Scalar ns_norm = ns.norm();
    if (!(ns_norm > Scalar(0.5) * static_cast<Scalar>(np))) return Status::kDegenerate;
    const Vector3<Scalar> nn = ns / ns_norm;
    if (!(nn.z() > Scalar(1e-3))) return Status::kDegenerate;  // a vertical row cannot be sprayed from above
    o /= static_cast<Scalar>(4 * np);
    for (int j = 0; j < np; ++j) {
      for (const auto& c : surface.panel(j).corners_w()) {
        if (!(std::abs((c - o).dot(nn)) <= flatness_m)) return Status::kDegenerate;
      }
    }
    // In-plane basis (e1, e2) from world x (world y when the plane faces x).
    const Vector3<Scalar> ref = std::abs(nn.x()) < Scalar(0.9) ? Vector3<Scalar>::UnitX() : Vector3<Scalar>::UnitY();
    const Vector3<Scalar> e1 = (ref - nn * nn.dot(ref)).normalized();
    const Vector3<Scalar> e2 = nn.cross(e1);
    // Second moments of the centres about their mean; principal axis angle
    // theta = atan2(2 s_xy, s_xx - s_yy) / 2 (the major axis of a 2-D scatter).
    Scalar sxx = Scalar(0), syy = Scalar(0), sxy = Scalar(0);
    for (int j = 0; j < np; ++j) {
      const auto& c = surface.panel(j).corners_w();
      const Vector3<Scalar> d = Scalar(0.25) * (c[0] + c[1] + c[2] + c[3]) - o;
      const Scalar x = d.dot(e1), y = d.dot(e2);
      sxx += x * x;
      syy += y * y;
      sxy += x * y;
    }
    const Vector3<Scalar> side0 = short_side(surface.panel(0).corners_w());
    const Scalar spread2 = (sxx + syy) / static_cast<Scalar>(np);
    if (spread2 > Scalar(1e-4) * side0.squaredNorm()) {
      const Scalar th = Scalar(0.5) * std::atan2(Scalar(2) * sxy, sxx - syy);
      u = std::cos(th) * e1 + std::sin(th) * e2;
    } else {
      u = side0;
    }
    n = nn;
    origin = o;
    return Status::kOk;
  }

  /// The shorter of a quadrilateral's two mean opposite edges (the
  /// direction the sweeps run on one panel, paper Sec. V-D), not normalised.
  static Vector3<Scalar> short_side(const std::array<Vector3<Scalar>, 4>& c) {
    const Vector3<Scalar> ea = Scalar(0.5) * ((c[1] - c[0]) - (c[3] - c[2]));
    const Vector3<Scalar> eb = Scalar(0.5) * ((c[2] - c[1]) - (c[0] - c[3]));
    return ea.norm() <= eb.norm() ? ea : eb;
  }

  /// u-interval of the quadrilateral q at v = vk (edges crossing the line).
  static bool interval_at(const std::array<Vector2<Scalar>, 4>& q, Scalar vk, Scalar& u_lo, Scalar& u_hi) {
    bool any = false;
    for (std::size_t i = 0; i < 4; ++i) {
      const Vector2<Scalar>& a = q[i];
      const Vector2<Scalar>& b = q[(i + 1) % 4];
      const Scalar lo = a.y() < b.y() ? a.y() : b.y(), hi = a.y() < b.y() ? b.y() : a.y();
      if (vk < lo || vk > hi || !(hi > lo)) continue;
      const Scalar uu = a.x() + (b.x() - a.x()) * (vk - a.y()) / (b.y() - a.y());
      if (!any) {
        u_lo = u_hi = uu;
        any = true;
      } else {
        u_lo = uu < u_lo ? uu : u_lo;
        u_hi = uu > u_hi ? uu : u_hi;
      }
    }
    return any && u_hi > u_lo;
  }

  std::array<Leg<Scalar>, kCap> legs_{};
  std::array<ValveWindow<Scalar>, kCap> valve_{};
  std::array<SweepSpan<Scalar>, kCap> spans_{};
  int n_legs_ = 0, n_valve_ = 0, n_spans_ = 0, n_sweeps_ = 0, first_sweep_ = 0;
  Scalar spacing_m_ = Scalar(0), duration_s_ = Scalar(0), yaw_rad_ = Scalar(0);
  Vector3<Scalar> u_w_ = Vector3<Scalar>::UnitX(), v_w_ = Vector3<Scalar>::UnitY();
  Vector3<Scalar> start_w_ = Vector3<Scalar>::Zero(), end_w_ = Vector3<Scalar>::Zero();
  bool valid_ = false;
};

}  // namespace pvcoat::planning
