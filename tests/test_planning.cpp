// Tests of pvcoat/planning (coverage sweeps, time parametrisation, valve
// schedule), pvcoat/mission (the stage manager's transition table) and
// sim::SprayDeposit: the planned flight sprayed onto the panel (tests/test_spray.cpp holds the spray itself),
// speed and acceleration bounds from numerical derivatives of the sampled
// positions, the valve against the footprint, bad input, allocations.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <limits>
#include <memory>
#include <type_traits>
#include <vector>

#include "pvcoat/control/cascade.hpp"
#include "pvcoat/mission.hpp"
#include "pvcoat/planning.hpp"
#include "pvcoat/sim/plant.hpp"
#include "pvcoat/sim/random.hpp"
#include "pvcoat/sim/spray_deposit.hpp"
#include "support/constants.hpp"
#include "support/alloc_counter.hpp"
#include "support/eigen_compare.hpp"

namespace {

using pvcoat::Status;
using pvcoat::Vector2;
using pvcoat::Vector3;
using pvcoat::geometry::Panel;
using pvcoat::mission::Reason;
using pvcoat::mission::Stage;
using pvcoat::planning::CoverageOptions;
using pvcoat::planning::CoveragePath;
using pvcoat::planning::CoverageSample;
using pvcoat::planning::LegKind;
using pvcoat::testing::allocations_in;
using pvcoat::testing::kPiD;

template <typename S>
class PlanningTest : public ::testing::Test {};
using Scalars = ::testing::Types<float, double>;
TYPED_TEST_SUITE(PlanningTest, Scalars, );

struct PanelCase {
  double length, width, yaw, tilt;
};
const PanelCase kCases[] = {{2.3, 1.1, 0.3, 12.4 * kPiD / 180.0},
                            {1.6, 1.0, 1.2, 25.0 * kPiD / 180.0},
                            {3.0, 0.8, -0.5, 0.0},
                            {1.0, 0.95, 2.5, 0.1},
                            {1.7, 1.0, 30.0 * kPiD / 180.0, 35.0 * kPiD / 180.0}};

/// Corners of a length x width panel centred at c: long side along yaw, tilted
/// about it; returns the short-side unit axis too.
template <typename S>
Panel<S> make_panel(const PanelCase& pc, const Eigen::Vector3d& c, Eigen::Vector3d* short_axis = nullptr) {
  const Eigen::Vector3d a(std::cos(pc.yaw), std::sin(pc.yaw), 0.0);
  const Eigen::Vector3d b0(-std::sin(pc.yaw), std::cos(pc.yaw), 0.0);
  const Eigen::Vector3d b = std::cos(pc.tilt) * b0 + std::sin(pc.tilt) * Eigen::Vector3d::UnitZ();
  std::array<Vector3<S>, 4> k = {
      (c - 0.5 * pc.length * a - 0.5 * pc.width * b).cast<S>(), (c + 0.5 * pc.length * a - 0.5 * pc.width * b).cast<S>(),
      (c + 0.5 * pc.length * a + 0.5 * pc.width * b).cast<S>(), (c - 0.5 * pc.length * a + 0.5 * pc.width * b).cast<S>()};
  Panel<S> p;
  EXPECT_EQ(p.from_corners(k), Status::kOk);
  if (short_axis != nullptr) *short_axis = b;
  return p;
}

/// Distance from x to segment [p, q].
double seg_dist(const Eigen::Vector3d& x, const Eigen::Vector3d& p, const Eigen::Vector3d& q) {
  const Eigen::Vector3d d = q - p;
  const double t = std::clamp((x - p).dot(d) / d.squaredNorm(), 0.0, 1.0);
  return (x - p - t * d).norm();
}

TYPED_TEST(PlanningTest, SweepsAlongTheShortSideCoverEveryPointWithinHalfASwath) {
  using S = TypeParam;
  pvcoat::sim::Random rng(8);
  const double tol = std::is_same<S, float>::value ? 2e-5 : 1e-9;  // rounding of metre-scale coordinates
  for (const auto& pc : kCases) {
    Eigen::Vector3d short_axis;
    const Panel<S> panel = make_panel<S>(pc, Eigen::Vector3d(1.0, 2.0, 0.9), &short_axis);
    auto path = std::make_unique<CoveragePath<S>>();
    CoverageOptions<S> opt;
    ASSERT_EQ(path->plan(panel, Vector3<S>(S(-2), S(0), S(0.2)), opt), Status::kOk);
    const double swath = static_cast<double>(opt.swath_m);
    EXPECT_EQ(path->sweep_count(), static_cast<int>(std::ceil(pc.length / swath)));
    EXPECT_LE(static_cast<double>(path->sweep_spacing_m()), swath + tol);
    // Impact lines: the vertical projection of each sweep leg onto the plane.
    std::vector<std::array<Eigen::Vector3d, 2>> lines;
    double last_z = -1e9;
    for (int i = 0; i < path->leg_count(); ++i) {
      const auto& leg = path->leg(i);
      const Vector3<S> a = leg.start_w, b = leg.start_w + leg.profile.length_m * leg.dir_w;
      if (leg.kind != LegKind::kSweep) {
        if (leg.kind == LegKind::kTurn) {  // turns happen off the panel
          const Vector3<S> mid = S(0.5) * (a + b);
          EXPECT_FALSE(panel.footprint().contains(mid.template head<2>()));
        }
        continue;
      }
      // Along the short side, at the standoff along the normal.
      EXPECT_NEAR(std::abs(leg.dir_w.template cast<double>().dot(short_axis)), 1.0, 1e-5);
      EXPECT_NEAR(static_cast<double>(panel.plane().signed_distance_m(a)), static_cast<double>(opt.standoff_m), 1e-5);
      const Eigen::Vector3d qa = panel.plane().point_below_w(a).template cast<double>();
      const Eigen::Vector3d qb = panel.plane().point_below_w(b).template cast<double>();
      // Sweeps step uphill (paper Fig. 11): non-decreasing height.
      EXPECT_GE(qa.z() + qb.z(), last_z - 1e-5);
      last_z = qa.z() + qb.z();
      lines.push_back({qa, qb});
    }
    ASSERT_EQ(static_cast<int>(lines.size()), path->sweep_count());
    // Every point of the panel within half a swath of an impact line.
    const auto& c = panel.corners_w();
    double worst = 0;
    for (int k = 0; k < 4000; ++k) {
      const double s = rng.uniform(), t = rng.uniform();
      const Eigen::Vector3d x = (c[0] + S(s) * (c[1] - c[0]) + S(t) * (c[3] - c[0])).template cast<double>();
      double d = 1e9;
      for (const auto& l : lines) d = std::min(d, seg_dist(x, l[0], l[1]));
      worst = std::max(worst, d);
    }
    EXPECT_LE(worst, 0.5 * swath + tol) << pc.length << " x " << pc.width;
    // ... and not wastefully: with the strips at most a swath wide, the worst
    // point (an edge between two lines) is close to half a strip away.
    EXPECT_GT(worst, 0.4 * static_cast<double>(path->sweep_spacing_m()));
  }
}

TYPED_TEST(PlanningTest, SampledPathRespectsSpeedAndAccelerationBounds) {
  using S = TypeParam;
  const Panel<S> panel = make_panel<S>(kCases[0], Eigen::Vector3d(0, 0, 0.8));
  auto path = std::make_unique<CoveragePath<S>>();
  CoverageOptions<S> opt;
  opt.swath_m = S(0.2);  // fewer legs, same kinds of legs: a shorter test
  const Vector3<S> start(S(-1.5), S(-1.0), S(0.3));
  ASSERT_EQ(path->plan(panel, start, opt), Status::kOk);
  const double T = static_cast<double>(path->duration_s());
  // Float: a float time of ~100 s is rounded by ~4e-6 s, the leg's local
  // time and the position (~2 m, 1.2e-7 relative) likewise: ~2e-6 m of noise,
  // which a second difference over h amplifies by 4 / h^2. h = 20 ms keeps it
  // at ~0.02 m/s^2; the bounds hold for any h because a second difference is
  // a weighted mean of p'' (p' is continuous).
  const bool fl = std::is_same<S, float>::value;
  const double h = fl ? 2e-2 : 2e-3;
  const double v_tol = fl ? 2e-3 : 1e-7, a_tol = fl ? 0.05 : 1e-4;
  const double vmax = static_cast<double>(opt.transit_speed_m_s), amax = static_cast<double>(opt.max_accel_m_s2);
  CoverageSample<S> s0, s1, s2;
  ASSERT_EQ(path->sample(S(0), s0), Status::kOk);
  EXPECT_TRUE(pvcoat::testing::near(s0.p_w, start, 1e-6));
  double peak_sweep = 0;
  for (double t = h; t < T - h; t += 3 * h) {
    ASSERT_EQ(path->sample(S(t - h), s0), Status::kOk);
    ASSERT_EQ(path->sample(S(t), s1), Status::kOk);
    ASSERT_EQ(path->sample(S(t + h), s2), Status::kOk);
    const Eigen::Vector3d p0 = s0.p_w.template cast<double>(), p1 = s1.p_w.template cast<double>(),
                          p2 = s2.p_w.template cast<double>();
    const Eigen::Vector3d vd = (p2 - p0) / (2 * h);
    const Eigen::Vector3d ad = (p2 - 2 * p1 + p0) / (h * h);
    EXPECT_LE((p1 - p0).norm() / h, vmax + v_tol) << "t " << t;
    EXPECT_LE(ad.norm(), amax + a_tol) << "t " << t;
    // The sampled velocity is the derivative of the sampled position: exact
    // for a quadratic piece, off by at most a_max h across a piece boundary.
    EXPECT_LE((vd - s1.v_w.template cast<double>()).norm(), amax * h + v_tol) << "t " << t;
    EXPECT_LE(static_cast<double>(s1.a_w.norm()), amax * (1 + 1e-6));
    if (s1.kind == LegKind::kSweep) {
      EXPECT_LE(static_cast<double>(s1.v_w.norm()), static_cast<double>(opt.sweep_speed_m_s) * (1 + 1e-6));
      peak_sweep = std::max(peak_sweep, static_cast<double>(s1.v_w.norm()));
    }
  }
  EXPECT_NEAR(peak_sweep, static_cast<double>(opt.sweep_speed_m_s), 1e-3);  // the bound is used
  ASSERT_EQ(path->sample(S(T + 1), s0), Status::kOk);
  EXPECT_TRUE(s0.finished);
  EXPECT_EQ(s0.v_w.norm(), S(0));
  // The profile's inverse is the inverse.
  pvcoat::planning::TrapezoidalProfile<S> pr;
  for (double L : {0.07, 0.2, 1.3}) {
    ASSERT_EQ(pr.plan(S(L), S(0.5), S(1)), Status::kOk);
    for (double f : {0.01, 0.2, 0.5, 0.8, 0.99}) {
      S s, sd, sdd;
      pr.sample(pr.time_at(S(f * L)), s, sd, sdd);
      EXPECT_NEAR(static_cast<double>(s), f * L, fl ? 1e-6 : 1e-12);
    }
  }
}

TYPED_TEST(PlanningTest, ValveIsOpenExactlyWhileTheJetWillBeOverThePanel) {
  using S = TypeParam;
  for (const auto& pc : kCases) {
    const Panel<S> panel = make_panel<S>(pc, Eigen::Vector3d(-0.5, 0.4, 1.1));
    auto path = std::make_unique<CoveragePath<S>>();
    CoverageOptions<S> opt;
    opt.swath_m = S(0.15);
    const double lead = 0.08;
    opt.open_lead_s = opt.close_lead_s = S(lead);
    ASSERT_EQ(path->plan(panel, Vector3<S>(S(0), S(-3), S(0.2)), opt), Status::kOk);
    const double T = static_cast<double>(path->duration_s()), dt = 1e-3;
    // Open at t  <=>  the vertical jet's impact at t + lead is on the panel,
    // except within one sample of a switch (the edge crossing itself).
    int mismatches = 0, open_samples = 0;
    CoverageSample<S> now, later;
    for (double t = 0; t < T - lead; t += dt) {
      ASSERT_EQ(path->sample(S(t), now), Status::kOk);
      ASSERT_EQ(path->sample(S(t + lead), later), Status::kOk);
      const Vector2<S> xy = later.p_w.template head<2>();
      const bool over = panel.footprint().contains(xy);
      const S edge = panel.footprint().max_edge_distance(xy);
      const bool near_edge = std::abs(static_cast<double>(edge)) < 0.3 * dt + 1e-5;
      // (The approach transit may pass high over the panel: closed there by design.)
      if (now.kind == LegKind::kSweep && now.valve_open != over && !near_edge) ++mismatches;
      if (now.kind != LegKind::kSweep) {
        EXPECT_FALSE(now.valve_open);  // closed on turns, approach, exit
      }
      open_samples += now.valve_open ? 1 : 0;
    }
    EXPECT_EQ(mismatches, 0) << pc.length;
    EXPECT_GT(open_samples, 0);
    // Windows: lead before the edge crossing, the impact exactly on the edge.
    const double edge_tol = std::is_same<S, float>::value ? 1e-4 : 1e-9;
    for (int k = 0; k < path->sweep_count(); ++k) {
      const auto& w = path->valve_window(k);
      for (double tc : {static_cast<double>(w.open_cmd_s), static_cast<double>(w.close_cmd_s)}) {
        ASSERT_EQ(path->sample(S(tc + lead), later), Status::kOk);
        const Vector2<S> xy = later.p_w.template head<2>();
        EXPECT_NEAR(static_cast<double>(panel.footprint().max_edge_distance(xy)), 0.0, edge_tol);
      }
    }
  }
}

TYPED_TEST(PlanningTest, BadInputIsRefusedAndThePlanKept) {
  using S = TypeParam;
  const Panel<S> panel = make_panel<S>(kCases[0], Eigen::Vector3d(0, 0, 0.8));
  auto path = std::make_unique<CoveragePath<S>>();
  CoverageSample<S> smp;
  EXPECT_EQ(path->sample(S(0), smp), Status::kNotInitialized);
  CoverageOptions<S> opt;
  const Vector3<S> start(S(-2), S(0), S(0.3));
  EXPECT_EQ(path->plan(Panel<S>{}, start, opt), Status::kNotInitialized);
  ASSERT_EQ(path->plan(panel, start, opt), Status::kOk);
  const S duration = path->duration_s();
  const int legs = path->leg_count();
  EXPECT_EQ(path->plan(panel, Vector3<S>(std::numeric_limits<S>::quiet_NaN(), S(0), S(0)), opt), Status::kNonFinite);
  CoverageOptions<S> bad = opt;
  bad.swath_m = S(0);
  EXPECT_EQ(path->plan(panel, start, bad), Status::kInvalidParameter);
  bad = opt;
  bad.max_accel_m_s2 = std::numeric_limits<S>::infinity();
  EXPECT_EQ(path->plan(panel, start, bad), Status::kNonFinite);
  bad = opt;
  bad.overrun_m = S(0.0005);  // from rest at 1 m/s^2, 0.5 mm take 32 ms: less than the 50 ms lead
  EXPECT_EQ(path->plan(panel, start, bad), Status::kOutOfRange);
  EXPECT_EQ(path->duration_s(), duration);
  EXPECT_EQ(path->leg_count(), legs);
  EXPECT_EQ(path->sample(std::numeric_limits<S>::quiet_NaN(), smp), Status::kNonFinite);
  auto small = std::make_unique<CoveragePath<S, 16>>();  // 33 sweeps do not fit
  EXPECT_EQ(small->plan(panel, start, opt), Status::kCapacityFull);
  // The setpoint for control::Cascade carries the sample.
  ASSERT_EQ(path->sample(S(3), smp), Status::kOk);
  const auto sp = pvcoat::planning::to_position_setpoint(smp);
  EXPECT_EQ(sp.p_w, smp.p_w);
  EXPECT_EQ(sp.v_w, smp.v_w);
  EXPECT_EQ(sp.a_w, smp.a_w);
}

// ---------------------------------------------------------------------------
// Rows of panels (geometry::PanelArray): one route, the valve shut over gaps

/// A row of n panels (each `along` wide on the row axis, `across` deep) with
/// `gap` between neighbours, the row axis at `yaw` and the whole row tilted by
/// `tilt` about it, centred at c. Returns the row axis too.
template <typename S, int N>
pvcoat::geometry::PanelArray<S, N> make_row(int n, double along, double across, double gap, double yaw, double tilt,
                                            const Eigen::Vector3d& c, Eigen::Vector3d* row_axis = nullptr) {
  const Eigen::Vector3d a(std::cos(yaw), std::sin(yaw), 0.0);
  const Eigen::Vector3d b0(-std::sin(yaw), std::cos(yaw), 0.0);
  const Eigen::Vector3d b = std::cos(tilt) * b0 + std::sin(tilt) * Eigen::Vector3d::UnitZ();
  pvcoat::geometry::PanelArray<S, N> row;
  for (int j = 0; j < n; ++j) {
    const Eigen::Vector3d cj = c + (j - 0.5 * (n - 1)) * (along + gap) * a;
    // Corners listed out of order on purpose: from_corners takes any order.
    const std::array<Vector3<S>, 4> k = {(cj - 0.5 * along * a - 0.5 * across * b).cast<S>(),
                                         (cj + 0.5 * along * a + 0.5 * across * b).cast<S>(),
                                         (cj + 0.5 * along * a - 0.5 * across * b).cast<S>(),
                                         (cj - 0.5 * along * a + 0.5 * across * b).cast<S>()};
    EXPECT_EQ(row.add_from_corners(k), Status::kOk);
  }
  if (row_axis != nullptr) *row_axis = a;
  return row;
}

TYPED_TEST(PlanningTest, RowOfPanelsIsOneRouteAlongTheRowWithTheValveShutOverTheGaps) {
  using S = TypeParam;
  pvcoat::sim::Random rng(11);
  const double tol = std::is_same<S, float>::value ? 2e-5 : 1e-9;
  const double along = 1.0, across = 1.7, gap = 0.3, lead = 0.08;
  Eigen::Vector3d axis;
  const auto row = make_row<S, 4>(3, along, across, gap, 30.0 * kPiD / 180.0, 20.0 * kPiD / 180.0,
                                  Eigen::Vector3d(0.5, -1.0, 1.2), &axis);
  auto path = std::make_unique<CoveragePath<S>>();
  CoverageOptions<S> opt;
  opt.open_lead_s = opt.close_lead_s = S(lead);
  ASSERT_EQ(path->plan(row, Vector3<S>(S(-3), S(-3), S(2)), opt), Status::kOk);
  const double swath = static_cast<double>(opt.swath_m);
  // The strips span the row's depth; each sweep crosses all three panels.
  EXPECT_EQ(path->sweep_count(), static_cast<int>(std::ceil(across / swath)));
  ASSERT_EQ(path->flown_sweep_count(), path->sweep_count());
  ASSERT_EQ(path->valve_window_count(), 3 * path->sweep_count());
  EXPECT_NEAR(std::abs(path->sweep_axis_w().template cast<double>().dot(axis)), 1.0, 1e-5);
  for (int k = 0; k < path->flown_sweep_count(); ++k) {
    const auto& sp = path->sweep_span(k);
    EXPECT_EQ(sp.window_count, 3);
    EXPECT_EQ(sp.first_window, 3 * k);
    EXPECT_NEAR(static_cast<double>(sp.on_panel_m), 3 * along, 1e-4);
  }
  // Impact lines of the sweeps, each at the standoff from the row's plane.
  std::vector<std::array<Eigen::Vector3d, 2>> lines;
  const auto& plane = row.panel(0).plane();
  for (int i = 0; i < path->leg_count(); ++i) {
    const auto& leg = path->leg(i);
    if (leg.kind != LegKind::kSweep) continue;
    const Vector3<S> a = leg.start_w, b = leg.start_w + leg.profile.length_m * leg.dir_w;
    EXPECT_NEAR(static_cast<double>(plane.signed_distance_m(a)), static_cast<double>(opt.standoff_m), 1e-5);
    lines.push_back({plane.point_below_w(a).template cast<double>(), plane.point_below_w(b).template cast<double>()});
  }
  ASSERT_EQ(static_cast<int>(lines.size()), path->sweep_count());
  // Every point of every panel within half a swath of an impact line.
  double worst = 0;
  for (int j = 0; j < row.panel_count(); ++j) {
    const auto& c = row.panel(j).corners_w();
    for (int k = 0; k < 2000; ++k) {
      const S s = S(rng.uniform()), t = S(rng.uniform());
      const Eigen::Vector3d x = (c[0] + s * (c[1] - c[0]) + t * (c[3] - c[0])).template cast<double>();  // fitted: in order
      double d = 1e9;
      for (const auto& l : lines) d = std::min(d, seg_dist(x, l[0], l[1]));
      worst = std::max(worst, d);
    }
  }
  EXPECT_LE(worst, 0.5 * swath + tol);
  // Open at t  <=>  the impact at t + lead is over a panel (not a gap), away
  // from the switches themselves.
  auto over_row = [&](const Vector2<S>& xy, S& edge) {
    bool over = false;
    edge = std::numeric_limits<S>::infinity();
    for (int j = 0; j < row.panel_count(); ++j) {
      over = over || row.panel(j).footprint().contains(xy);
      edge = std::min(edge, std::abs(row.panel(j).footprint().max_edge_distance(xy)));
    }
    return over;
  };
  Eigen::Vector3d mid = Eigen::Vector3d::Zero();  // the middle panel's centre
  for (const auto& x : row.panel(1).corners_w()) mid += 0.25 * x.template cast<double>();
  const double T = static_cast<double>(path->duration_s()), dt = 1e-3;
  int mismatches = 0, gap_samples = 0;
  CoverageSample<S> now, later;
  for (double t = static_cast<double>(path->approach_end_s()); t < T - lead; t += dt) {
    ASSERT_EQ(path->sample(S(t), now), Status::kOk);
    ASSERT_EQ(path->sample(S(t + lead), later), Status::kOk);
    if (now.kind != LegKind::kSweep) {
      EXPECT_FALSE(now.valve_open);
      continue;
    }
    S edge;
    const bool over = over_row(later.p_w.template head<2>(), edge);
    if (now.valve_open != over && !(static_cast<double>(edge) < 0.3 * dt + 1e-5)) ++mismatches;
    // Between two panels' projections: a gap the valve must be shut over.
    const Eigen::Vector3d q = plane.point_below_w(later.p_w).template cast<double>();
    const double u = (q - mid).dot(axis);
    if (std::abs(std::abs(u) - 0.5 * (along + gap)) < 0.4 * gap) ++gap_samples;
  }
  EXPECT_EQ(mismatches, 0);
  EXPECT_GT(gap_samples, 100);  // the check above did see gaps
  // Every switch puts the impact exactly on a panel edge.
  const double edge_tol = std::is_same<S, float>::value ? 1e-4 : 1e-9;
  for (int k = 0; k < path->valve_window_count(); ++k) {
    const auto& w = path->valve_window(k);
    if (k > 0) {
      EXPECT_GT(w.open_cmd_s, path->valve_window(k - 1).close_cmd_s);
    }
    for (double tc : {static_cast<double>(w.open_cmd_s), static_cast<double>(w.close_cmd_s)}) {
      ASSERT_EQ(path->sample(S(tc + lead), later), Status::kOk);
      S edge;
      (void)over_row(later.p_w.template head<2>(), edge);
      EXPECT_NEAR(static_cast<double>(edge), 0.0, edge_tol);
    }
  }
}

TYPED_TEST(PlanningTest, RowPanelsThatTouchShareOneValveWindowPerSweep) {
  using S = TypeParam;
  const auto row = make_row<S, 4>(3, 1.0, 1.7, 0.0, -0.7, 0.2, Eigen::Vector3d(0, 0, 1.0));
  auto path = std::make_unique<CoveragePath<S>>();
  ASSERT_EQ(path->plan(row, Vector3<S>(S(-3), S(0), S(2)), CoverageOptions<S>{}), Status::kOk);
  ASSERT_EQ(path->valve_window_count(), path->flown_sweep_count());
  for (int k = 0; k < path->flown_sweep_count(); ++k) {
    EXPECT_EQ(path->sweep_span(k).window_count, 1);
    EXPECT_NEAR(static_cast<double>(path->valve_window(k).on_panel_m), 3.0, 1e-4);
  }
}

TYPED_TEST(PlanningTest, RowBadInputIsRefusedAndThePlanKept) {
  using S = TypeParam;
  const Vector3<S> start(S(-3), S(0), S(2));
  auto path = std::make_unique<CoveragePath<S, 256, 3>>();
  CoverageOptions<S> opt;
  const auto row = make_row<S, 4>(3, 1.0, 1.7, 0.3, 0.4, 0.2, Eigen::Vector3d(0, 0, 1.0));
  ASSERT_EQ(path->plan(row, start, opt), Status::kOk);
  const S duration = path->duration_s();
  const int windows = path->valve_window_count();
  // An empty row; more panels than the path holds.
  EXPECT_EQ(path->plan(pvcoat::geometry::PanelArray<S, 4>{}, start, opt), Status::kNotInitialized);
  const auto four = make_row<S, 4>(4, 1.0, 1.7, 0.3, 0.4, 0.2, Eigen::Vector3d(0, 0, 1.0));
  EXPECT_EQ(path->plan(four, start, opt), Status::kCapacityFull);
  // A panel 10 cm above its neighbours' plane: no common standoff.
  auto step = row;
  std::array<Vector3<S>, 4> c = step.panel(1).corners_w();
  for (auto& x : c) x.z() += S(0.1);
  pvcoat::geometry::Panel<S> raised;
  ASSERT_EQ(raised.from_corners(c), Status::kOk);
  ASSERT_EQ(step.set(1, raised), Status::kOk);
  EXPECT_EQ(path->plan(step, start, opt), Status::kDegenerate);
  CoverageOptions<S> loose = opt;
  loose.row_flatness_m = S(0.2);  // ... unless the user accepts it
  auto other = std::make_unique<CoveragePath<S, 256, 3>>();
  EXPECT_EQ(other->plan(step, start, loose), Status::kOk);
  // A gap the valve cannot close over: it would reopen (open lead 0.2 s)
  // before it has closed (close lead 0, 2 cm gap at 0.3 m/s = 67 ms).
  const auto narrow = make_row<S, 4>(3, 1.0, 1.7, 0.02, 0.4, 0.2, Eigen::Vector3d(0, 0, 1.0));
  CoverageOptions<S> leads = opt;
  leads.open_lead_s = S(0.2);
  leads.close_lead_s = S(0);
  leads.overrun_m = S(0.3);
  EXPECT_EQ(path->plan(narrow, start, leads), Status::kOutOfRange);
  CoverageOptions<S> bad = opt;
  bad.row_flatness_m = S(-0.01);
  EXPECT_EQ(path->plan(row, start, bad), Status::kInvalidParameter);
  bad.row_flatness_m = std::numeric_limits<S>::quiet_NaN();
  EXPECT_EQ(path->plan(row, start, bad), Status::kNonFinite);
  EXPECT_EQ(path->duration_s(), duration);
  EXPECT_EQ(path->valve_window_count(), windows);
}

TYPED_TEST(PlanningTest, PlansLongerThanTheScalarResolvesToAMillisecondAreOutOfRange) {
  using S = TypeParam;
  // An approach of 1.8e5 m at 0.5 m/s: T ~ 3.6e5 s, where float resolves
  // 2^-23 T ~ 43 ms (a 7 cm sweep's valve window is ~0.2 s); double 1e-10 s.
  const Panel<S> panel = make_panel<S>(kCases[0], Eigen::Vector3d(9e4, 0, 0.8));
  auto path = std::make_unique<CoveragePath<S>>();
  const Status s = path->plan(panel, Vector3<S>(S(-9e4), S(0), S(1)), CoverageOptions<S>{});
  if (std::is_same<S, float>::value) {
    EXPECT_EQ(s, Status::kOutOfRange);
    EXPECT_FALSE(path->valid());
  } else {
    ASSERT_EQ(s, Status::kOk);
    EXPECT_GT(static_cast<double>(path->duration_s()), 1.8e5 / 0.5);
  }
}

TYPED_TEST(PlanningTest, PlanAndSampleDoNotAllocate) {
  using S = TypeParam;
  const Panel<S> panel = make_panel<S>(kCases[1], Eigen::Vector3d(0, 0, 0.8));
  auto path = std::make_unique<CoveragePath<S>>();
  CoverageSample<S> smp;
  S sum = S(0);
  const std::size_t n = allocations_in([&] {
    (void)path->plan(panel, Vector3<S>(S(-2), S(0), S(0.3)), CoverageOptions<S>{});
    for (int i = 0; i < 1000; ++i) {
      (void)path->sample(S(0.05) * S(i), smp);
      sum += smp.p_w.x();
    }
  });
  EXPECT_EQ(n, 0u);
  EXPECT_TRUE(std::isfinite(static_cast<double>(sum)));
}

TYPED_TEST(PlanningTest, CascadeTracksTheSweepsWithinHalfASwath) {
  using S = TypeParam;
  // Panel high above the ground (no ground effect in this plant): the test is
  // about the setpoints being flyable, not about the compensation.
  const Panel<S> panel = make_panel<S>(kCases[0], Eigen::Vector3d(0, 0, 5.0));
  auto path = std::make_unique<CoveragePath<S>>();
  CoverageOptions<S> opt;
  const Vector3<S> start(S(-1.5), S(-1.5), S(5.3));
  ASSERT_EQ(path->plan(panel, start, opt), Status::kOk);
  pvcoat::sim::Plant<S> plant;
  pvcoat::model::QuadrotorState<S> x0;
  x0.p_w = start;
  const auto& prm = plant.model().params();
  x0.rotor_speed_rad_s.setConstant(prm.hover_omega_rad_s(prm.mass_kg));
  ASSERT_EQ(plant.reset(x0), Status::kOk);
  pvcoat::control::Cascade<S> cascade;
  pvcoat::Vector4<S> cmd = x0.rotor_speed_rad_s;
  const double dt = 1e-3;  // 1 kHz plant, 500 Hz cascade
  const double t_sweeps = static_cast<double>(path->approach_end_s());
  const double t_end = t_sweeps + 25.0;  // the first few sweeps and turns
  double worst_cross = 0, worst_normal = 0;
  const Vector3<S> n = panel.plane().normal_w, v_axis = path->step_axis_w();
  CoverageSample<S> smp;
  for (int k = 0; k * dt < t_end; ++k) {
    const double t = k * dt;
    if (k % 2 == 0) {
      ASSERT_EQ(path->sample(S(t), smp), Status::kOk);
      pvcoat::control::CascadeOutput<S> o;
      ASSERT_EQ(cascade.step(plant.state(), pvcoat::planning::to_position_setpoint(smp), S(2 * dt), o), Status::kOk);
      cmd = o.omega_rad_s;
      // Sweeping: across-track error (along the step axis) and height error.
      if (t > t_sweeps + 2.0 && smp.kind == LegKind::kSweep) {
        const Vector3<S> e = plant.state().p_w - smp.p_w;
        worst_cross = std::max(worst_cross, std::abs(static_cast<double>(e.dot(v_axis))));
        worst_normal = std::max(worst_normal, std::abs(static_cast<double>(e.dot(n))));
      }
    }
    ASSERT_EQ(plant.step(S(dt), cmd, prm.mass_kg), Status::kOk);
  }
  // A sweep more than half a swath off its line leaves a gap (coverage test
  // above); the height error must stay well below the 25 cm standoff (paper
  // E1: 1.5 cm RMSE with compensation). The 2 s after the approach let the
  // descent transient settle.
  EXPECT_LT(worst_cross, 0.5 * static_cast<double>(opt.swath_m));
  EXPECT_LT(worst_normal, 0.03);
}

// ---------------------------------------------------------------------------
// Spray deposit of the planned flight

TYPED_TEST(PlanningTest, PlannedFlightSpraysThePanelAndWindBlowsPartOfItAway) {
  using S = TypeParam;
  const Panel<S> panel = make_panel<S>(kCases[0], Eigen::Vector3d(0, 0, 0.8));
  auto path = std::make_unique<CoveragePath<S>>();
  CoverageOptions<S> opt;
  const double lead = static_cast<double>(opt.open_lead_s);
  ASSERT_EQ(path->plan(panel, Vector3<S>(S(-2), S(0), S(0.3)), opt), Status::kOk);
  auto dep = std::make_unique<pvcoat::sim::SprayDeposit<S>>();
  pvcoat::sim::SprayDepositOptions<S> dopt;
  dopt.cell_m = S(0.01);
  ASSERT_EQ(dep->configure(panel, pvcoat::sim::SprayParams<S>{}, pvcoat::payload::SingleJet<S>{}, dopt), Status::kOk);
  const double T = static_cast<double>(path->duration_s());
  // The valve passes liquid `lead` after the command (the delay the lead
  // compensates); 3.8 ml/s (the tank plant's initial flow) in 10 ms steps, the
  // nozzle level, moving with the plan.
  auto fly = [&](const Vector3<S>& wind) {
    dep->clear();
    CoverageSample<S> smp;
    for (double t = 0; t < T; t += 0.01) {
      (void)path->sample(S(t), smp);
      const S vol = path->valve_open(S(t - lead)) ? S(3.8e-8) : S(0);
      EXPECT_EQ(dep->deposit(smp.p_w, smp.v_w, pvcoat::Quaternion<S>::Identity(), vol, wind), Status::kOk);
    }
    EXPECT_NEAR(dep->deposited_m3() + dep->overspray_m3(), dep->released_m3(), 1e-9 * dep->released_m3());
  };
  fly(Vector3<S>::Zero());
  // Still air: the valve schedule keeps the impact point on the panel, so
  // only the half footprint (3.3 cm radius at 25 cm) that hangs over an edge
  // when the valve opens and closes is lost: 2 x ~1.6 cm of each 1.1 m sweep
  // (< 3 %) plus the outer halves of the first and last strips; 5 %.
  EXPECT_LT(dep->overspray_m3(), 0.05 * dep->released_m3());
  // 7 cm sweeps with a 6.6 cm footprint: most cells are wet, the strips
  // between footprints are not.
  const double cov_still = static_cast<double>(dep->coverage_fraction());
  EXPECT_GT(cov_still, 0.8);
  EXPECT_LT(cov_still, 1.0);
  const double over_still = dep->overspray_m3();
  // 3 m/s across the panel's short side blows the fines (a fifth of the
  // volume, 0.5 m of drift) off the downwind edge from the sweeps near it.
  fly(S(3) * path->step_axis_w().cross(panel.plane().normal_w).normalized());
  EXPECT_GT(dep->overspray_m3(), over_still + 0.02 * dep->released_m3());
  EXPECT_EQ(dep->deposit(Vector3<S>::Constant(std::numeric_limits<S>::quiet_NaN()), Vector3<S>::Zero(),
                         pvcoat::Quaternion<S>::Identity(), S(1e-9), Vector3<S>::Zero()),
            Status::kNonFinite);
}

// ---------------------------------------------------------------------------
// Mission stage manager

template <typename S>
struct Driver {
  pvcoat::mission::StageManager<S> sm;
  pvcoat::mission::StageInputs<S> in;
  pvcoat::mission::StageOutput<S> out;
  Status step(double dt = 0.1) {
    in.t_s += dt;
    return sm.step(in, out);
  }
  /// Flies the nominal sequence until `target` is the current stage.
  void drive_to(Stage target) {
    in.p_w = Vector3<S>(S(1), S(2), S(0));
    (void)step();
    auto until = [&](Stage s) { ASSERT_EQ(out.stage, s); };
    if (target == Stage::kIdle) return until(Stage::kIdle);
    in.start_command = true;
    (void)step();
    in.start_command = false;
    if (target == Stage::kTakeoff) return until(Stage::kTakeoff);
    in.p_w.z() = S(1.5);
    (void)step();
    if (target == Stage::kSearch) return until(Stage::kSearch);
    in.panel_available = in.panel_converged = true;
    (void)step();
    if (target == Stage::kApproach) return until(Stage::kApproach);
    in.approach_finished = true;
    (void)step();
    if (target == Stage::kCoat) return until(Stage::kCoat);
    in.path_finished = true;
    in.p_w = Vector3<S>(S(3), S(4), S(1.2));
    (void)step();
    if (target == Stage::kReturn) return until(Stage::kReturn);
    in.p_w = Vector3<S>(S(1.05), S(2), S(1.5));
    (void)step();
    if (target == Stage::kLand) return until(Stage::kLand);
    FAIL() << "no such target";
  }
};

TYPED_TEST(PlanningTest, StageManagerFollowsTheNominalSequence) {
  using S = TypeParam;
  Driver<S> d;
  ASSERT_EQ(d.sm.configure({}), Status::kOk);
  d.in.p_w = Vector3<S>(S(1), S(2), S(0));
  ASSERT_EQ(d.step(), Status::kOk);
  EXPECT_EQ(d.out.stage, Stage::kIdle);
  d.in.estimator_healthy = false;  // no start without an estimate
  d.in.start_command = true;
  ASSERT_EQ(d.step(), Status::kOk);
  EXPECT_EQ(d.out.stage, Stage::kIdle);
  d.in.estimator_healthy = true;
  ASSERT_EQ(d.step(), Status::kOk);
  EXPECT_EQ(d.out.stage, Stage::kTakeoff);
  EXPECT_EQ(d.out.reason, Reason::kStartCommand);
  EXPECT_TRUE(d.out.changed);
  EXPECT_EQ(d.out.home_w, d.in.p_w);
  d.in.start_command = false;
  // High enough but still climbing fast: not yet.
  d.in.p_w.z() = S(1.5);
  d.in.v_w = Vector3<S>(S(0), S(0), S(0.5));
  ASSERT_EQ(d.step(), Status::kOk);
  EXPECT_EQ(d.out.stage, Stage::kTakeoff);
  EXPECT_FALSE(d.out.changed);
  d.in.v_w.setZero();
  ASSERT_EQ(d.step(), Status::kOk);
  EXPECT_EQ(d.out.stage, Stage::kSearch);
  d.in.panel_available = true;  // an estimate, not converged: keep searching
  ASSERT_EQ(d.step(), Status::kOk);
  EXPECT_EQ(d.out.stage, Stage::kSearch);
  d.in.panel_converged = true;
  ASSERT_EQ(d.step(), Status::kOk);
  EXPECT_EQ(d.out.stage, Stage::kApproach);
  EXPECT_TRUE(d.out.follow_path);
  EXPECT_FALSE(d.out.spray_enabled);
  d.in.approach_finished = true;
  ASSERT_EQ(d.step(), Status::kOk);
  EXPECT_EQ(d.out.stage, Stage::kCoat);
  EXPECT_TRUE(d.out.spray_enabled);
  ASSERT_EQ(d.step(1.0), Status::kOk);
  EXPECT_NEAR(static_cast<double>(d.out.time_in_stage_s), 1.0, 1e-5);
  // Tank empty and path finished together: the tank is the reason.
  d.in.tank_empty = d.in.path_finished = true;
  ASSERT_EQ(d.step(), Status::kOk);
  EXPECT_EQ(d.out.stage, Stage::kReturn);
  EXPECT_EQ(d.out.reason, Reason::kTankEmpty);
  EXPECT_FALSE(d.out.spray_enabled);
  d.in.p_w = Vector3<S>(S(1.3), S(2), S(1.5));  // 30 cm off home: not there
  ASSERT_EQ(d.step(), Status::kOk);
  EXPECT_EQ(d.out.stage, Stage::kReturn);
  d.in.p_w = Vector3<S>(S(1.1), S(2), S(1.5));
  ASSERT_EQ(d.step(), Status::kOk);
  EXPECT_EQ(d.out.stage, Stage::kLand);
  EXPECT_EQ(d.out.reason, Reason::kHomeReached);
  d.in.p_w.z() = S(0.05);
  ASSERT_EQ(d.step(), Status::kOk);
  EXPECT_EQ(d.out.stage, Stage::kIdle);
  EXPECT_EQ(d.out.reason, Reason::kLanded);
}

TYPED_TEST(PlanningTest, StageManagerTransitionTableRows) {
  using S = TypeParam;
  struct Row {
    Stage from;
    void (*apply)(pvcoat::mission::StageInputs<S>&);
    double dt;
    Stage to;
    Reason why;
  };
  using In = pvcoat::mission::StageInputs<S>;
  const Row rows[] = {
      {Stage::kCoat, [](In& i) { i.estimator_healthy = false; i.abort_command = true; }, 0.1, Stage::kAbort, Reason::kEstimatorFault},
      {Stage::kTakeoff, [](In& i) { i.estimator_healthy = false; }, 0.1, Stage::kAbort, Reason::kEstimatorFault},
      {Stage::kLand, [](In& i) { i.abort_command = true; }, 0.1, Stage::kAbort, Reason::kAbortCommand},
      {Stage::kSearch, [](In& i) { i.hold_command = true; }, 0.1, Stage::kHold, Reason::kHoldCommand},
      {Stage::kReturn, [](In& i) { i.hold_command = true; }, 0.1, Stage::kHold, Reason::kHoldCommand},
      {Stage::kTakeoff, [](In&) {}, 25.0, Stage::kAbort, Reason::kTimeout},
      {Stage::kSearch, [](In&) {}, 61.0, Stage::kReturn, Reason::kTimeout},
      {Stage::kApproach, [](In&) {}, 61.0, Stage::kReturn, Reason::kTimeout},
      {Stage::kCoat, [](In& i) { i.path_finished = true; }, 0.1, Stage::kReturn, Reason::kPathFinished},
      {Stage::kCoat, [](In&) {}, 901.0, Stage::kReturn, Reason::kTimeout},
      {Stage::kLand, [](In& i) { i.p_w.z() = S(0.05); }, 0.1, Stage::kIdle, Reason::kLanded},
  };
  for (const Row& r : rows) {
    Driver<S> d;
    ASSERT_EQ(d.sm.configure({}), Status::kOk);
    d.drive_to(r.from);
    r.apply(d.in);
    ASSERT_EQ(d.step(r.dt), Status::kOk);
    EXPECT_EQ(d.out.stage, r.to) << pvcoat::mission::to_string(r.from) << " -> " << pvcoat::mission::to_string(r.to);
    EXPECT_EQ(d.out.reason, r.why) << pvcoat::mission::to_string(r.from);
    EXPECT_EQ(d.out.previous, r.from);
  }
  // Hold resumes the interrupted stage, not before the hold is released.
  Driver<S> d;
  d.drive_to(Stage::kCoat);
  d.in.hold_command = true;
  ASSERT_EQ(d.step(), Status::kOk);
  EXPECT_EQ(d.out.stage, Stage::kHold);
  EXPECT_FALSE(d.out.spray_enabled);
  d.in.resume_command = true;
  ASSERT_EQ(d.step(), Status::kOk);
  EXPECT_EQ(d.out.stage, Stage::kHold);
  d.in.hold_command = false;
  ASSERT_EQ(d.step(), Status::kOk);
  EXPECT_EQ(d.out.stage, Stage::kCoat);
  EXPECT_EQ(d.out.reason, Reason::kResumeCommand);
  // Abort lands: from Abort, on the ground, to Idle.
  d.in.abort_command = true;
  ASSERT_EQ(d.step(), Status::kOk);
  EXPECT_EQ(d.out.stage, Stage::kAbort);
  d.in.p_w.z() = S(0.02);
  ASSERT_EQ(d.step(), Status::kOk);
  EXPECT_EQ(d.out.stage, Stage::kIdle);
}

TYPED_TEST(PlanningTest, StageManagerBadInputAndAllocations) {
  using S = TypeParam;
  Driver<S> d;
  pvcoat::mission::StageManagerOptions<S> cfg;
  cfg.landed_height_m = S(2);  // above the take-off height
  EXPECT_EQ(d.sm.configure(cfg), Status::kInvalidParameter);
  cfg = {};
  cfg.search_timeout_s = std::numeric_limits<S>::quiet_NaN();
  EXPECT_EQ(d.sm.configure(cfg), Status::kNonFinite);
  d.drive_to(Stage::kSearch);
  const auto before = d.out;
  d.in.p_w.x() = std::numeric_limits<S>::quiet_NaN();
  d.in.panel_converged = true;
  EXPECT_EQ(d.step(), Status::kNonFinite);
  EXPECT_EQ(d.sm.stage(), Stage::kSearch);
  EXPECT_EQ(d.out.stage, before.stage);
  d.in.p_w.x() = S(1);
  d.in.t_s -= 5.0;
  EXPECT_EQ(d.sm.step(d.in, d.out), Status::kOutOfOrder);
  EXPECT_EQ(d.sm.stage(), Stage::kSearch);
  d.in.t_s += 10.0;
  std::size_t n = allocations_in([&] {
    for (int i = 0; i < 100; ++i) (void)d.step();
  });
  EXPECT_EQ(n, 0u);
  EXPECT_EQ(d.sm.stage(), Stage::kApproach);  // converged; 10 s is within the approach timeout
}

// --- Issue 20, items 1-4: the planner's counts and times stay in range.

/// The plan of the paper's panel with the default options, to check that a
/// refused plan kept it.
template <typename S>
void expect_plan_kept(const CoveragePath<S, 64>& path, S duration, int legs) {
  EXPECT_EQ(path.duration_s(), duration);
  EXPECT_EQ(path.leg_count(), legs);
}

TYPED_TEST(PlanningTest, SwathFarBelowAMillimetreIsRefusedNotOverflowed) {
  using S = TypeParam;
  const Panel<S> panel = make_panel<S>(kCases[0], Eigen::Vector3d(0, 0, 0.8));  // 2.3 x 1.1 m
  auto path = std::make_unique<CoveragePath<S, 64>>();
  const Vector3<S> start(S(-2), S(0), S(0.3));
  CoverageOptions<S> opt;
  opt.swath_m = S(0.1);
  ASSERT_EQ(path->plan(panel, start, opt), Status::kOk);
  // ceil(2.3 / 0.1) = 23 sweeps, spacing 2.3 / 23 = 0.1 m.
  EXPECT_EQ(path->sweep_count(), 23);
  const S duration = path->duration_s();
  const int legs = path->leg_count();
  // 1.5e9 sweeps: 2 n + 2 overflowed int and the 64-slot array was overrun;
  // 1e-300: the float-to-int cast was undefined and gave one 2.3 m sweep.
  for (const double swath : {2.3 / 1.5e9, 1e-300, 1e-9, 5e-4}) {
    CoverageOptions<S> bad = opt;
    bad.swath_m = S(swath);
    if (!(bad.swath_m > S(0))) continue;  // 1e-300 is 0 in float: the > 0 check
    EXPECT_EQ(path->plan(panel, start, bad), Status::kInvalidParameter) << swath;
    expect_plan_kept(*path, duration, legs);
  }
}

TYPED_TEST(PlanningTest, HugePanelsAreOutOfRangeAndSweepCountsAreComparedBeforeConversion) {
  using S = TypeParam;
  auto path = std::make_unique<CoveragePath<S, 64>>();
  CoverageOptions<S> opt;
  opt.swath_m = S(1e-3);
  const Vector3<S> start(S(-2), S(0), S(0.3));
  // A 1900 km panel (the largest footprint geometry accepts is +-1e6 m) with a
  // 1 mm swath: 1.9e9 sweeps, so 2 n + 2 overflowed int and the capacity check
  // passed. Its corners lie outside the planner's +-1e5 m.
  const Panel<S> huge = make_panel<S>(PanelCase{1.9e6, 1.1e5, 0.0, 0.0}, Eigen::Vector3d(0, 0, 0));
  ASSERT_TRUE(huge.valid());
  EXPECT_EQ(path->plan(huge, start, opt), Status::kOutOfRange);
  // Inside the range: the paper's panel at 1 mm needs 2300 sweeps, 4602 legs > 64.
  const Panel<S> paper = make_panel<S>(kCases[0], Eigen::Vector3d(0, 0, 0.8));
  EXPECT_EQ(path->plan(paper, start, opt), Status::kCapacityFull);
  EXPECT_FALSE(path->valid());
  EXPECT_EQ(path->leg_count(), 0);
}

TYPED_TEST(PlanningTest, OptionsOutsidePhysicalRangesAreRefusedAndThePlanKept) {
  using S = TypeParam;
  const Panel<S> panel = make_panel<S>(kCases[0], Eigen::Vector3d(0, 0, 0.8));
  auto path = std::make_unique<CoveragePath<S, 64>>();
  const Vector3<S> start(S(-2), S(0), S(0.3));
  CoverageOptions<S> opt;
  opt.swath_m = S(0.1);
  ASSERT_EQ(path->plan(panel, start, opt), Status::kOk);
  const S duration = path->duration_s();
  const int legs = path->leg_count();
  const S huge = std::numeric_limits<S>::max() / S(2);
  for (int kind = 0; kind < 7; ++kind) {
    CoverageOptions<S> bad = opt;
    switch (kind) {
      case 0: bad.standoff_m = huge; break;  // 1e308: the first sweep leg was skipped
      case 1: bad.overrun_m = huge; break;
      case 2: bad.approach_height_m = huge; break;
      case 3: bad.sweep_speed_m_s = huge; break;
      case 4: bad.max_accel_m_s2 = std::numeric_limits<S>::min(); break;
      case 5: bad.exit_climb_m = huge; break;
      case 6: bad.yaw_rad = huge; break;
    }
    EXPECT_EQ(path->plan(panel, start, bad), Status::kInvalidParameter) << "kind " << kind;
    expect_plan_kept(*path, duration, legs);
  }
  // A start far outside any flight area: the approach leg's profile refuses it.
  EXPECT_EQ(path->plan(panel, Vector3<S>(huge, S(0), S(0)), opt), Status::kOutOfRange);
  expect_plan_kept(*path, duration, legs);
}

TYPED_TEST(PlanningTest, TrapezoidalProfileRefusesLengthsAndBoundsItsDurationCannotHold) {
  using S = TypeParam;
  pvcoat::planning::TrapezoidalProfile<S> prof;
  // A trapezoid: ramps of v / a = 1 s and 1 m cruise: T = 2 v / a + (L - v^2 / a) / v = 3 s.
  ASSERT_EQ(prof.plan(S(2), S(1), S(1)), Status::kOk);
  EXPECT_EQ(prof.duration_s, S(3));
  const S mx = std::numeric_limits<S>::max();
  // L = v = a = max: v^2 = inf <= a L = inf took the trapezoid and gave -inf.
  EXPECT_NE(prof.plan(mx, mx, mx), Status::kOk);
  EXPECT_NE(prof.plan(S(1), mx, S(1)), Status::kOk);
  EXPECT_NE(prof.plan(mx, S(1), S(1)), Status::kOk);
  EXPECT_NE(prof.plan(S(1), std::numeric_limits<S>::denorm_min(), S(1)), Status::kOk);
  EXPECT_NE(prof.plan(S(1), S(1), std::numeric_limits<S>::denorm_min()), Status::kOk);
  EXPECT_EQ(prof.duration_s, S(3));
  EXPECT_EQ(prof.length_m, S(2));
  // Inside the ranges every duration is finite and positive: the extreme corners.
  for (const S L : {S(1e-9), S(1e6)}) {
    for (const S v : {S(1e-6), S(1e3)}) {
      for (const S a : {S(1e-6), S(1e3)}) {
        ASSERT_EQ(prof.plan(L, v, a), Status::kOk);
        EXPECT_TRUE(std::isfinite(prof.duration_s) && prof.duration_s > S(0)) << L << " " << v << " " << a;
        EXPECT_TRUE(std::isfinite(prof.t_cruise_s) && prof.t_cruise_s >= S(0));
      }
    }
  }
}

// Issue 20, item 15: times near the largest value made the time in stage inf.
TYPED_TEST(PlanningTest, StageManagerRefusesTimesAndStatesWhoseDifferencesOverflow) {
  using S = TypeParam;
  pvcoat::mission::StageManager<S> sm;
  pvcoat::mission::StageInputs<S> in;
  pvcoat::mission::StageOutput<S> out;
  const S mx = std::numeric_limits<S>::max();
  in.t_s = -std::numeric_limits<double>::max();
  EXPECT_EQ(sm.step(in, out), Status::kOutOfRange);
  in.t_s = std::numeric_limits<double>::max();
  EXPECT_EQ(sm.step(in, out), Status::kOutOfRange);
  EXPECT_EQ(out.time_in_stage_s, S(0));
  in.t_s = 0.0;
  in.v_w.x() = mx;  // |v| was inf
  EXPECT_EQ(sm.step(in, out), Status::kOutOfRange);
  in.v_w.setZero();
  in.p_w.z() = -mx;
  EXPECT_EQ(sm.step(in, out), Status::kOutOfRange);
  EXPECT_EQ(sm.stage(), Stage::kIdle);
  // Inside the range: time in stage is the elapsed time since the stage began.
  in.p_w.setZero();
  in.t_s = -1e6;
  ASSERT_EQ(sm.step(in, out), Status::kOk);
  in.t_s = 1e6;
  ASSERT_EQ(sm.step(in, out), Status::kOk);
  EXPECT_EQ(out.time_in_stage_s, S(2e6));
  in.t_s = 2e12;  // beyond kMaxTime
  EXPECT_EQ(sm.step(in, out), Status::kOutOfRange);
}

// Time is double for every Scalar: on a Unix-time clock (1.8e9 s, where a
// float's ulp is 128 s) a float stage manager still resolves a 1 ms step.
TYPED_TEST(PlanningTest, StageManagerResolvesMillisecondsOnAUnixClockInEveryScalar) {
  using S = TypeParam;
  pvcoat::mission::StageManager<S> sm;
  pvcoat::mission::StageInputs<S> in;
  pvcoat::mission::StageOutput<S> out;
  in.t_s = 1.8e9;
  ASSERT_EQ(sm.step(in, out), Status::kOk);
  in.t_s = 1.8e9 + 0.001;
  ASSERT_EQ(sm.step(in, out), Status::kOk);
  // The double difference carries 2.4e-7 s of rounding at 1.8e9 s.
  EXPECT_NEAR(double(out.time_in_stage_s), 0.001, 1e-6);
  in.t_s = 1.8e9;  // back by 1 ms
  EXPECT_EQ(sm.step(in, out), Status::kOutOfOrder);
}


// ---------------------------------------------------------------------------
// Issue 19 (fuzz_coverage): the ends of the accepted ranges.

TEST(TrapezoidalProfileFuzzFound, EndsAtRestWhenItsRampsAreBelowTheDurationsRounding) {
  // 1e6 m at 1 mm/s with 1 mm/s^2 in float: 1 s ramps and a 1e9 s cruise, so
  // T = 2 t_acc + t_cruise rounds to t_acc + t_cruise and sample(T) took the
  // cruise branch (sd = v at the end). A rest-to-rest profile is at L, at rest,
  // at its end.
  pvcoat::planning::TrapezoidalProfile<float> p;
  ASSERT_EQ(p.plan(1e6f, 1e-3f, 1e-3f), Status::kOk);
  float s = -1.f, sd = -1.f, sdd = -1.f;
  p.sample(p.duration_s, s, sd, sdd);
  EXPECT_EQ(s, 1e6f);
  EXPECT_EQ(sd, 0.f);
  EXPECT_EQ(sdd, 0.f);
  // Where the ramps are resolved nothing changed: the middle of the decelerating
  // ramp of a 3 s trapezoid (ramps of 1 s) moves at a tau = 0.5 m/s.
  ASSERT_EQ(p.plan(2.f, 1.f, 1.f), Status::kOk);
  p.sample(2.5f, s, sd, sdd);
  EXPECT_FLOAT_EQ(sd, 0.5f);
  EXPECT_FLOAT_EQ(s, 2.f - 0.125f);
}

TEST(SweepSpacingFuzzFound, FootprintsTheComputationCannotResolveAreOutOfRange) {
  using pvcoat::payload::SingleJet;
  pvcoat::payload::SprayFootprint<float> fp;
  // sigma = 1e-12 m: every one of the 256 samples of a 5 mm period missed the
  // passes, D = 0 and the CV 0 / 0 = NaN with kOk.
  fp.sigma0_m = 1e-12f;
  fp.growth = 0.f;
  EXPECT_EQ(pvcoat::planning::cross_track_cv(fp, SingleJet<float>{}, 0.25f, 0.005f).status, Status::kOutOfRange);
  // sigma0 + growth h = inf: the densities were 0.
  fp.sigma0_m = 0.f;
  fp.growth = 3e38f;
  EXPECT_EQ(pvcoat::planning::cross_track_cv(fp, SingleJet<float>{}, 100.f, 0.05f).status, Status::kOutOfRange);
  // The spacing search with a 5 mm tolerance window over a 1e-300 m footprint
  // converted 1.6e300 grid steps to int: now refused at once.
  pvcoat::payload::SprayFootprint<double> fd;
  fd.sigma0_m = 1e-300;
  fd.growth = 0.0;
  EXPECT_NE(pvcoat::planning::max_spacing_for_cv(fd, SingleJet<double>{}, 0.25, 0.25).status, Status::kOk);
  // sigma = DBL_MIN: densities of 1 / sigma squared to inf, CV = NaN.
  fd.sigma0_m = std::numeric_limits<double>::min();
  fd.growth = std::numeric_limits<double>::min();
  EXPECT_EQ(pvcoat::planning::cross_track_cv(fd, SingleJet<double>{}, 1.0, fd.sigma0_m).status, Status::kOutOfRange);
  // A 1 m bar over a 10 um footprint at 10 um spacing: 1e5 passes reach each
  // sample (a call of minutes); refused.
  pvcoat::payload::NozzleBar<double> bar;
  ASSERT_EQ(bar.configure(2, 1.0), Status::kOk);
  fd.sigma0_m = 1e-5;
  fd.growth = 0.0;
  EXPECT_EQ(pvcoat::planning::cross_track_cv(fd, bar, 0.25, 1e-5).status, Status::kOutOfRange);
  EXPECT_EQ(pvcoat::planning::max_spacing_for_cv(fd, bar, 0.25, 0.25).status, Status::kOutOfRange);
  // Up to `samples` sigma the CV is computed, and for passes that no longer
  // overlap it is the one of disjoint Gaussians: mean D = 1 / d, mean D^2 =
  // (1 / d) int g^2 = 1 / (2 sqrt(pi) sigma d), so CV^2 = d / (2 sqrt(pi) sigma) - 1.
  fd.sigma0_m = 0.0;
  fd.growth = 0.05;
  const double sigma = 0.05 * 0.25, d = 100 * sigma;
  const auto cv = pvcoat::planning::cross_track_cv(fd, SingleJet<double>{}, 0.25, d);
  ASSERT_EQ(cv.status, Status::kOk);
  EXPECT_NEAR(cv.value, std::sqrt(d / (2 * std::sqrt(kPiD) * sigma) - 1), 1e-9);
  EXPECT_EQ(pvcoat::planning::cross_track_cv(fd, SingleJet<double>{}, 0.25, 257 * sigma).status, Status::kOutOfRange);
  // A 10 m footprint: the largest spacing is within cross_track_cv's (0, 10] m
  // (the bisection after the scan reached 10.6 m).
  pvcoat::payload::SprayFootprint<float> wide;
  wide.sigma0_m = 10.f;
  wide.growth = 0.f;
  const auto d_wide = pvcoat::planning::max_spacing_for_cv(wide, SingleJet<float>{}, 0.25f, 0.01f);
  ASSERT_EQ(d_wide.status, Status::kOk);
  EXPECT_LE(d_wide.value, 10.f);
  EXPECT_EQ(pvcoat::planning::cross_track_cv(wide, SingleJet<float>{}, 0.25f, d_wide.value).status, Status::kOk);
  // sigma = 1.737 m with 18 samples: the scan's last grid point (by ceil) lay
  // at 10.096 m.
  pvcoat::payload::SprayFootprint<float> mid;
  mid.sigma0_m = 1e-12f;
  mid.growth = 1.f;
  pvcoat::planning::SweepSpacingOptions<float> o18;
  o18.samples = 18;
  o18.spacing_tolerance_m = 0.f;
  const auto d_mid = pvcoat::planning::max_spacing_for_cv(mid, SingleJet<float>{}, 1.73693526f, 1.f, o18);
  ASSERT_EQ(d_mid.status, Status::kOk);
  EXPECT_LE(d_mid.value, 10.f);
}


TEST(LiquidBudgetFuzzFound, FlowScalesOutsideTheirRangeAreRefused) {
  // s_q = DBL_MIN gave every unheld speed L s_q / tau = 0 and max_flow_ratio =
  // v_max / 0 = inf with kCapacityFull; the plan is left untouched instead.
  Panel<double> panel;
  ASSERT_EQ(panel.from_centre(Vector3<double>(0, 0, 0), 1.1, 2.3, 0.1), Status::kOk);
  CoverageOptions<double> opt;
  auto path = std::make_unique<CoveragePath<double>>();
  ASSERT_EQ(path->plan(panel, Vector3<double>(-1, -1, 1), opt), Status::kOk);
  pvcoat::payload::BlowdownModel<double> model;
  ASSERT_EQ(model.configure(pvcoat::payload::TankSpec<double>{}, pvcoat::payload::BlowdownParams<double>{}),
            Status::kOk);
  auto lp = std::make_unique<pvcoat::planning::LiquidPlan<double, 256>>();
  lp->max_flow_ratio = 42.0;
  const pvcoat::planning::ApplicationOptions<double> app;
  EXPECT_EQ(pvcoat::planning::plan_liquid(*path, opt, model, 100e-6, std::numeric_limits<double>::min(), app, *lp),
            Status::kInvalidParameter);
  EXPECT_EQ(pvcoat::planning::plan_liquid(*path, opt, model, 100e-6, 1e4, app, *lp), Status::kInvalidParameter);
  EXPECT_EQ(lp->max_flow_ratio, 42.0);
  // Inside the range every ratio is finite.
  const pvcoat::Status s = pvcoat::planning::plan_liquid(*path, opt, model, 100e-6, 1e-3, app, *lp);
  ASSERT_TRUE(s == Status::kOk || s == Status::kCapacityFull);
  EXPECT_TRUE(std::isfinite(lp->max_flow_ratio) && std::isfinite(lp->min_flow_ratio));
}

}  // namespace
