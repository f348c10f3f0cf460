// Tests of pvcoat/planning/liquid_budget.hpp and the per-sweep speeds and
// tank-load ranges of planning/coverage_path.hpp: the film each sweep gets
// when the planned valve windows are played through the tank model's own
// time stepping (payload::BlowdownModel::advance, an independent solution of
// the ODE the planner inverts in closed form or by quadrature), the budget
// against its analytic value, infeasible plans, the split into tank loads,
// the speed limit, bad input and allocations.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <limits>
#include <memory>

#include "pvcoat/payload/blowdown_model.hpp"
#include "pvcoat/planning/coverage_path.hpp"
#include "pvcoat/planning/fleet.hpp"
#include "pvcoat/planning/liquid_budget.hpp"
#include "support/alloc_counter.hpp"

namespace {

using pvcoat::Status;
using pvcoat::Vector3;
using pvcoat::geometry::Panel;
using pvcoat::payload::BlowdownModel;
using pvcoat::payload::BlowdownParams;
using pvcoat::payload::TankSpec;
using pvcoat::planning::ApplicationOptions;
using pvcoat::planning::CoverageOptions;
using pvcoat::planning::CoveragePath;
using pvcoat::planning::LiquidPlan;
using pvcoat::planning::LiquidPolicy;
using pvcoat::planning::plan_liquid;

template <typename S>
class LiquidBudgetTest : public ::testing::Test {};
using LiquidScalars = ::testing::Types<float, double>;
TYPED_TEST_SUITE(LiquidBudgetTest, LiquidScalars, );

constexpr int kLegs = 64;

/// A 1.0 m (up the slope) x 1.2 m panel tilted 12.4 deg, 15 cm sweeps: with
/// the paper's tank (150 ml at 240 kPa) a 60 um film needs 72 ml and the
/// speeds (L1) stay within (L2)'s 0.55 m/s.
template <typename S>
struct LiquidSetup {
  Panel<S> panel;
  CoverageOptions<S> cov;
  BlowdownModel<S> model;
  Vector3<S> start = Vector3<S>(S(-1), S(-1), S(0.2));
  explicit LiquidSetup(S polytropic = S(1)) {
    EXPECT_EQ(panel.from_centre(Vector3<S>(S(0.5), S(0.2), S(0.6)), S(1.2), S(1.0), S(12.4 * 3.14159265358979 / 180.0),
                                S(0.3)),
              Status::kOk);
    cov.swath_m = S(0.15);
    BlowdownParams<S> bp;
    bp.polytropic_exponent = polytropic;
    bp.max_step_s = S(0.002);
    EXPECT_EQ(model.configure(TankSpec<S>{}, bp), Status::kOk);
  }
  S full() const { return model.liquid_m3(model.initial_state()); }
};

/// Film (um) each flown sweep of `path` receives when its valve flow times are
/// played through the model's time stepping from `liquid_m3`.
template <typename S>
std::array<double, kLegs> played_films(const CoveragePath<S, kLegs>& path, const BlowdownModel<S>& model,
                                       S liquid_m3, S flow_scale = S(1)) {
  std::array<double, kLegs> film{};
  auto x = model.state_at_liquid(liquid_m3);
  for (int i = 0; i < path.flown_sweep_count(); ++i) {
    const auto& w = path.valve_window(i);
    const S before = model.liquid_m3(x);
    x = model.advance(x, flow_scale * w.flow_s);
    film[static_cast<std::size_t>(i)] =
        1e6 * double(before - model.liquid_m3(x)) / (double(path.sweep_spacing_m()) * double(w.on_panel_m));
  }
  return film;
}

double cv_of(const std::array<double, kLegs>& v, int n) {
  double m = 0.0, s2 = 0.0;
  for (int i = 0; i < n; ++i) m += v[static_cast<std::size_t>(i)];
  m /= n;
  for (int i = 0; i < n; ++i) s2 += (v[static_cast<std::size_t>(i)] - m) * (v[static_cast<std::size_t>(i)] - m);
  return std::sqrt(s2 / n) / m;
}

template <typename S>
S rel_tol() {
  // Float: the closed form's Newton solve stops at sqrt(eps) of du and the
  // series step at 1e-4 relative; double: the quadrature / RK4 of the n = 1.4
  // model (Simpson 200 panels, RK4 2 ms) agree to ~1e-6.
  return std::is_same<S, float>::value ? S(2e-3) : S(1e-4);
}

TYPED_TEST(LiquidBudgetTest, SpeedsThatFollowTheFlowKeepTheFilmWhileThePressureFalls) {
  using S = TypeParam;
  for (S n : {S(1), S(1.4)}) {
    LiquidSetup<S> su(n);
    auto geo = std::make_unique<CoveragePath<S, kLegs>>();
    ASSERT_EQ(geo->plan(su.panel, su.start, su.cov), Status::kOk);
    ApplicationOptions<S> ao;
    ao.policy = LiquidPolicy::kTargetFilm;
    ao.film_um = S(60);
    LiquidPlan<S, kLegs> lp;
    ASSERT_EQ(plan_liquid(*geo, su.cov, su.model, su.full(), S(1), ao, lp), Status::kOk);
    EXPECT_EQ(lp.sweeps_fed, geo->sweep_count());
    EXPECT_EQ(lp.speed_limited, 0);
    EXPECT_EQ(lp.loads, 1);
    auto flown = std::make_unique<CoveragePath<S, kLegs>>();
    ASSERT_EQ(flown->plan(su.panel, su.start, su.cov, lp.speed_m_s.data(), lp.sweeps), Status::kOk);
    ASSERT_EQ(flown->flown_sweep_count(), geo->sweep_count());
    for (int k = 0; k < flown->flown_sweep_count(); ++k) {
      const auto& w = flown->valve_window(k);
      // Cruise over the whole crossing: the flow time is L / v.
      EXPECT_NEAR(w.flow_s, w.on_panel_m / lp.speed_m_s[static_cast<std::size_t>(k)], rel_tol<S>() * w.flow_s);
    }
    // The speeds fall with the pressure ...
    EXPECT_LT(lp.speed_m_s[static_cast<std::size_t>(lp.sweeps - 1)], S(0.8) * lp.speed_m_s[0]) << "n " << n;
    // ... so that every sweep gets the film, played through the model's own stepping.
    const auto film = played_films(*flown, su.model, su.full());
    for (int k = 0; k < flown->flown_sweep_count(); ++k) {
      EXPECT_NEAR(film[static_cast<std::size_t>(k)], 60.0, 60.0 * double(rel_tol<S>())) << "sweep " << k << " n " << n;
    }
    const double cv_follow = cv_of(film, flown->flown_sweep_count());
    // The same path at one speed: the film falls with the flow (sqrt of the
    // gauge pressure, which falls by more than half over 72 ml).
    CoverageOptions<S> fixed = su.cov;
    fixed.sweep_speed_m_s = lp.speed_m_s[0];
    ASSERT_EQ(geo->plan(su.panel, su.start, fixed), Status::kOk);
    const double cv_fixed = cv_of(played_films(*geo, su.model, su.full()), geo->flown_sweep_count());
    EXPECT_LT(cv_follow, double(rel_tol<S>()));
    EXPECT_GT(cv_fixed, 0.05) << "n " << n;
    EXPECT_GT(cv_fixed, 20.0 * cv_follow);
  }
}

TYPED_TEST(LiquidBudgetTest, BudgetIsTheReleasableLiquidAndRefusesAFilmBeyondIt) {
  using S = TypeParam;
  LiquidSetup<S> su;
  auto geo = std::make_unique<CoveragePath<S, kLegs>>();
  ASSERT_EQ(geo->plan(su.panel, su.start, su.cov), Status::kOk);
  ApplicationOptions<S> ao;
  ao.policy = LiquidPolicy::kTargetFilm;
  ao.film_um = S(300);  // 45 ml per 1 m sweep, 360 ml in all
  LiquidPlan<S, kLegs> lp;
  EXPECT_EQ(plan_liquid(*geo, su.cov, su.model, su.full(), S(1), ao, lp), Status::kCapacityFull);
  // Unclamped (no sweep at a speed limit at the largest film), the thickest
  // film is the budget over the strips' area: (1 - reserve)(V - V_stall) / sum d L_k.
  double area = 0.0;
  for (int k = 0; k < geo->sweep_count(); ++k) area += double(geo->sweep_spacing_m()) * double(geo->valve_window(k).on_panel_m);
  const double budget = (1.0 - double(ao.reserve_fraction)) * double(su.full() - su.model.stall_liquid_m3());
  EXPECT_NEAR(double(lp.budget_m3), budget, 1e-6 * budget);
  EXPECT_NEAR(double(lp.max_film_um), 1e6 * budget / area, 1e6 * budget / area * double(rel_tol<S>()));
  EXPECT_LT(lp.sweeps_fed, lp.sweeps);
  EXPECT_GT(lp.sweeps_fed, 0);
  EXPECT_LE(double(lp.release_m3), double(lp.budget_m3));
  // Loads: 360 ml at about 140 ml a load (sweeps at the speed floor take less).
  EXPECT_GE(lp.loads, 2);
  EXPECT_LE(lp.loads, 4);
  // A film whose single sweep asks for more than a tank holds needs no count
  // of loads: none would do.
  ao.film_um = S(2000);  // 300 ml in one sweep
  LiquidPlan<S, kLegs> none;
  EXPECT_EQ(plan_liquid(*geo, su.cov, su.model, su.full(), S(1), ao, none), Status::kCapacityFull);
  EXPECT_EQ(none.sweeps_fed, 0);
  EXPECT_EQ(none.loads, 0);
  // Just below the maximum it fits, just above it does not.
  ao.film_um = lp.max_film_um * S(0.999);
  LiquidPlan<S, kLegs> below;
  EXPECT_EQ(plan_liquid(*geo, su.cov, su.model, su.full(), S(1), ao, below), Status::kOk);
  ao.film_um = lp.max_film_um * S(1.001);
  EXPECT_EQ(plan_liquid(*geo, su.cov, su.model, su.full(), S(1), ao, below), Status::kCapacityFull);
  // kFitTank thins the film to the maximum and feeds every sweep.
  ao.policy = LiquidPolicy::kFitTank;
  ao.film_um = S(2000);
  LiquidPlan<S, kLegs> fit;
  EXPECT_EQ(plan_liquid(*geo, su.cov, su.model, su.full(), S(1), ao, fit), Status::kOk);
  EXPECT_EQ(fit.planned_film_um, lp.max_film_um);
  EXPECT_EQ(fit.sweeps_fed, fit.sweeps);
  EXPECT_NEAR(double(fit.release_m3), double(fit.budget_m3), 1e-3 * double(fit.budget_m3));
  // A target the tank feeds is kept as asked.
  ao.film_um = S(30);
  EXPECT_EQ(plan_liquid(*geo, su.cov, su.model, su.full(), S(1), ao, fit), Status::kOk);
  EXPECT_EQ(fit.planned_film_um, S(30));
}

TYPED_TEST(LiquidBudgetTest, PlanSplitIntoTankLoadsResumesWithTheNextSweep) {
  using S = TypeParam;
  LiquidSetup<S> su;
  auto whole = std::make_unique<CoveragePath<S, kLegs>>();
  ASSERT_EQ(whole->plan(su.panel, su.start, su.cov), Status::kOk);
  ApplicationOptions<S> ao;
  ao.policy = LiquidPolicy::kTargetFilm;
  ao.film_um = S(150);  // about twice what one tank feeds over this panel
  LiquidPlan<S, kLegs> first;
  ASSERT_EQ(plan_liquid(*whole, su.cov, su.model, su.full(), S(1), ao, first), Status::kCapacityFull);
  ASSERT_GT(first.sweeps_fed, 0);
  ASSERT_EQ(first.loads, 2);
  CoverageOptions<S> load1 = su.cov;
  load1.sweep_limit = first.sweeps_fed;
  auto p1 = std::make_unique<CoveragePath<S, kLegs>>();
  ASSERT_EQ(p1->plan(su.panel, su.start, load1, first.speed_m_s.data(), first.sweeps), Status::kOk);
  EXPECT_EQ(p1->flown_sweep_count(), first.sweeps_fed);
  // The first load's sweeps get the film through the model's stepping.
  const auto f1 = played_films(*p1, su.model, su.full());
  for (int k = 0; k < p1->flown_sweep_count(); ++k) EXPECT_NEAR(f1[static_cast<std::size_t>(k)], 150.0, 150.0 * double(rel_tol<S>()));
  // Refilled: plan the rest from the sweep after the last one flown.
  CoverageOptions<S> load2 = su.cov;
  load2.first_sweep = first.sweeps_fed;
  LiquidPlan<S, kLegs> second;
  ASSERT_EQ(plan_liquid(*whole, load2, su.model, su.full(), S(1), ao, second), Status::kOk);
  EXPECT_EQ(second.first_sweep, first.sweeps_fed);
  EXPECT_EQ(second.sweeps_fed, whole->sweep_count() - first.sweeps_fed);
  auto p2 = std::make_unique<CoveragePath<S, kLegs>>();
  ASSERT_EQ(p2->plan(su.panel, su.start, load2, second.speed_m_s.data(), second.sweeps), Status::kOk);
  ASSERT_EQ(p1->flown_sweep_count() + p2->flown_sweep_count(), whole->sweep_count());
  EXPECT_EQ(p2->first_sweep(), first.sweeps_fed);
  // Together the loads fly each sweep line of the whole plan once.
  auto sweep_line = [](const CoveragePath<S, kLegs>& p, int sweep) {
    for (int i = 0; i < p.leg_count(); ++i) {
      if (p.leg(i).kind == pvcoat::planning::LegKind::kSweep && p.leg(i).sweep == sweep) return i;
    }
    return -1;
  };
  for (int k = 0; k < whole->sweep_count(); ++k) {
    const auto& part = k < first.sweeps_fed ? *p1 : *p2;
    const int a = sweep_line(*whole, k), b = sweep_line(part, k);
    ASSERT_GE(a, 0);
    ASSERT_GE(b, 0) << "sweep " << k;
    EXPECT_EQ(sweep_line(k < first.sweeps_fed ? *p2 : *p1, k), -1);
    // Same line: the start points lie on it and the directions agree up to the
    // boustrophedon's alternation (a resumed plan starts from its own end).
    const Vector3<S> d = whole->leg(a).dir_w;
    const Vector3<S> off = part.leg(b).start_w - whole->leg(a).start_w;
    EXPECT_LT((off - d * d.dot(off)).norm(), S(1e-4));
    EXPECT_GT(std::abs(d.dot(part.leg(b).dir_w)), S(1) - S(1e-5));
  }
}

TYPED_TEST(LiquidBudgetTest, SpeedLimitAndFlowScale) {
  using S = TypeParam;
  LiquidSetup<S> su;
  auto geo = std::make_unique<CoveragePath<S, kLegs>>();
  ASSERT_EQ(geo->plan(su.panel, su.start, su.cov), Status::kOk);
  ApplicationOptions<S> ao;
  ao.policy = LiquidPolicy::kTargetFilm;
  ao.film_um = S(60);
  LiquidPlan<S, kLegs> one, two;
  ASSERT_EQ(plan_liquid(*geo, su.cov, su.model, su.full(), S(1), ao, one), Status::kOk);
  // (L2): cruise must be reached within the overrun.
  EXPECT_NEAR(one.max_speed_m_s, std::sqrt(S(2) * su.cov.max_accel_m_s2 * su.cov.overrun_m), S(1e-6));
  // With a settle time: accelerating, then cruising settle_s, uses the overrun.
  {
    ApplicationOptions<S> settle = ao;
    settle.settle_s = S(0.5);
    LiquidPlan<S, kLegs> st;
    ASSERT_EQ(plan_liquid(*geo, su.cov, su.model, su.full(), S(1), settle, st), Status::kOk);
    const S v = st.max_speed_m_s;
    EXPECT_LT(v, one.max_speed_m_s);
    EXPECT_NEAR(v * v / (S(2) * su.cov.max_accel_m_s2) + v * settle.settle_s, su.cov.overrun_m,
                S(10) * rel_tol<S>() * su.cov.overrun_m);
    settle.settle_s = S(-0.1);
    EXPECT_EQ(plan_liquid(*geo, su.cov, su.model, su.full(), S(1), settle, st), Status::kInvalidParameter);
  }
  // Twice the flow (a flow scale of 2, time-scaled model): the same liquid in
  // half the time, so every speed doubles where no limit binds.
  ao.max_sweep_speed_m_s = S(100);
  CoverageOptions<S> fast = su.cov;
  fast.overrun_m = S(2.0);  // (L2) 2 m/s
  ASSERT_EQ(plan_liquid(*geo, fast, su.model, su.full(), S(1), ao, one), Status::kOk);
  ASSERT_EQ(plan_liquid(*geo, fast, su.model, su.full(), S(2), ao, two), Status::kOk);
  ASSERT_EQ(one.speed_limited, 0);
  ASSERT_EQ(two.speed_limited, 0);
  for (int k = 0; k < one.sweeps; ++k) {
    EXPECT_NEAR(two.speed_m_s[static_cast<std::size_t>(k)], S(2) * one.speed_m_s[static_cast<std::size_t>(k)],
                rel_tol<S>() * one.speed_m_s[static_cast<std::size_t>(k)]);
  }
  // A thin film needs speeds beyond (L2): those sweeps fly at the limit and
  // get more than the film (what the model releases in L / v_max).
  ao.max_sweep_speed_m_s = S(1);
  ao.film_um = S(10);
  LiquidPlan<S, kLegs> thin;
  ASSERT_EQ(plan_liquid(*geo, su.cov, su.model, su.full(), S(1), ao, thin), Status::kOk);
  EXPECT_GT(thin.speed_limited, 0);
  for (int k = 0; k < thin.sweeps; ++k) {
    const auto kk = static_cast<std::size_t>(k);
    EXPECT_LE(thin.speed_m_s[kk], thin.max_speed_m_s);
    if (thin.speed_m_s[kk] >= thin.max_speed_m_s * S(0.999999)) {
      EXPECT_GT(thin.film_um[kk], S(10));
    } else {
      EXPECT_NEAR(thin.film_um[kk], S(10), S(10) * rel_tol<S>());
    }
  }
}

TYPED_TEST(LiquidBudgetTest, NozzleFlowRatioIsWhereNoSweepIsHeldToASpeedLimit) {
  // (L3): a thin film needs sweeps faster than (L2) from a full tank; a
  // nozzle of max_flow_ratio times the flow (the model's flow scale, which
  // stretches its time exactly as a smaller orifice would) lays it with no
  // sweep held, and the films played through the model's own stepping are the
  // target; 2 % more flow and the first sweep is held again. Likewise below
  // min_flow_ratio the slowest sweep is held to the speed floor.
  using S = TypeParam;
  LiquidSetup<S> su;
  auto geo = std::make_unique<CoveragePath<S, kLegs>>();
  ASSERT_EQ(geo->plan(su.panel, su.start, su.cov), Status::kOk);
  ApplicationOptions<S> ao;
  ao.policy = LiquidPolicy::kTargetFilm;
  ao.film_um = S(10);
  ao.min_sweep_speed_m_s = S(0.05);
  LiquidPlan<S, kLegs> thin, sized, over, under;
  ASSERT_EQ(plan_liquid(*geo, su.cov, su.model, su.full(), S(1), ao, thin), Status::kOk);
  ASSERT_GT(thin.speed_limited, 0);
  ASSERT_GT(thin.max_flow_ratio, S(0));
  ASSERT_LT(thin.max_flow_ratio, S(1));
  ASSERT_LT(thin.min_flow_ratio, thin.max_flow_ratio);
  const S r = thin.max_flow_ratio * S(0.999);
  ASSERT_EQ(plan_liquid(*geo, su.cov, su.model, su.full(), r, ao, sized), Status::kOk);
  EXPECT_EQ(sized.speed_limited, 0);
  EXPECT_EQ(sized.sweeps_fed, sized.sweeps);
  // The fastest sweep now flies at the limit, less the 0.1 % margin.
  S v_hi = S(0);
  for (int k = 0; k < sized.sweeps; ++k) v_hi = std::fmax(v_hi, sized.speed_m_s[static_cast<std::size_t>(k)]);
  EXPECT_NEAR(v_hi, S(0.999) * sized.max_speed_m_s, S(20) * rel_tol<S>() * sized.max_speed_m_s);
  auto flown = std::make_unique<CoveragePath<S, kLegs>>();
  ASSERT_EQ(flown->plan(su.panel, su.start, su.cov, sized.speed_m_s.data(), sized.sweeps), Status::kOk);
  const auto played = played_films(*flown, su.model, su.full(), r);
  for (int k = 0; k < sized.sweeps; ++k) {
    EXPECT_NEAR(played[static_cast<std::size_t>(k)], 10.0, 10.0 * double(rel_tol<S>())) << "sweep " << k;
  }
  ASSERT_EQ(plan_liquid(*geo, su.cov, su.model, su.full(), thin.max_flow_ratio * S(1.02), ao, over), Status::kOk);
  EXPECT_GT(over.speed_limited, 0);
  ASSERT_EQ(plan_liquid(*geo, su.cov, su.model, su.full(), thin.min_flow_ratio * S(0.98), ao, under), Status::kOk);
  EXPECT_GT(under.speed_limited, 0);
}

TYPED_TEST(LiquidBudgetTest, BadInputIsRefusedAndChangesNothing) {
  using S = TypeParam;
  LiquidSetup<S> su;
  auto geo = std::make_unique<CoveragePath<S, kLegs>>();
  ApplicationOptions<S> ao;
  LiquidPlan<S, kLegs> lp;
  lp.sweeps = -7;  // a marker: untouched on refusal
  EXPECT_EQ(plan_liquid(*geo, su.cov, su.model, su.full(), S(1), ao, lp), Status::kNotInitialized);
  ASSERT_EQ(geo->plan(su.panel, su.start, su.cov), Status::kOk);
  const S nan = std::numeric_limits<S>::quiet_NaN();
  EXPECT_EQ(plan_liquid(*geo, su.cov, su.model, nan, S(1), ao, lp), Status::kNonFinite);
  EXPECT_EQ(plan_liquid(*geo, su.cov, su.model, su.full(), nan, ao, lp), Status::kNonFinite);
  EXPECT_EQ(plan_liquid(*geo, su.cov, su.model, S(-1e-6), S(1), ao, lp), Status::kInvalidParameter);
  EXPECT_EQ(plan_liquid(*geo, su.cov, su.model, su.full(), S(0), ao, lp), Status::kInvalidParameter);
  ApplicationOptions<S> bad = ao;
  bad.film_um = S(0);
  EXPECT_EQ(plan_liquid(*geo, su.cov, su.model, su.full(), S(1), bad, lp), Status::kInvalidParameter);
  bad = ao;
  bad.min_sweep_speed_m_s = bad.max_sweep_speed_m_s;
  EXPECT_EQ(plan_liquid(*geo, su.cov, su.model, su.full(), S(1), bad, lp), Status::kInvalidParameter);
  bad = ao;
  bad.reserve_fraction = nan;
  EXPECT_EQ(plan_liquid(*geo, su.cov, su.model, su.full(), S(1), bad, lp), Status::kNonFinite);
  CoverageOptions<S> past = su.cov;
  past.first_sweep = geo->sweep_count();
  EXPECT_EQ(plan_liquid(*geo, past, su.model, su.full(), S(1), ao, lp), Status::kOutOfRange);
  CoverageOptions<S> no_overrun = su.cov;  // (L2): no distance to reach a cruise in
  no_overrun.overrun_m = S(0);
  EXPECT_EQ(plan_liquid(*geo, no_overrun, su.model, su.full(), S(1), ao, lp), Status::kOutOfRange);
  // A path that is itself one tank load is not the whole panel's geometry.
  CoverageOptions<S> part = su.cov;
  part.sweep_limit = 2;
  auto partial = std::make_unique<CoveragePath<S, kLegs>>();
  ASSERT_EQ(partial->plan(su.panel, su.start, part), Status::kOk);
  EXPECT_EQ(plan_liquid(*partial, su.cov, su.model, su.full(), S(1), ao, lp), Status::kNotInitialized);
  EXPECT_EQ(lp.sweeps, -7);
  // An empty tank feeds nothing: a Status, and the plan says so.
  EXPECT_EQ(plan_liquid(*geo, su.cov, su.model, S(0), S(1), ao, lp), Status::kCapacityFull);
  EXPECT_EQ(lp.sweeps_fed, 0);
  EXPECT_EQ(lp.max_film_um, S(0));

  // The path's own checks on per-sweep speeds and ranges keep the old plan.
  const S duration = geo->duration_s();
  std::array<S, kLegs> v{};
  v.fill(S(0.3));
  EXPECT_EQ(geo->plan(su.panel, su.start, su.cov, v.data(), geo->sweep_count() - 1), Status::kInvalidParameter);
  v[1] = nan;
  EXPECT_EQ(geo->plan(su.panel, su.start, su.cov, v.data(), kLegs), Status::kNonFinite);
  v[1] = S(0);
  EXPECT_EQ(geo->plan(su.panel, su.start, su.cov, v.data(), kLegs), Status::kInvalidParameter);
  CoverageOptions<S> neg = su.cov;
  neg.first_sweep = -1;
  EXPECT_EQ(geo->plan(su.panel, su.start, neg), Status::kInvalidParameter);
  EXPECT_EQ(geo->plan(su.panel, su.start, past), Status::kOutOfRange);
  EXPECT_EQ(geo->duration_s(), duration);
  EXPECT_EQ(geo->flown_sweep_count(), geo->sweep_count());
}

TEST(LiquidBudget, PlanningAllocatesNothing) {
  LiquidSetup<double> su;
  auto geo = std::make_unique<CoveragePath<double, kLegs>>();
  ASSERT_EQ(geo->plan(su.panel, su.start, su.cov), Status::kOk);
  auto lp = std::make_unique<LiquidPlan<double, kLegs>>();
  ApplicationOptions<double> ao;
  Status s = Status::kNotInitialized;
  const std::size_t n = pvcoat::testing::allocations_in([&] {
    s = plan_liquid(*geo, su.cov, su.model, su.full(), 1.0, ao, *lp);
    if (s == Status::kOk) s = geo->plan(su.panel, su.start, su.cov, lp->speed_m_s.data(), lp->sweeps);
  });
  EXPECT_EQ(s, Status::kOk);
  EXPECT_EQ(n, 0u);
}

TEST(Fleet, ThePaperEstimateIsOnTheOrderOf1e5PanelsPerVehicle) {
  // Paper Sec. VI: three minutes per panel, ~40 % up-time, daylight only,
  // recoat every 8 years. With nothing else counted, (F1) is the count of
  // three-minute slots in the working hours of 8 years.
  pvcoat::planning::FleetOptions<double> fo;
  fo.transit_s = 0.0;
  fo.refill_s = 0.0;
  fo.battery_swap_s = 0.0;
  fo.daylight_h_per_day = 12.0;
  pvcoat::planning::FleetEstimate<double> e;
  ASSERT_EQ(pvcoat::planning::fleet_estimate(180.0, 50e-6, 150e-6, fo, e), Status::kOk);
  const double working_hours = 8.0 * 365.25 * 12.0 * 0.4;
  EXPECT_NEAR(e.panels_per_vehicle, working_hours * 60.0 / 3.0, 1e-9 * e.panels_per_vehicle);
  EXPECT_GE(e.panels_per_vehicle, 1e5);
  EXPECT_LT(e.panels_per_vehicle, 1e6);
  // Each cost enters as its share: a panel that takes a whole tank pays one
  // refill, a flight of one battery pays one swap.
  fo.refill_s = 60.0;
  ASSERT_EQ(pvcoat::planning::fleet_estimate(180.0, 150e-6, 150e-6, fo, e), Status::kOk);
  EXPECT_NEAR(e.time_per_panel_s, 240.0, 1e-12);
  fo.refill_s = 0.0;
  fo.battery_swap_s = 100.0;
  fo.battery_flight_s = 180.0;
  ASSERT_EQ(pvcoat::planning::fleet_estimate(180.0, 0.0, 150e-6, fo, e), Status::kOk);
  EXPECT_NEAR(e.time_per_panel_s, 280.0, 1e-12);
  EXPECT_NEAR(e.panels_per_day * 365.25 * 8.0, e.panels_per_vehicle, 1e-9 * e.panels_per_vehicle);
  // Bad input leaves the estimate alone.
  const pvcoat::planning::FleetEstimate<double> kept = e;
  EXPECT_EQ(pvcoat::planning::fleet_estimate(std::nan(""), 0.0, 150e-6, fo, e), Status::kNonFinite);
  EXPECT_EQ(pvcoat::planning::fleet_estimate(0.0, 0.0, 150e-6, fo, e), Status::kInvalidParameter);
  EXPECT_EQ(pvcoat::planning::fleet_estimate(180.0, -1e-6, 150e-6, fo, e), Status::kInvalidParameter);
  EXPECT_EQ(pvcoat::planning::fleet_estimate(180.0, 0.0, 0.0, fo, e), Status::kInvalidParameter);
  fo.uptime_fraction = 1.5;
  EXPECT_EQ(pvcoat::planning::fleet_estimate(180.0, 0.0, 150e-6, fo, e), Status::kInvalidParameter);
  EXPECT_EQ(e.time_per_panel_s, kept.time_per_panel_s);
}

}  // namespace
