// Tests of the mass-depletion estimators (payload/) and the simulated tank
// (sim/tank_plant.hpp): analytic and independently integrated solutions,
// exact valve-time integration, identification from a simulated bench test,
// and closed-loop flights in sim::Plant for the thrust-based correction.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "pvcoat/allocation/mixer.hpp"
#include "pvcoat/payload.hpp"
#include "pvcoat/sim/plant.hpp"
#include "pvcoat/sim/random.hpp"
#include "pvcoat/sim/tank_plant.hpp"
#include "support/alloc_counter.hpp"

namespace {

using namespace pvcoat;  // NOLINT: test file

template <typename S>
class PayloadTest : public ::testing::Test {};
using Scalars = ::testing::Types<float, double>;
struct ScalarName {
  template <typename T>
  static std::string GetName(int) {
    return std::is_same<T, float>::value ? "float" : "double";
  }
};
// A name generator as third argument keeps clang's -Wgnu-zero-variadic-macro-arguments quiet.
TYPED_TEST_SUITE(PayloadTest, Scalars, ScalarName);

template <typename S>
constexpr bool kIsFloat = std::is_same<S, float>::value;

// ---------------------------------------------------------------------------
// An independent reference for the isothermal blowdown: the liquid-volume ODE
//   dV/dt = -Cd A sqrt(2 (p0 u0 / (Vc - V) - pa) / rho)
// integrated in long double with classical RK4 at 1 ms (global error
// O(h^4) ~ 1e-12 relative, far below every tolerance used against it).
long double reference_liquid(const payload::TankSpec<double>& t, double cda, double open_s,
                             double n_poly = 1.0, double step_s = 1e-3) {
  using LD = long double;
  const LD vc = LD(t.container_volume_m3), u0 = LD(t.initial_gas_m3());
  const LD p0 = LD(t.initial_gauge_pressure_pa) + LD(t.ambient_pressure_pa);
  const LD pa = LD(t.ambient_pressure_pa), rho = LD(t.fluid_density_kg_m3);
  const LD n = LD(n_poly), c = LD(cda);
  auto f = [&](LD v) -> LD {
    if (v <= 0) return 0;
    const LD dp = p0 * std::pow(u0 / (vc - v), n) - pa;
    return dp > 0 ? -c * std::sqrt(LD(2) * dp / rho) : LD(0);
  };
  LD v = LD(t.initial_liquid_m3);
  const int steps = static_cast<int>(std::ceil(open_s / step_s));
  const LD h = LD(open_s) / LD(steps);
  for (int i = 0; i < steps && v > 0; ++i) {
    const LD k1 = f(v), k2 = f(v + h / 2 * k1), k3 = f(v + h / 2 * k2), k4 = f(v + h * k3);
    v += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
  }
  return v > 0 ? v : 0;
}

TEST(BlowdownModel, ClosedFormMatchesIndependentOdeSolution) {
  payload::BlowdownModel<double> m;
  const payload::TankSpec<double> tank;
  const double cda = m.params().cd_area_m2;
  const double t_empty = m.open_time_between_s(tank.initial_liquid_m3, 0.0);
  ASSERT_GT(t_empty, 0.0);
  for (double frac : {0.01, 0.1, 0.3, 0.5, 0.8, 0.99}) {
    const double tau = frac * t_empty;
    const auto x = m.advance(m.initial_state(), tau);
    const double ref = static_cast<double>(reference_liquid(tank, cda, tau));
    // Newton stops at sqrt(eps) relative step, i.e. ~1e-16 relative error after
    // quadratic convergence; 1e-12 m^3 (1 nl) leaves room for the reference.
    EXPECT_NEAR(m.liquid_m3(x), ref, 1e-12) << "tau " << tau;
    // Flow is (B1) at the state: independent recomputation from p = p0 u0 / u.
    const double u = tank.container_volume_m3 - ref;
    const double p = (tank.initial_gauge_pressure_pa + tank.ambient_pressure_pa) *
                     tank.initial_gas_m3() / u;
    EXPECT_NEAR(m.flow_m3_s(x), cda * std::sqrt(2.0 * (p - tank.ambient_pressure_pa) / 1000.0),
                1e-6 * m.flow_m3_s(x));
  }
  // Empty exactly at the closed-form time (B3): just before it liquid is left.
  EXPECT_GT(m.liquid_m3(m.advance(m.initial_state(), t_empty * (1 - 1e-6))), 0.0);
  EXPECT_TRUE(m.empty(m.advance(m.initial_state(), t_empty * (1 + 1e-6))));
  // The reference reaches empty at the same time to within its 1 ms step.
  EXPECT_GT(reference_liquid(tank, cda, t_empty - 2e-3), 0.0L);
  EXPECT_EQ(reference_liquid(tank, cda, t_empty + 2e-3), 0.0L);
  // The pressure drop the issue predicts: 100 ml at 240 kPa gauge expanding to
  // 250 ml ends at p0 u0 / Vc - pa = 341.3 * 0.4 - 101.3 = 35.2 kPa gauge.
  const auto end = m.state_at_liquid(1e-12);
  EXPECT_NEAR(m.gauge_pressure_pa(end), 341325.0 * 0.4 - 101325.0, 1.0);
}

// Found by tests/fuzz/fuzz_payload.cpp: an empty tank at zero overpressure
// sits at the stall volume u = beta of (B3), where the difference form is
// 0 / 0, so the open time for no change of liquid was NaN.
template <typename S>
void expect_no_change_takes_no_time(S polytropic_exponent) {
  payload::BlowdownParams<S> bp;
  bp.polytropic_exponent = polytropic_exponent;
  payload::TankSpec<S> tank;
  payload::BlowdownModel<S> m;
  ASSERT_EQ(m.configure(tank, bp), Status::kOk);
  for (S v : {tank.initial_liquid_m3, S(100e-6), S(60e-6)}) EXPECT_EQ(m.open_time_between_s(v, v), S(0));
  tank.initial_liquid_m3 = S(0);
  tank.initial_gauge_pressure_pa = S(0);
  ASSERT_EQ(m.configure(tank, bp), Status::kOk);
  EXPECT_EQ(m.open_time_between_s(S(0), S(0)), S(0));
  EXPECT_EQ(m.open_time_between_s(S(0), S(-1e-6)), S(-1));  // beyond the tank: cannot get there
}

TEST(BlowdownModel, OpenTimeForNoChangeIsZeroEvenAtTheStallVolume) {
  expect_no_change_takes_no_time<double>(1.0);
  expect_no_change_takes_no_time<float>(1.0f);
  expect_no_change_takes_no_time<double>(1.4);
}

// Found by tests/fuzz/fuzz_payload.cpp: near the stall the loop-rate Taylor
// series was taken outside its range (its -A tau^2 / 4 term beat q tau), and
// with 1e-6 Pa of overpressure one second of open valve put 15.5 ul of liquid
// BACK into the tank. Liquid only leaves, and (B2) stops it at p = p_amb,
// where u = u0 p0 / p_amb: the gas volume stays in [u0, u0 p0 / p_amb].
TEST(BlowdownModel, AdvanceNearTheStallNeverPutsLiquidBack) {
  payload::TankSpec<double> tank;
  tank.initial_gauge_pressure_pa = 1e-6;
  payload::BlowdownModel<double> m;
  ASSERT_EQ(m.configure(tank, payload::BlowdownParams<double>{}), Status::kOk);
  const auto x0 = m.initial_state();
  const double u0 = tank.initial_gas_m3();
  const double u_stall = u0 * (tank.initial_gauge_pressure_pa + tank.ambient_pressure_pa) / tank.ambient_pressure_pa;
  for (double tau : {1e-4, 1e-3, 2e-3, 1e-2, 0.1, 1.0}) {
    const auto x = m.advance(x0, tau);
    EXPECT_GE(x.gas_m3, u0) << "tau " << tau;
    EXPECT_LE(x.gas_m3, u_stall * (1 + 1e-15)) << "tau " << tau;
    EXPECT_LE(m.liquid_m3(x), tank.initial_liquid_m3) << "tau " << tau;
  }
}

TEST(BlowdownModel, PolytropicRk4MatchesIndependentOdeSolution) {
  payload::BlowdownParams<double> bp;
  bp.polytropic_exponent = 1.3;
  payload::BlowdownModel<double> m;
  ASSERT_EQ(m.configure(payload::TankSpec<double>{}, bp), Status::kOk);
  for (double tau : {1.0, 10.0, 30.0, 50.0}) {
    const auto x = m.advance(m.initial_state(), tau);
    // Reference at 5 ms (error ~(h / T)^4 ~ 1e-12 relative).
    const double ref = static_cast<double>(reference_liquid(m.tank(), bp.cd_area_m2, tau, 1.3, 5e-3));
    // RK4 at 10 ms on a smooth ODE: relative error ~ (h / T)^4 << 1e-6.
    EXPECT_NEAR(m.liquid_m3(x), ref, 1e-6 * m.tank().initial_liquid_m3) << tau;
    // (B2) holds along the (u, p) integration: p u^n stays p0 u0^n.
    const double inv = x.pressure_pa * std::pow(x.gas_m3, 1.3);
    const double inv0 = m.initial_state().pressure_pa * std::pow(m.initial_state().gas_m3, 1.3);
    EXPECT_NEAR(inv / inv0, 1.0, 1e-8);
  }
  // Simpson time-to-liquid agrees with the forward integration.
  const double t60 = m.open_time_between_s(150e-6, 60e-6);
  EXPECT_NEAR(static_cast<double>(reference_liquid(m.tank(), bp.cd_area_m2, t60, 1.3, 5e-3)), 60e-6, 2e-9);
}

// Issue 20, item 5: an open time beyond INT_MAX RK4 steps (a clock jump) is
// integrated with the bounded 1e5 steps, not through an out-of-range cast.
TEST(BlowdownModel, OpenTimeBeyondIntStepsUsesTheBoundedStepCount) {
  payload::BlowdownParams<double> bp;
  bp.polytropic_exponent = 1.4;
  bp.cd_area_m2 = 1e-10;   // 1750x the default's drain time: ~1.4e5 s
  bp.max_step_s = 1e-6;    // 1e4 s / 1e-6 s = 1e10 steps > INT_MAX
  payload::BlowdownModel<double> m;
  ASSERT_EQ(m.configure(payload::TankSpec<double>{}, bp), Status::kOk);
  const double tau = 1e4;
  const auto x = m.advance(m.initial_state(), tau);
  // 1e5 steps of tau / 1e5 = 0.1 s: exactly the model with that step.
  payload::BlowdownParams<double> coarse = bp;
  coarse.max_step_s = tau / 1e5;
  payload::BlowdownModel<double> mc;
  ASSERT_EQ(mc.configure(payload::TankSpec<double>{}, coarse), Status::kOk);
  const auto y = mc.advance(mc.initial_state(), tau);
  EXPECT_EQ(x.gas_m3, y.gas_m3);
  EXPECT_EQ(x.pressure_pa, y.pressure_pa);
  // And it is the ODE's solution: the independent reference at 5 ms, and (B2).
  const double ref = static_cast<double>(reference_liquid(m.tank(), bp.cd_area_m2, tau, 1.4, 5e-3));
  EXPECT_NEAR(m.liquid_m3(x), ref, 1e-6 * m.tank().initial_liquid_m3);
  EXPECT_GT(m.liquid_m3(x), 0.0);
  EXPECT_NEAR(x.pressure_pa * std::pow(x.gas_m3, 1.4) /
                  (m.initial_state().pressure_pa * std::pow(m.initial_state().gas_m3, 1.4)),
              1.0, 1e-8);
  // A step below 1 us is outside the accepted range.
  bp.max_step_s = 1e-7;
  EXPECT_EQ(bp.validate(), Status::kInvalidParameter);
}

TYPED_TEST(PayloadTest, ClockJumpToUnixTimeEndsAtTheStallVolume) {
  using S = TypeParam;
  payload::BlowdownParams<S> bp;
  bp.polytropic_exponent = S(1.4);
  payload::BlowdownModel<S> m;
  ASSERT_EQ(m.configure(payload::TankSpec<S>{}, bp), Status::kOk);
  // Open since t = 0, now 1.7e9 s: the flow has long stopped where the
  // adiabatic gas reaches ambient pressure, (B2): u_stall = u0 (p0 / pa)^(1/n).
  const auto x = m.advance(m.initial_state(), S(1.7e9));
  EXPECT_TRUE(std::isfinite(x.gas_m3) && std::isfinite(x.pressure_pa));
  EXPECT_TRUE(m.exhausted(x));
  const payload::TankSpec<double> t;
  const double p0 = t.initial_gauge_pressure_pa + t.ambient_pressure_pa;
  const double u_stall = t.initial_gas_m3() * std::pow(p0 / t.ambient_pressure_pa, 1 / 1.4);
  ASSERT_LT(u_stall, t.container_volume_m3);  // liquid is left behind
  const double tol = kIsFloat<S> ? 1e-10 : 1e-15;
  EXPECT_NEAR(double(m.liquid_m3(x)), t.container_volume_m3 - u_stall, tol);
  EXPECT_NEAR(double(m.gauge_pressure_pa(x)), 0.0, kIsFloat<S> ? 0.1 : 1e-8);
  // The estimator's model-only prediction over the same jump: the mass the
  // tank keeps at the stall, m_dry + rho (V_c - u_stall).
  payload::ThrustCorrectedMassEstimator<S> est;
  ASSERT_EQ(est.configure(payload::TankSpec<S>{}, bp, payload::ValveLatency<S>{},
                          payload::ThrustCorrectionOptions<S>{}),
            Status::kOk);
  ASSERT_EQ(est.command_valve(0.0, true), Status::kOk);
  ASSERT_EQ(est.predict(1.7e9), Status::kOk);  // the clock is double in both builds (valve_timer.hpp)
  const double m_stall = t.dry_mass_kg + t.fluid_density_kg_m3 * (t.container_volume_m3 - u_stall);
  EXPECT_NEAR(double(est.mass_kg()), m_stall, kIsFloat<S> ? 1e-4 : 1e-9);
}

// A refill between sorties restarts each estimator's tank at the refilled
// liquid; the same 10 s of open valve then release what they released from
// the first fill (the model is autonomous in the tank state, B2-B3), and bad
// input changes nothing.
template <typename Est>
void check_refill(Est& est, double fill_m3) {
  using S = decltype(est.remaining_liquid_m3());
  const double v0 = double(est.remaining_liquid_m3());
  ASSERT_EQ(est.command_valve(1.0, true), Status::kOk);
  ASSERT_EQ(est.command_valve(11.0, false), Status::kOk);
  if constexpr (std::is_same_v<Est, payload::ThrustCorrectedMassEstimator<S>>) {
    ASSERT_EQ(est.predict(12.0), Status::kOk);
  } else {
    ASSERT_EQ(est.update(12.0), Status::kOk);
  }
  const double first_release = v0 - double(est.remaining_liquid_m3());
  ASSERT_GT(first_release, 1e-6);
  const double left = double(est.remaining_liquid_m3());
  // Bad input: nothing changes.
  EXPECT_EQ(est.refill(13.0, std::numeric_limits<S>::quiet_NaN()), Status::kNonFinite);
  EXPECT_EQ(est.refill(std::nan(""), S(fill_m3)), Status::kNonFinite);
  EXPECT_EQ(est.refill(13.0, S(0)), Status::kOutOfRange);
  EXPECT_EQ(est.refill(13.0, S(-1e-6)), Status::kOutOfRange);
  EXPECT_EQ(est.refill(13.0, S(1.01 * fill_m3)), Status::kOutOfRange);
  EXPECT_EQ(est.refill(11.5, S(fill_m3)), Status::kOutOfOrder);  // before the last input (12 s)
  EXPECT_EQ(double(est.remaining_liquid_m3()), left);
  EXPECT_EQ(est.time_s(), 12.0);
  ASSERT_EQ(est.refill(13.0, S(fill_m3)), Status::kOk);
  EXPECT_NEAR(double(est.remaining_liquid_m3()), v0, 1e-12);
  EXPECT_EQ(est.time_s(), 13.0);
  ASSERT_EQ(est.command_valve(14.0, true), Status::kOk);
  // While the valve passes liquid a refill is refused.
  EXPECT_EQ(est.refill(14.5, S(fill_m3)), Status::kNotInitialized);
  ASSERT_EQ(est.command_valve(24.0, false), Status::kOk);
  if constexpr (std::is_same_v<Est, payload::ThrustCorrectedMassEstimator<S>>) {
    ASSERT_EQ(est.predict(25.0), Status::kOk);
  } else {
    ASSERT_EQ(est.update(25.0), Status::kOk);
  }
  const double second_release = v0 - double(est.remaining_liquid_m3());
  const double tol = (kIsFloat<S> ? 1e-4 : 1e-10) * first_release;
  EXPECT_NEAR(second_release, first_release, tol);
}

TYPED_TEST(PayloadTest, RefillRestartsEachEstimatorsTankAndRefusesBadInput) {
  using S = TypeParam;
  const payload::TankSpec<S> tank;
  const payload::ValveLatency<S> lat{S(0.01), S(0.02)};
  const double fill = double(tank.initial_liquid_m3);
  {
    payload::BlowdownMassEstimator<S> est;
    ASSERT_EQ(est.configure(tank, payload::BlowdownParams<S>{}, lat), Status::kOk);
    check_refill(est, fill);
  }
  {
    payload::ConstantFlowMassEstimator<S> est;
    ASSERT_EQ(est.configure(tank, payload::kDefaultFlowRateM3PerS<S>, lat), Status::kOk);
    check_refill(est, fill);
    // Eq. (7) from the refill: f times the 10 s open (the latencies cancel
    // but for their difference, 10 ms).
    EXPECT_NEAR(fill - double(est.remaining_liquid_m3()), double(est.flow_rate_m3_s()) * 10.01,
                kIsFloat<S> ? 1e-9 : 1e-15);
  }
  {
    payload::ThrustCorrectedMassEstimator<S> est;
    payload::ThrustCorrectionOptions<S> p;
    ASSERT_EQ(est.configure(tank, payload::BlowdownParams<S>{}, lat, p), Status::kOk);
    const double k_flow = double(est.flow_scale());
    check_refill(est, fill);
    // The nozzle's flow scale is kept; the mass is weighed again.
    EXPECT_EQ(double(est.flow_scale()), k_flow);
    ASSERT_EQ(est.refill(26.0, S(0.5 * fill)), Status::kOk);
    EXPECT_NEAR(double(est.mass_kg()), double(tank.dry_mass_kg) + double(tank.fluid_density_kg_m3) * 0.5 * fill,
                kIsFloat<S> ? 1e-6 : 1e-12);
    EXPECT_NEAR(double(est.sigma_mass_kg()), double(p.sigma_mass_kg), 1e-7);
    for (int i = 1; i < 4; ++i) EXPECT_EQ(double(est.covariance()(0, i)), 0.0);
  }
}

// Issue 20, item 14: the constant-flow fit never returns kOk with f = inf.
TYPED_TEST(PayloadTest, ConstantFlowFitRefusesSamplesBeyondPhysicalRanges) {
  using S = TypeParam;
  // V(t) = V0 - f t exactly: the least-squares slope is f.
  S t[10], v[10];
  for (int i = 0; i < 10; ++i) {
    t[i] = S(i);
    v[i] = S(1.5e-4) - S(2e-6) * S(i);
  }
  const auto ok = payload::fit_constant_flow(t, v, 10, S(20));
  ASSERT_EQ(ok.status, Status::kOk);
  EXPECT_NEAR(double(ok.value), 2e-6, kIsFloat<S> ? 1e-11 : 1e-17);
  // One absurd reading (1e308 m^3 in double, 3e38 in float): f was inf.
  v[9] = -std::numeric_limits<S>::max() / S(2);
  EXPECT_EQ(payload::fit_constant_flow(t, v, 10, S(20)).status, Status::kOutOfRange);
  v[9] = S(1.5e-4) - S(2e-6) * S(9);
  t[9] = S(2e6);
  EXPECT_EQ(payload::fit_constant_flow(t, v, 10, S(20)).status, Status::kOutOfRange);
}

// Found by tests/fuzz/fuzz_payload.cpp: TankSpec::validate() checked signs
// only, so a 1.8e308 m^3 container filled to 2/3 configured an estimator whose
// mass was inf (and a denormal one a NaN open time). At the largest accepted
// tank the mass is still dry + rho V0.
TYPED_TEST(PayloadTest, TankSpecRefusesTanksBeyondPhysicalRangesAndKeepsTheEstimator) {
  using S = TypeParam;
  payload::TankSpec<S> big;
  big.container_volume_m3 = S(1);
  big.initial_liquid_m3 = S(0.6);
  big.fluid_density_kg_m3 = S(2e4);
  big.dry_mass_kg = S(1e3);
  ASSERT_EQ(big.validate(), Status::kOk);
  payload::ConstantFlowMassEstimator<S> cf;
  payload::BlowdownMassEstimator<S> bd;
  ASSERT_EQ(cf.configure(big, S(1e-3)), Status::kOk);
  ASSERT_EQ(bd.configure(big, payload::BlowdownParams<S>{}), Status::kOk);
  EXPECT_EQ(cf.mass_kg(), S(1e3) + S(2e4) * S(0.6));  // mass conservation, exact at the fill
  EXPECT_NEAR(double(bd.mass_kg()), double(cf.mass_kg()), 1e-6 * double(cf.mass_kg()));
  ASSERT_EQ(cf.configure(payload::TankSpec<S>{}, S(1e-6)), Status::kOk);
  const S m0 = cf.mass_kg();
  auto bad = [](auto change) {
    payload::TankSpec<S> t;
    change(t);
    return t;
  };
  const payload::TankSpec<S> huge = bad([](payload::TankSpec<S>& t) {
    t.container_volume_m3 = std::numeric_limits<S>::max();
    t.initial_liquid_m3 = std::numeric_limits<S>::max() / S(1.5);
  });
  for (const payload::TankSpec<S>& t :
       {huge, bad([](payload::TankSpec<S>& x) {
          x.container_volume_m3 = std::numeric_limits<S>::denorm_min() * S(4);
          x.initial_liquid_m3 = std::numeric_limits<S>::denorm_min();
        }),
        bad([](payload::TankSpec<S>& x) { x.fluid_density_kg_m3 = S(1e30); }),
        bad([](payload::TankSpec<S>& x) { x.fluid_density_kg_m3 = S(1e-30); }),
        bad([](payload::TankSpec<S>& x) { x.ambient_pressure_pa = S(1e-30); }),
        bad([](payload::TankSpec<S>& x) { x.initial_gauge_pressure_pa = S(1e30); }),
        bad([](payload::TankSpec<S>& x) { x.dry_mass_kg = S(1e30); }),
        bad([](payload::TankSpec<S>& x) { x.dry_mass_kg = std::numeric_limits<S>::denorm_min(); })}) {
    EXPECT_EQ(t.validate(), Status::kInvalidParameter);
    EXPECT_EQ(cf.configure(t, S(1e-6)), Status::kInvalidParameter);
    EXPECT_EQ(cf.mass_kg(), m0);
  }
  payload::BlowdownParams<S> wide;
  wide.cd_area_m2 = S(1e30);  // the flow Cd A sqrt(2 dP / rho) would be inf in float
  EXPECT_EQ(wide.validate(), Status::kInvalidParameter);
}

TYPED_TEST(PayloadTest, ValveTimerKeepsADoubleClockSoAFloatBuildResolvesPulsesAtUnixTime) {
  using S = TypeParam;
  payload::ValveTimer<S> v;
  const payload::ValveLatency<S> lat{S(0.010), S(0.010)};
  // Unix time: a float timestamp there has an ulp of 128 s. The clock is
  // double (ulp 2.4e-7 s at 1.7e9 s), so a 30 ms pulse, (t_c + d_c) - (t_o +
  // d_o), comes out to two ulp of the timestamps in both builds.
  const double t0 = 1.7e9;
  ASSERT_EQ(v.configure(lat, t0), Status::kOk);
  ASSERT_EQ(v.command(t0 + 1.0, true), Status::kOk);
  ASSERT_EQ(v.command(t0 + 1.03, false), Status::kOk);
  S out = S(-1);
  ASSERT_EQ(v.open_time_s(t0 + 2.0, out), Status::kOk);
  EXPECT_NEAR(double(out), 0.03, 1e-6);
  EXPECT_TRUE(v.flowing(t0 + 1.035));   // 5 ms after the close command, inside d_c
  EXPECT_FALSE(v.flowing(t0 + 1.045));
  EXPECT_EQ(v.last_command_time_s(), t0 + 1.03);
  // At the end of the accepted range a 30 ms pulse is still resolved to one
  // ulp (2^-11 s = 0.49 ms) per edge: 30 ms +- 1 ms; beyond it, kOutOfRange.
  const double t1 = payload::ValveTimer<S>::kMaxTime - 10.0;
  ASSERT_EQ(v.configure(lat, t1 - 1.0), Status::kOk);
  ASSERT_EQ(v.command(t1, true), Status::kOk);
  ASSERT_EQ(v.command(t1 + 0.03, false), Status::kOk);
  out = S(-1);
  ASSERT_EQ(v.open_time_s(t1 + 1.0, out), Status::kOk);
  EXPECT_NEAR(double(out), 0.03, 1e-3);
  EXPECT_EQ(v.command(payload::ValveTimer<S>::kMaxTime * 2.0, true), Status::kOutOfRange);
  EXPECT_EQ(v.configure(lat, -payload::ValveTimer<S>::kMaxTime * 2.0), Status::kOutOfRange);
}

TYPED_TEST(PayloadTest, BlowdownAdvanceIsASemigroup) {
  using S = TypeParam;
  payload::BlowdownModel<S> m;
  // Advancing by many short steps equals one long step: the closed form has
  // no step-size error. Float: each of the 5000 steps rounds u to half an ulp
  // (ulp of 1.6e-4 m^3 is 1.5e-11 m^3): at most 5000 * 0.73e-11 = 3.6e-8.
  auto x = m.initial_state();
  for (int i = 0; i < 5000; ++i) x = m.advance(x, S(0.004));
  const auto y = m.advance(m.initial_state(), S(20));
  const S tol = kIsFloat<S> ? S(3.6e-8) : S(1e-13);
  EXPECT_NEAR(m.liquid_m3(x), m.liquid_m3(y), tol);
  // And float agrees with the double reference to float precision.
  const double ref = static_cast<double>(reference_liquid(payload::TankSpec<double>{}, 1.75e-7, 20.0));
  EXPECT_NEAR(static_cast<double>(m.liquid_m3(y)), ref, kIsFloat<S> ? 1e-10 : 1e-12);
}

// ---------------------------------------------------------------------------
TYPED_TEST(PayloadTest, PaperModelIntegratesManyShortPulsesExactly) {
  using S = TypeParam;
  const payload::TankSpec<S> tank;
  const S f = S(2e-6);
  const payload::ValveLatency<S> lat{S(0.012), S(0.020)};
  payload::ConstantFlowMassEstimator<S> est;
  ASSERT_EQ(est.configure(tank, f, lat), Status::kOk);
  // 2000 pulses of 1..40 ms open and 1..60 ms closed, updates at 500 Hz that
  // fall anywhere inside them. Reference: the sum of effective pulse lengths
  // max(0, len + d_c - d_o) in double, from the same (rounded) timestamps.
  sim::Random rng(7);
  double t = 0.1, t_next_update = 0.002;
  double expected_open = 0.0;
  int updates = 0;
  auto update_until = [&](double t_end) {
    while (t_next_update < t_end) {
      ASSERT_EQ(est.update(double(S(t_next_update))), Status::kOk);
      t_next_update += 0.002;
      ++updates;
    }
  };
  double prev_close_eff = -1.0;
  for (int i = 0; i < 2000; ++i) {
    const S to = S(t);
    t += rng.uniform(0.001, 0.040);
    const S tc = S(t);
    t += rng.uniform(0.001, 0.060);
    update_until(double(to));
    ASSERT_EQ(est.command_valve(double(to), true), Status::kOk);
    update_until(double(tc));
    ASSERT_EQ(est.command_valve(double(tc), false), Status::kOk);
    const double a = double(to) + double(lat.open_delay_s), b = double(tc) + double(lat.close_delay_s);
    // The close delay (20 ms) can outlast a gap shorter than 8 ms: merge.
    const double start = std::max(a, prev_close_eff);
    if (b > start) expected_open += b - start;
    prev_close_eff = std::max(prev_close_eff, b);
  }
  ASSERT_EQ(est.update(double(S(t + 1.0))), Status::kOk);
  EXPECT_GT(updates, 10000);
  // Float: each timestamp difference carries one rounding of |t| < 128 s
  // (ulp 7.6e-6 s); 4000 of them as a random walk ~ 5e-4 s, bound 2e-3 s.
  const double tol_s = kIsFloat<S> ? 2e-3 : 1e-9;
  EXPECT_NEAR(double(est.open_time_s()), expected_open, tol_s);
  // Paper eq. (7), independently: m0 - rho f dt (the total stays above empty).
  ASSERT_LT(double(f) * expected_open, double(tank.initial_liquid_m3));
  EXPECT_NEAR(double(est.mass_kg()),
              double(tank.initial_mass_kg()) - 1000.0 * double(f) * expected_open,
              1000.0 * double(f) * tol_s + (kIsFloat<S> ? 2e-6 : 1e-12));
}

TYPED_TEST(PayloadTest, ValveLatencyAndMerging) {
  using S = TypeParam;
  payload::ValveTimer<S> v;
  ASSERT_EQ(v.configure({S(0.015), S(0.005)}), Status::kOk);
  S out;
  // A 5 ms pulse with 15 ms pull-in and 5 ms drop-out passes nothing.
  ASSERT_EQ(v.command(1.0, true), Status::kOk);
  ASSERT_EQ(v.command(1.005, false), Status::kOk);
  ASSERT_EQ(v.open_time_s(2.0, out), Status::kOk);
  EXPECT_NEAR(out, S(0), S(1e-6));
  // A 1 s pulse passes 1 - 0.015 + 0.005 s.
  ASSERT_EQ(v.command(3.0, true), Status::kOk);
  EXPECT_FALSE(v.flowing(3.01));
  EXPECT_TRUE(v.flowing(3.02));
  ASSERT_EQ(v.command(4.0, false), Status::kOk);
  EXPECT_TRUE(v.flowing(4.004));
  EXPECT_FALSE(v.flowing(4.006));
  ASSERT_EQ(v.open_time_s(5.0, out), Status::kOk);
  EXPECT_NEAR(out, S(0.990), S(1e-5));
  // Half-way through a pulse the open time grows with t.
  ASSERT_EQ(v.command(6.0, true), Status::kOk);
  ASSERT_EQ(v.open_time_s(6.515, out), Status::kOk);
  EXPECT_NEAR(out, S(0.990 + 0.5), S(1e-5));
  // Out of order and non-finite are rejected, the log unchanged.
  EXPECT_EQ(v.command(5.9, false), Status::kOutOfOrder);
  EXPECT_EQ(v.command(double(std::numeric_limits<S>::quiet_NaN()), false), Status::kNonFinite);
  EXPECT_EQ(v.open_time_s(5.0, out), Status::kOutOfOrder);
  EXPECT_TRUE(v.commanded_open());
  ASSERT_EQ(v.open_time_s(6.515, out), Status::kOk);
  EXPECT_NEAR(out, S(1.490), S(1e-5));
  EXPECT_EQ(v.configure({S(-1), S(0)}), Status::kInvalidParameter);
}

// ---------------------------------------------------------------------------
// The microsecond time policy (payload/time_base.hpp): the flight
// controller's integer clock, with no double in a float build.

// A valve sequence in integer microseconds: 2000 pulses of 1..40 ms open and
// 1..60 ms closed (so that 20 ms of close delay merges some), updates every
// 2 ms that fall anywhere inside them. `t0_us` offsets every stamp.
struct UsEvent {
  std::int64_t t_us;
  int kind;  // 0 update, 1 open, 2 close
};
std::vector<UsEvent> valve_sequence_us(std::int64_t t0_us, unsigned seed) {
  sim::Random rng(seed);
  std::vector<UsEvent> ev;
  std::int64_t t = 100000, next_update = 2000;
  auto updates_until = [&](std::int64_t t_end) {
    for (; next_update < t_end; next_update += 2000) ev.push_back({t0_us + next_update, 0});
  };
  for (int i = 0; i < 2000; ++i) {
    const std::int64_t to = t;
    t += std::int64_t(rng.uniform(1000.0, 40000.0));
    const std::int64_t tc = t;
    t += std::int64_t(rng.uniform(1000.0, 60000.0));
    updates_until(to);
    ev.push_back({t0_us + to, 1});
    updates_until(tc);
    ev.push_back({t0_us + tc, 2});
  }
  updates_until(t + 1000000);
  return ev;
}

// The exact open time of such a sequence: pulses [t_o + d_o, t_c + d_c],
// merged where one starts before the last has stopped, summed in int64.
std::int64_t exact_open_us(const std::vector<UsEvent>& ev, std::int64_t d_open_us, std::int64_t d_close_us) {
  std::int64_t sum = 0, prev_end = std::numeric_limits<std::int64_t>::min(), start = 0;
  for (const UsEvent& e : ev) {
    if (e.kind == 1) start = std::max(e.t_us + d_open_us, prev_end);
    if (e.kind == 2) {
      const std::int64_t end = e.t_us + d_close_us;
      if (end > start) sum += end - start;
      prev_end = std::max(prev_end, end);
    }
  }
  return sum;
}

TYPED_TEST(PayloadTest, MicrosecondOpenTimeIsTheExactIntegerSumOfThePulses) {
  using S = TypeParam;
  using Us = payload::MicrosecondTime;
  // 12 ms and 20 ms are whole microseconds in float too (0.012f * 1e6 =
  // 12000.0004, rounded at configure()), so the reference is exact.
  const payload::ValveLatency<S> lat{S(0.012), S(0.020)};
  // At 1.7e15 us (Unix time in us), where a float stamp in seconds has an
  // ulp of 128 s and a double one of 0.24 us: the integer clock is exact
  // anywhere in its range.
  for (std::int64_t t0 : {std::int64_t(0), std::int64_t(1700000000000000)}) {
    const auto ev = valve_sequence_us(t0, 11);
    payload::ValveTimer<S, Us> v;
    ASSERT_EQ(v.configure(lat, t0), Status::kOk);
    for (const UsEvent& e : ev) {
      if (e.kind != 0) {
        ASSERT_EQ(v.command(e.t_us, e.kind == 1), Status::kOk);
      }
    }
    const std::int64_t expected = exact_open_us(ev, 12000, 20000);
    ASSERT_GT(expected, std::int64_t(30000000));  // > 2^24 us: beyond float's exact integers
    std::int64_t open_us = -1;
    ASSERT_EQ(v.open_time(ev.back().t_us, open_us), Status::kOk);
    EXPECT_EQ(open_us, expected);
    // In Scalar seconds: one conversion of the exact sum, within 1 ulp.
    S open_s = S(-1);
    ASSERT_EQ(v.open_time_s(ev.back().t_us, open_s), Status::kOk);
    const double ref_s = double(expected) / 1e6;
    EXPECT_NEAR(double(open_s), ref_s, ref_s * double(std::numeric_limits<S>::epsilon()));
  }
}

TYPED_TEST(PayloadTest, MicrosecondAndSecondsEstimatorsAgreeOnTheSameValveSequence) {
  using S = TypeParam;
  using Us = payload::MicrosecondTime;
  const payload::TankSpec<S> tank;
  const S f = S(2e-6);
  const payload::ValveLatency<S> lat{S(0.012), S(0.020)};
  payload::ConstantFlowMassEstimator<S> paper_s;
  payload::ConstantFlowMassEstimator<S, Us> paper_us;
  payload::BlowdownMassEstimator<S> blow_s;
  payload::BlowdownMassEstimator<S, Us> blow_us;
  payload::ThrustCorrectedMassEstimator<S> corr_s;
  payload::ThrustCorrectedMassEstimator<S, Us> corr_us;
  ASSERT_EQ(paper_s.configure(tank, f, lat), Status::kOk);
  ASSERT_EQ(paper_us.configure(tank, f, lat), Status::kOk);
  ASSERT_EQ(blow_s.configure(tank, payload::BlowdownParams<S>{}, lat), Status::kOk);
  ASSERT_EQ(blow_us.configure(tank, payload::BlowdownParams<S>{}, lat), Status::kOk);
  const payload::ThrustCorrectionOptions<S> opt;
  ASSERT_EQ(corr_s.configure(tank, payload::BlowdownParams<S>{}, lat, opt), Status::kOk);
  ASSERT_EQ(corr_us.configure(tank, payload::BlowdownParams<S>{}, lat, opt), Status::kOk);
  const auto ev = valve_sequence_us(0, 5);
  int n_updates = 0;
  for (const UsEvent& e : ev) {
    // The seconds stamp the flight stack would pass: one rounding of the
    // integer (|t| < 200 s: 1.4e-14 s).
    const double t_s = double(e.t_us) * 1e-6;
    if (e.kind == 0) {
      ASSERT_EQ(paper_s.update(t_s), Status::kOk);
      ASSERT_EQ(paper_us.update(e.t_us), Status::kOk);
      ASSERT_EQ(blow_s.update(t_s), Status::kOk);
      ASSERT_EQ(blow_us.update(e.t_us), Status::kOk);
      ASSERT_EQ(corr_s.predict(t_s), Status::kOk);
      ASSERT_EQ(corr_us.predict(e.t_us), Status::kOk);
      ++n_updates;
    } else {
      ASSERT_EQ(paper_s.command_valve(t_s, e.kind == 1), Status::kOk);
      ASSERT_EQ(paper_us.command_valve(e.t_us, e.kind == 1), Status::kOk);
      ASSERT_EQ(blow_s.command_valve(t_s, e.kind == 1), Status::kOk);
      ASSERT_EQ(blow_us.command_valve(e.t_us, e.kind == 1), Status::kOk);
      ASSERT_EQ(corr_s.command_valve(t_s, e.kind == 1), Status::kOk);
      ASSERT_EQ(corr_us.command_valve(e.t_us, e.kind == 1), Status::kOk);
    }
  }
  EXPECT_EQ(paper_us.time(), ev.back().t_us);
  EXPECT_EQ(paper_s.time_s(), double(ev.back().t_us) * 1e-6);
  const double open = double(exact_open_us(ev, 12000, 20000)) / 1e6;
  ASSERT_LT(double(f) * open, double(tank.initial_liquid_m3));  // the tank never empties
  // Open time. Double: each of the 4000 pulse edges carries the stamps'
  // rounding (1.4e-14 s): below 1e-10 s. Float: both are the exact total to
  // within a few ulp (the seconds log Kahan-sums float pulse lengths, each
  // rounded once; the microsecond one rounds the exact sum once): 4 ulp of
  // the ~40 s total (ulp 3.8e-6 s).
  const double eps = double(std::numeric_limits<S>::epsilon());
  const double tol_open = kIsFloat<S> ? 4 * eps * open : 1e-10;
  EXPECT_NEAR(double(paper_us.open_time_s()), open, tol_open);
  EXPECT_NEAR(double(paper_s.open_time_s()), open, tol_open);
  EXPECT_NEAR(double(blow_us.open_time_s()), open, tol_open);
  // Paper eq. (7): the open-time difference times rho f, plus the rounding
  // of the masses themselves (half an ulp of 1.6 kg each).
  const double m_ulp = eps * 2.0;
  EXPECT_NEAR(double(paper_us.mass_kg()), double(paper_s.mass_kg()), 1000.0 * double(f) * 2 * tol_open + m_ulp);
  // Blowdown and the filter's prediction: advanced once per update by the
  // open-time increment; each advance rounds the gas volume to half an ulp
  // (BlowdownAdvanceIsASemigroup: 0.73e-11 m^3 in float), independently in
  // the two estimators, so at most 2 per update in liquid; and the increments
  // themselves differ by the open-time rounding above, times the flow
  // (<= 3.9e-6 m^3/s).
  const double tol_liquid = double(n_updates) * 2 * (kIsFloat<S> ? 0.73e-11 : 1.4e-20) + 3.9e-6 * 2 * tol_open;
  EXPECT_NEAR(double(blow_us.remaining_liquid_m3()), double(blow_s.remaining_liquid_m3()), tol_liquid);
  EXPECT_NEAR(double(corr_us.remaining_liquid_m3()), double(corr_s.remaining_liquid_m3()), tol_liquid);
  std::printf("[us vs s, %s] open time %.9f s: |us - exact| %.2e s, |s - exact| %.2e s; liquid |us - s| blowdown "
              "%.2e, filter %.2e m^3 (tolerance %.2e)\n",
              kIsFloat<S> ? "float" : "double", open, std::abs(double(paper_us.open_time_s()) - open),
              std::abs(double(paper_s.open_time_s()) - open),
              std::abs(double(blow_us.remaining_liquid_m3()) - double(blow_s.remaining_liquid_m3())),
              std::abs(double(corr_us.remaining_liquid_m3()) - double(corr_s.remaining_liquid_m3())), tol_liquid);
  // The filter with measurements: hover thrust and no acceleration, both
  // clocks fed the same samples at 500 Hz for 2 s with the valve open.
  payload::ThrustMeasurement<S> z;
  z.thrust_cmd_n = corr_s.mass_kg() * kGravity<S>;
  std::int64_t t_us = ev.back().t_us;
  ASSERT_EQ(corr_s.command_valve(double(t_us) * 1e-6, true), Status::kOk);
  ASSERT_EQ(corr_us.command_valve(t_us, true), Status::kOk);
  for (int k = 0; k < 1000; ++k) {
    t_us += 2000;
    z.accel_z_w_m_s2 = S(0.05) * S(k % 5 - 2);  // vibration
    ASSERT_EQ(corr_s.update(double(t_us) * 1e-6, z), Status::kOk);
    ASSERT_EQ(corr_us.update(t_us, z), Status::kOk);
  }
  EXPECT_EQ(corr_us.gated_count(), corr_s.gated_count());
  // The inputs differ by rounding only (the 2 ms gap is exact in us and one
  // rounding of a double difference in seconds; the open-time increments by
  // a few ulp), and the measurement updates damp what that leaves in the
  // mass: measured 6 ulp (float) and 16 ulp (double) of the 1.6 kg mass;
  // bound 64 ulp.
  EXPECT_NEAR(double(corr_us.mass_kg()), double(corr_s.mass_kg()), 64 * eps * double(corr_s.mass_kg()));
  std::printf("[us vs s, %s] filter after 1000 fused samples: |mass us - s| %.2e kg\n",
              kIsFloat<S> ? "float" : "double", std::abs(double(corr_us.mass_kg()) - double(corr_s.mass_kg())));
}

TYPED_TEST(PayloadTest, MicrosecondSecondsConversionHasNoGapItCannotTake) {
  using S = TypeParam;
  using Us = payload::MicrosecondTime;
  // Through int32 below 2^31 us and through two 32-bit halves beyond (a
  // first update long after configure()): within 2 ulp of the exact value
  // everywhere, correctly rounded where d_us is exact in S.
  const double eps = double(std::numeric_limits<S>::epsilon());
  for (std::int64_t d : {std::int64_t(0), std::int64_t(1), std::int64_t(2000), std::int64_t(16777216),
                         std::int64_t(2147483647), std::int64_t(2147483648), std::int64_t(3600000000),
                         std::int64_t(1) << 40, (std::int64_t(1) << 61) + 12345, Us::kMaxAbs * 2}) {
    for (std::int64_t sign : {1, -1}) {
      const std::int64_t x = sign * d;
      const double exact = double(x) / 1e6;
      EXPECT_NEAR(double(Us::seconds<S>(x)), exact, 2 * eps * std::abs(exact)) << x;
    }
  }
  EXPECT_EQ(Us::seconds<S>(2000), S(0.002));
  EXPECT_EQ(Us::seconds<S>(16777215), S(16777215) / S(1e6));
  // An estimator configured at boot and first updated an hour later: the
  // valve never opened, so nothing leaves, and the update is accepted.
  payload::ThrustCorrectedMassEstimator<S, Us> corr;
  const S m0 = corr.mass_kg();
  ASSERT_EQ(corr.predict(std::int64_t(3600000000)), Status::kOk);
  EXPECT_EQ(corr.mass_kg(), m0);
  EXPECT_EQ(corr.time(), std::int64_t(3600000000));
}

// Seconds passed to a microsecond estimator would convert implicitly to
// int64 (1.5 s -> 1 us) and be accepted: the overload is deleted instead.
template <typename E, typename T, typename = void>
struct takes_time : std::false_type {};
template <typename E, typename T>
struct takes_time<E, T,
                  std::void_t<decltype(std::declval<E&>().update(std::declval<T>(),
                                                                 std::declval<payload::ThrustMeasurement<float>>())),
                              decltype(std::declval<E&>().predict(std::declval<T>())),
                              decltype(std::declval<E&>().command_valve(std::declval<T>(), true))>>
    : std::true_type {};
static_assert(takes_time<payload::ThrustCorrectedMassEstimator<float, payload::MicrosecondTime>, std::int64_t>::value &&
                  takes_time<payload::ThrustCorrectedMassEstimator<float, payload::MicrosecondTime>, int>::value,
              "a microsecond estimator takes integer stamps");
static_assert(!takes_time<payload::ThrustCorrectedMassEstimator<float, payload::MicrosecondTime>, double>::value &&
                  !takes_time<payload::ThrustCorrectedMassEstimator<float, payload::MicrosecondTime>, float>::value,
              "a microsecond estimator refuses floating-point seconds");
static_assert(takes_time<payload::ThrustCorrectedMassEstimator<float>, double>::value &&
                  takes_time<payload::ThrustCorrectedMassEstimator<float>, float>::value,
              "the default estimator takes double seconds");
template <typename E, typename T, typename = void>
struct takes_time_1 : std::false_type {};
template <typename E, typename T>
struct takes_time_1<E, T,
                    std::void_t<decltype(std::declval<E&>().update(std::declval<T>())),
                                decltype(std::declval<E&>().command_valve(std::declval<T>(), true))>>
    : std::true_type {};
static_assert(takes_time_1<payload::BlowdownMassEstimator<float, payload::MicrosecondTime>, std::int64_t>::value &&
                  !takes_time_1<payload::BlowdownMassEstimator<float, payload::MicrosecondTime>, double>::value &&
                  takes_time_1<payload::ConstantFlowMassEstimator<double, payload::MicrosecondTime>, std::int64_t>::value &&
                  !takes_time_1<payload::ConstantFlowMassEstimator<double, payload::MicrosecondTime>, double>::value &&
                  takes_time_1<payload::ConstantFlowMassEstimator<double>, double>::value,
              "the microsecond estimators refuse floating-point seconds; the default ones take them");
// The estimators with a time policy still satisfy the mass policy concept.
static_assert(payload::is_mass_policy_v<payload::ThrustCorrectedMassEstimator<float, payload::MicrosecondTime>, float>,
              "a microsecond estimator is a mass policy");

TYPED_TEST(PayloadTest, MicrosecondBadInputLeavesStateUnchanged) {
  using S = TypeParam;
  using Us = payload::MicrosecondTime;
  const S nan = std::numeric_limits<S>::quiet_NaN();
  payload::ConstantFlowMassEstimator<S, Us> paper;
  payload::BlowdownMassEstimator<S, Us> blow;
  payload::ThrustCorrectedMassEstimator<S, Us> corr;
  ASSERT_EQ(paper.command_valve(1000000, true), Status::kOk);
  ASSERT_EQ(blow.command_valve(1000000, true), Status::kOk);
  ASSERT_EQ(corr.command_valve(1000000, true), Status::kOk);
  payload::ThrustMeasurement<S> z;
  z.thrust_cmd_n = S(15);
  ASSERT_EQ(paper.update(10000000), Status::kOk);
  ASSERT_EQ(blow.update(10000000), Status::kOk);
  ASSERT_EQ(corr.update(10000000, z), Status::kOk);
  ASSERT_GT(paper.open_time_s(), S(8.9));  // liquid has left
  const S m_paper = paper.mass_kg(), m_blow = blow.mass_kg();
  const auto x_corr = corr.state();
  const auto P_corr = corr.covariance();

  // Time going backwards, by one microsecond and to the extremes.
  for (std::int64_t t : {std::int64_t(9999999), std::int64_t(0), -Us::kMaxAbs}) {
    EXPECT_EQ(paper.update(t), Status::kOutOfOrder);
    EXPECT_EQ(blow.update(t), Status::kOutOfOrder);
    EXPECT_EQ(corr.update(t, z), Status::kOutOfOrder);
    EXPECT_EQ(corr.predict(t), Status::kOutOfOrder);
    EXPECT_EQ(paper.command_valve(t, false), Status::kOutOfOrder);
    EXPECT_EQ(blow.command_valve(t, false), Status::kOutOfOrder);
    EXPECT_EQ(corr.command_valve(t, false), Status::kOutOfOrder);
  }
  // Beyond the accepted 2^61 us: a difference with such a stamp could overflow int64.
  for (std::int64_t t : {Us::kMaxAbs + 1, std::numeric_limits<std::int64_t>::max()}) {
    EXPECT_EQ(paper.update(t), Status::kOutOfRange);
    EXPECT_EQ(blow.update(t), Status::kOutOfRange);
    EXPECT_EQ(corr.update(t, z), Status::kOutOfRange);
    EXPECT_EQ(corr.predict(t), Status::kOutOfRange);
    EXPECT_EQ(paper.command_valve(t, false), Status::kOutOfRange);
    EXPECT_EQ(blow.command_valve(t, false), Status::kOutOfRange);
    EXPECT_EQ(corr.command_valve(t, false), Status::kOutOfRange);
  }
  auto bad = z;
  bad.accel_z_w_m_s2 = nan;
  EXPECT_EQ(corr.update(11000000, bad), Status::kNonFinite);
  bad = z;
  bad.thrust_cmd_n = S(-1);
  EXPECT_EQ(corr.update(11000000, bad), Status::kOutOfRange);

  EXPECT_EQ(paper.mass_kg(), m_paper);
  EXPECT_EQ(blow.mass_kg(), m_blow);
  EXPECT_EQ(corr.state(), x_corr);
  EXPECT_EQ(corr.covariance(), P_corr);
  EXPECT_EQ(paper.time(), std::int64_t(10000000));
  EXPECT_EQ(blow.time(), std::int64_t(10000000));
  EXPECT_EQ(corr.time(), std::int64_t(10000000));
  EXPECT_TRUE(paper.valve().commanded_open());
  EXPECT_EQ(paper.valve().last_command_time(), std::int64_t(1000000));

  // A configuration at an out-of-range origin keeps the old one.
  EXPECT_EQ(paper.configure(payload::TankSpec<S>{}, S(1e-6), {}, -Us::kMaxAbs - 1), Status::kOutOfRange);
  EXPECT_EQ(blow.configure(payload::TankSpec<S>{}, payload::BlowdownParams<S>{}, {}, Us::kMaxAbs + 1),
            Status::kOutOfRange);
  EXPECT_EQ(corr.configure(payload::TankSpec<S>{}, payload::BlowdownParams<S>{}, payload::ValveLatency<S>{},
                           payload::ThrustCorrectionOptions<S>{}, std::numeric_limits<std::int64_t>::min()),
            Status::kOutOfRange);
  EXPECT_EQ(paper.mass_kg(), m_paper);
  EXPECT_EQ(blow.mass_kg(), m_blow);
  EXPECT_EQ(corr.state(), x_corr);
  EXPECT_EQ(paper.time(), std::int64_t(10000000));
  // The accepted range's ends are accepted.
  payload::ValveTimer<S, Us> v;
  EXPECT_EQ(v.configure({}, -Us::kMaxAbs), Status::kOk);
  EXPECT_EQ(v.command(Us::kMaxAbs, true), Status::kOk);
  std::int64_t open_us = -1;
  EXPECT_EQ(v.open_time(Us::kMaxAbs, open_us), Status::kOk);
  EXPECT_EQ(open_us, std::int64_t(0));
}

TYPED_TEST(PayloadTest, EstimatorsClampAtDryMassAndReportEmpty) {
  using S = TypeParam;
  const payload::TankSpec<S> tank;
  payload::ConstantFlowMassEstimator<S> paper;
  payload::BlowdownMassEstimator<S> blow;
  payload::ThrustCorrectedMassEstimator<S> corr;
  ASSERT_EQ(paper.command_valve(1.0, true), Status::kOk);
  ASSERT_EQ(blow.command_valve(1.0, true), Status::kOk);
  ASSERT_EQ(corr.command_valve(1.0, true), Status::kOk);
  ASSERT_EQ(paper.update(30.0), Status::kOk);
  ASSERT_EQ(blow.update(30.0), Status::kOk);
  ASSERT_EQ(corr.predict(30.0), Status::kOk);
  EXPECT_FALSE(paper.empty());
  EXPECT_FALSE(blow.empty());
  EXPECT_FALSE(corr.empty());
  // The blowdown model drains slower than the constant initial flow.
  EXPECT_GT(blow.remaining_liquid_m3(), paper.remaining_liquid_m3());
  // Filter prediction with k = 1 is the blowdown model itself.
  EXPECT_NEAR(corr.remaining_liquid_m3(), blow.remaining_liquid_m3(), kIsFloat<S> ? S(2e-9) : S(1e-12));
  for (double t : {100.0, 500.0, 1000.0}) {
    ASSERT_EQ(paper.update(t), Status::kOk);
    ASSERT_EQ(blow.update(t), Status::kOk);
    ASSERT_EQ(corr.predict(t), Status::kOk);
    EXPECT_EQ(paper.mass_kg(), tank.dry_mass_kg);
    EXPECT_EQ(blow.mass_kg(), tank.dry_mass_kg);
    EXPECT_EQ(corr.mass_kg(), tank.dry_mass_kg);
    EXPECT_TRUE(paper.empty() && blow.empty() && corr.empty());
    EXPECT_EQ(paper.remaining_liquid_m3(), S(0));
    EXPECT_EQ(blow.remaining_liquid_m3(), S(0));
    EXPECT_EQ(corr.remaining_liquid_m3(), S(0));
  }
}

TYPED_TEST(PayloadTest, BadInputLeavesStateUnchanged) {
  using S = TypeParam;
  const S nan = std::numeric_limits<S>::quiet_NaN();
  payload::ConstantFlowMassEstimator<S> paper;
  payload::BlowdownMassEstimator<S> blow;
  payload::ThrustCorrectedMassEstimator<S> corr;
  ASSERT_EQ(paper.command_valve(1.0, true), Status::kOk);
  ASSERT_EQ(blow.command_valve(1.0, true), Status::kOk);
  ASSERT_EQ(corr.command_valve(1.0, true), Status::kOk);
  payload::ThrustMeasurement<S> z;
  z.thrust_cmd_n = S(15);
  ASSERT_EQ(paper.update(10.0), Status::kOk);
  ASSERT_EQ(blow.update(10.0), Status::kOk);
  ASSERT_EQ(corr.update(10.0, z), Status::kOk);
  const S m_paper = paper.mass_kg(), m_blow = blow.mass_kg();
  const auto x_corr = corr.state();
  const auto P_corr = corr.covariance();

  for (double t : {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
    EXPECT_EQ(paper.update(t), Status::kNonFinite);
    EXPECT_EQ(blow.update(t), Status::kNonFinite);
    EXPECT_EQ(corr.update(t, z), Status::kNonFinite);
    EXPECT_EQ(paper.command_valve(t, false), Status::kNonFinite);
    EXPECT_EQ(blow.command_valve(t, false), Status::kNonFinite);
    EXPECT_EQ(corr.command_valve(t, false), Status::kNonFinite);
  }
  EXPECT_EQ(paper.update(9.0), Status::kOutOfOrder);
  EXPECT_EQ(blow.update(9.0), Status::kOutOfOrder);
  EXPECT_EQ(corr.update(9.0, z), Status::kOutOfOrder);
  EXPECT_EQ(corr.predict(9.0), Status::kOutOfOrder);
  EXPECT_EQ(paper.command_valve(9.0, false), Status::kOutOfOrder);
  EXPECT_EQ(blow.command_valve(9.0, false), Status::kOutOfOrder);
  EXPECT_EQ(corr.command_valve(9.0, false), Status::kOutOfOrder);
  auto bad = z;
  bad.accel_z_w_m_s2 = nan;
  EXPECT_EQ(corr.update(11.0, bad), Status::kNonFinite);
  bad = z;
  bad.q_wb.coeffs() << nan, S(0), S(0), S(1);
  EXPECT_EQ(corr.update(11.0, bad), Status::kNonFinite);
  bad = z;
  bad.q_wb.coeffs() << S(0), S(0), S(0), S(2);
  EXPECT_EQ(corr.update(11.0, bad), Status::kOutOfRange);
  bad = z;
  bad.ge_ratio = S(0);
  EXPECT_EQ(corr.update(11.0, bad), Status::kOutOfRange);
  bad = z;
  bad.thrust_cmd_n = S(-1);
  EXPECT_EQ(corr.update(11.0, bad), Status::kOutOfRange);

  EXPECT_EQ(paper.mass_kg(), m_paper);
  EXPECT_EQ(blow.mass_kg(), m_blow);
  EXPECT_EQ(corr.state(), x_corr);
  EXPECT_EQ(corr.covariance(), P_corr);
  EXPECT_EQ(paper.time_s(), S(10));
  EXPECT_EQ(blow.time_s(), S(10));
  EXPECT_EQ(corr.time_s(), S(10));
  EXPECT_TRUE(paper.valve().commanded_open());

  // Invalid configuration keeps the old one.
  payload::TankSpec<S> t;
  t.initial_liquid_m3 = S(300e-6);
  EXPECT_EQ(paper.configure(t, S(1e-6)), Status::kInvalidParameter);
  EXPECT_EQ(paper.mass_kg(), m_paper);
  payload::BlowdownParams<S> bp;
  bp.cd_area_m2 = S(-1);
  EXPECT_EQ(blow.configure(payload::TankSpec<S>{}, bp), Status::kInvalidParameter);
  EXPECT_EQ(blow.mass_kg(), m_blow);
  payload::ThrustCorrectionOptions<S> tp;
  tp.sigma_accel_m_s2 = nan;
  EXPECT_EQ(corr.configure(payload::TankSpec<S>{}, payload::BlowdownParams<S>{},
                           payload::ValveLatency<S>{}, tp),
            Status::kNonFinite);
  EXPECT_EQ(corr.state(), x_corr);
}

// Found by tests/fuzz/fuzz_payload.cpp: a finite but absurd initial sigma
// (1e30 kg) squared to an infinite covariance behind kOk.
TYPED_TEST(PayloadTest, ThrustCorrectionRefusesSigmasWhoseVarianceOverflows) {
  using S = TypeParam;
  payload::ThrustCorrectedMassEstimator<S> corr;
  payload::ThrustCorrectionOptions<S> o;
  o.sigma_mass_kg = S(1e3);  // the largest vehicle's whole mass: accepted
  ASSERT_EQ(corr.configure(payload::TankSpec<S>{}, payload::BlowdownParams<S>{}, payload::ValveLatency<S>{}, o),
            Status::kOk);
  EXPECT_EQ(corr.covariance()(0, 0), S(1e3) * S(1e3));  // P0 = diag(sigma^2)
  const auto P = corr.covariance();
  for (S big : {S(1e30), std::numeric_limits<S>::max()}) {
    payload::ThrustCorrectionOptions<S> bad;
    bad.sigma_mass_kg = big;
    EXPECT_EQ(corr.configure(payload::TankSpec<S>{}, payload::BlowdownParams<S>{}, payload::ValveLatency<S>{}, bad),
              Status::kInvalidParameter);
    bad = payload::ThrustCorrectionOptions<S>{};
    bad.sigma_accel_m_s2 = big;
    EXPECT_EQ(bad.validate(), Status::kInvalidParameter);
  }
  // 5.8e-305 m/s^2 squared to 0: the innovation variance, then the NIS, was inf.
  payload::ThrustCorrectionOptions<S> tiny;
  tiny.sigma_accel_m_s2 = std::numeric_limits<S>::denorm_min();
  EXPECT_EQ(tiny.validate(), Status::kInvalidParameter);
  EXPECT_EQ(corr.covariance(), P);
  EXPECT_TRUE(corr.covariance().allFinite());
}

// Found by tests/fuzz/fuzz_payload.cpp: a finite but absurd acceleration
// (-1.8e308 m/s^2) was gated with kOk and left last_nis() = inf behind.
TYPED_TEST(PayloadTest, ThrustMeasurementBeyondPhysicalRangesIsRejectedNotAnInfiniteNis) {
  using S = TypeParam;
  payload::ThrustCorrectedMassEstimator<S> corr;
  payload::ThrustMeasurement<S> z;
  z.thrust_cmd_n = corr.mass_kg() * kGravity<S>;  // hover out of ground effect: a_z = 0
  ASSERT_EQ(corr.update(0.01, z), Status::kOk);
  ASSERT_EQ(corr.update(0.02, z), Status::kOk);
  ASSERT_TRUE(corr.measurement_used());
  // Newton at hover: thrust m g, no acceleration, so the innovation is 0.
  EXPECT_LT(corr.last_nis(), S(1e-6));
  const S nis = corr.last_nis();
  const auto x = corr.state();
  payload::ThrustMeasurement<S> bad = z;
  bad.accel_z_w_m_s2 = -std::numeric_limits<S>::max();
  EXPECT_EQ(corr.update(0.03, bad), Status::kOutOfRange);
  bad = z;
  bad.thrust_cmd_n = S(1e30);
  EXPECT_EQ(corr.update(0.03, bad), Status::kOutOfRange);
  EXPECT_EQ(corr.last_nis(), nis);
  EXPECT_EQ(corr.state(), x);
  EXPECT_EQ(corr.time_s(), 0.02);
}

// A variance is >= 0 and a NIS, a squared normalised innovation, too. With a
// prior of 1e6 kg against a 1e-6 m/s^2 accelerometer (both inside the
// options' ranges) the standard update P - PH PH^T / S cancels to a negative
// mass variance in float; such a measurement must not be fused.
TYPED_TEST(PayloadTest, UpdateThatWouldLoseDefinitenessIsNotFused) {
  using S = TypeParam;
  payload::ThrustCorrectedMassEstimator<S> e;
  payload::ThrustCorrectionOptions<S> o;
  o.sigma_mass_kg = S(1e6);
  o.sigma_accel_m_s2 = S(1e-6);
  ASSERT_EQ(e.configure(payload::TankSpec<S>{}, payload::BlowdownParams<S>{}, payload::ValveLatency<S>{}, o),
            Status::kOk);
  payload::ThrustMeasurement<S> z;
  for (int k = 1; k <= 200; ++k) {
    z.thrust_cmd_n = S(15) + S(k % 7);
    z.accel_z_w_m_s2 = S(0.5) * S((k % 5) - 2);
    ASSERT_EQ(e.update(0.01 * k, z), Status::kOk);
    ASSERT_TRUE(std::isfinite(e.last_nis()) && e.last_nis() >= S(0)) << "step " << k;
    for (int i = 0; i < 4; ++i) ASSERT_GE(e.covariance()(i, i), S(0)) << "step " << k;
  }
}

// ---------------------------------------------------------------------------
// Identification from a simulated bench test.
constexpr std::size_t kBenchCap = 256;

template <typename S>
struct Bench {
  S t[kBenchCap];
  S v[kBenchCap];
  std::size_t n = 0;
};

template <typename S>
Bench<S> run_bench(const sim::TankPlantParams<S>& p, unsigned seed, S duration = S(90)) {
  Bench<S> b;
  sim::Random rng(seed);
  // Kitchen scale every second, 1 g (= 1 ml) 1-sigma.
  const auto r = sim::simulate_bench_test(p, duration, S(1), S(1e-6), rng, b.t, b.v, kBenchCap);
  EXPECT_TRUE(r.ok());
  b.n = r.value;
  return b;
}

TYPED_TEST(PayloadTest, FitRecoversParametersOfItsOwnModel) {
  using S = TypeParam;
  // Data from the estimator's own model with known parameters (+1 ml noise):
  // the fit must return them, to the precision the noise allows.
  payload::TankSpec<S> truth;
  truth.initial_gauge_pressure_pa = S(225e3);
  payload::BlowdownParams<S> bp;
  bp.cd_area_m2 = S(1.3e-7);
  payload::BlowdownModel<S> m;
  ASSERT_EQ(m.configure(truth, bp), Status::kOk);
  S t[100], v[100];
  sim::Random rng(3);
  auto x = m.initial_state();
  for (int i = 0; i < 100; ++i) {
    if (i > 0) x = m.advance(x, S(1));
    t[i] = S(i);
    v[i] = m.liquid_m3(x) + S(rng.normal(0.0, 1e-6));
  }
  payload::TankSpec<S> nominal;  // the user believes the gauge: 240 kPa
  const auto fit = payload::fit_blowdown(nominal, t, v, 100);
  ASSERT_EQ(fit.status, Status::kOk) << to_string(fit.status);
  // 1 ml noise on 100 samples of a 150 ml curve: the linearised 1-sigma is
  // ~1 %; accept 4 sigma and check the reported sigma is of that size.
  EXPECT_NEAR(fit.value.params.cd_area_m2 / bp.cd_area_m2, S(1), S(4) * fit.value.sigma_cd_area_rel + S(1e-3));
  EXPECT_NEAR(fit.value.tank.initial_gauge_pressure_pa / truth.initial_gauge_pressure_pa, S(1),
              S(4) * fit.value.sigma_pressure_rel + S(1e-3));
  EXPECT_LT(fit.value.sigma_cd_area_rel, S(0.05));
  EXPECT_NEAR(fit.value.rms_residual_m3, S(1e-6), S(3e-7));
}

TYPED_TEST(PayloadTest, FitFromPlantBenchTestPredictsThePlant) {
  using S = TypeParam;
  const sim::TankPlantParams<S> plant;  // polytropic, head, tube losses: not the model
  const auto bench = run_bench(plant, 11);
  ASSERT_GT(bench.n, 50u);
  const auto fit = payload::fit_blowdown(payload::TankSpec<S>{}, bench.t, bench.v, bench.n);
  ASSERT_EQ(fit.status, Status::kOk) << to_string(fit.status);
  // The identified model must reproduce the plant's noise-free curve over the
  // whole test to a few ml (model-form error: the isothermal law and no head).
  payload::BlowdownModel<S> model;
  ASSERT_EQ(model.configure(fit.value.tank, fit.value.params), Status::kOk);
  sim::TankPlant<S> tank(plant);
  tank.command_valve(true);
  auto x = model.initial_state();
  S worst = S(0);
  for (int i = 0; i < 80; ++i) {
    tank.step(S(1));
    x = model.advance(x, S(1));
    worst = std::max(worst, std::abs(model.liquid_m3(x) - tank.liquid_m3()));
  }
  EXPECT_LT(worst, S(3e-6));
  std::printf("[bench fit] Cd A = %.4g m^2 (plant %.4g), p0 = %.1f kPa (plant %.1f), worst %.2f ml\n",
              double(fit.value.params.cd_area_m2), double(plant.nozzle_cd_area_m2),
              double(fit.value.tank.initial_gauge_pressure_pa) * 1e-3,
              double(plant.initial_gauge_pressure_pa) * 1e-3, double(worst) * 1e6);
}

TYPED_TEST(PayloadTest, FitReportsWhatTheDataCannotDetermine) {
  using S = TypeParam;
  const auto bench = run_bench(sim::TankPlantParams<S>{}, 5);
  // The first 4 s show only the initial flow ~ Cd A sqrt(p0): p0 and Cd A apart
  // are not determined ...
  const auto short_fit = payload::fit_blowdown(payload::TankSpec<S>{}, bench.t, bench.v, 5);
  EXPECT_EQ(short_fit.status, Status::kDegenerate);
  // ... but Cd A alone, with the gauge's p0, is (to ~10 %).
  payload::BlowdownFitOptions<S> cda_only;
  cda_only.fit_initial_pressure = false;
  cda_only.max_relative_sd = S(0.2);
  const auto cda_fit = payload::fit_blowdown(payload::TankSpec<S>{}, bench.t, bench.v, 5, cda_only);
  EXPECT_EQ(cda_fit.status, Status::kOk);
  // No outflow at all: degenerate.
  S t[10], v[10];
  for (int i = 0; i < 10; ++i) {
    t[i] = S(i);
    v[i] = S(150e-6);
  }
  EXPECT_EQ(payload::fit_blowdown(payload::TankSpec<S>{}, t, v, 10).status, Status::kDegenerate);
  EXPECT_EQ(payload::fit_constant_flow(t, v, 10, S(5)).status, Status::kDegenerate);
  // Bad input.
  v[3] = std::numeric_limits<S>::quiet_NaN();
  EXPECT_EQ(payload::fit_blowdown(payload::TankSpec<S>{}, t, v, 10).status, Status::kNonFinite);
  EXPECT_EQ(payload::fit_constant_flow(t, v, 10, S(5)).status, Status::kNonFinite);
  v[3] = S(1e-4);
  t[5] = S(1);
  EXPECT_EQ(payload::fit_blowdown(payload::TankSpec<S>{}, t, v, 10).status, Status::kOutOfOrder);
  EXPECT_EQ(payload::fit_constant_flow(t, v, 10, S(50)).status, Status::kOutOfOrder);
  // The paper's f: the slope over the first 10 s of the plant's bench test is
  // within the plant's true flow range over that window.
  const auto f = payload::fit_constant_flow(bench.t, bench.v, bench.n, S(10));
  ASSERT_EQ(f.status, Status::kOk);
  sim::TankPlant<S> tank;
  tank.command_valve(true);
  tank.step(S(0.1));
  const S q_start = tank.flow_m3_s();
  tank.step(S(9.9));
  const S q_10 = tank.flow_m3_s();
  EXPECT_LT(f.value, q_start * S(1.02));
  EXPECT_GT(f.value, q_10 * S(0.98));
}

// ---------------------------------------------------------------------------
// The simulated tank.
TYPED_TEST(PayloadTest, TankPlantConservesMassAndPushesAlongBodyZ) {
  using S = TypeParam;
  sim::TankPlant<S> tank;
  const auto& p = tank.params();
  const S m0 = tank.mass_kg();
  EXPECT_NEAR(m0, p.dry_mass_kg + p.fluid_density_kg_m3 * p.initial_liquid_m3, S(1e-6));
  tank.command_valve(true);
  // Pull-in: nothing for open_delay_s.
  tank.step(S(0.010));
  EXPECT_FALSE(tank.flowing());
  EXPECT_EQ(tank.mass_kg(), m0);
  tank.step(S(0.010));
  EXPECT_TRUE(tank.flowing());
  // Mass lost equals the time integral of rho Q (trapezoid at 1 ms, error
  // O(h^2 Q') ~ 1e-9 relative; float sums 20000 terms: 1e-4 relative).
  double integral = 0.0, q_prev = double(tank.flow_m3_s());
  const double m_start = double(tank.mass_kg());
  for (int i = 0; i < 20000; ++i) {
    tank.step(S(1e-3));
    integral += 0.5e-3 * (q_prev + double(tank.flow_m3_s()));
    q_prev = double(tank.flow_m3_s());
    // Momentum flux: F = rho Q v with v = Cv Q / (Cd A).
    if (i % 5000 == 0) {
      const double q = double(tank.flow_m3_s());
      EXPECT_NEAR(double(tank.jet_force_n()),
                  double(p.fluid_density_kg_m3) * q * double(p.velocity_coefficient) * q /
                      double(p.nozzle_cd_area_m2),
                  1e-5 * double(tank.jet_force_n()));
    }
  }
  EXPECT_NEAR(m_start - double(tank.mass_kg()), double(p.fluid_density_kg_m3) * integral,
              kIsFloat<S> ? 1e-5 : 1e-8);
  // The jet pushes along +z_b: rotate the vehicle 90 deg about x, force along -y_w.
  model::QuadrotorState<S> x;
  x.q_wb = Quaternion<S>(Eigen::AngleAxis<S>(kPi<S> / S(2), Vector3<S>::UnitX()));
  model::ExternalWrench<S> w;
  tank.add_to(x, Vector4<S>::Zero(), S(0), w);
  EXPECT_NEAR(w.force_w.y(), -tank.jet_force_n(), S(1e-6));
  EXPECT_NEAR(w.force_w.z(), S(0), S(1e-6));
  EXPECT_GT(tank.jet_force_n(), S(0.02));
  // Close: drop-out after close_delay_s, then nothing moves.
  tank.command_valve(false);
  tank.step(S(0.020));
  EXPECT_TRUE(tank.flowing());
  tank.step(S(0.010));
  EXPECT_FALSE(tank.flowing());
  const S m_closed = tank.mass_kg();
  tank.step(S(5));
  EXPECT_EQ(tank.mass_kg(), m_closed);
  EXPECT_EQ(tank.jet_force_n(), S(0));
  // Runs out: liquid 0, dry mass, no force, even with the valve open.
  tank.command_valve(true);
  for (int i = 0; i < 200; ++i) tank.step(S(1));
  EXPECT_TRUE(tank.empty());
  EXPECT_EQ(tank.mass_kg(), p.dry_mass_kg);
  EXPECT_EQ(tank.jet_force_n(), S(0));
  EXPECT_EQ(tank.step(S(0)), Status::kNonPositiveStep);
}

TYPED_TEST(PayloadTest, TankPlantTakesAClockJumpAsOneStepOfTheSamePhysics) {
  using S = TypeParam;
  // One step of 70 s (a chunk of 2^16 RK4 steps at 1 ms, then the rest)
  // against 70000 steps of 1 ms, just before the tank runs dry (about 79 s):
  // the same RK4 up to the rounding of h and of the clock. Bound, as a
  // fraction of the initial liquid: double 1e-9; float 1e-2 (the float clock
  // near 70 s resolves 8 us, so each 1 ms step's h is off by up to 0.4 %).
  sim::TankPlant<S> one, many;
  for (auto* t : {&one, &many}) {
    t->command_valve(true);
    t->step(S(0.020));  // past the pull-in delay
  }
  ASSERT_EQ(one.step(S(70)), Status::kOk);
  for (int i = 0; i < 70000; ++i) many.step(S(1e-3));
  ASSERT_FALSE(many.empty());
  const double tol = (kIsFloat<S> ? 1e-2 : 1e-9) * double(one.params().initial_liquid_m3);
  EXPECT_NEAR(double(one.liquid_m3()), double(many.liquid_m3()), tol);
  // A clock jump of 30 years (Unix time after a reset): the step count must
  // stay an int (UBSan checks the cast), and the tank ends empty and vented.
  ASSERT_EQ(one.step(S(1e9)), Status::kOk);
  EXPECT_TRUE(one.empty());
  EXPECT_EQ(one.mass_kg(), one.params().dry_mass_kg);
  EXPECT_EQ(one.gauge_pressure_pa(), S(0));
  EXPECT_EQ(one.flow_m3_s(), S(0));
}

// ---------------------------------------------------------------------------
// Closed-loop flights. The world: sim::Plant with the paper's vehicle whose
// true k_f is 2 % above the controller's, a TankPlant (its own physics and
// parameters, clogged or not), and ground effect by paper eq. (5) with the
// paper's rho = 5.71 while the compensator believes 15 % less. The flight
// stack: a vertical PID on the estimate under test, paper eq. (6) collective
// compensation, equal rotors through allocation::Mixer (attitude stays level:
// the jet acts at the CoM and the ground effect is applied alike to all rotors,
// so the vertical channel is what is tested; per-rotor GE is the GE tests'
// business). Measurements: vertical acceleration from the plant's velocity
// over the 2 ms control period + white noise 0.3 m/s^2 + bias 0.02 m/s^2.

/// Ground effect, paper eq. (5): T_out = T_in / (1 - alpha rho (r / 4h)^2),
/// with the overlap alpha ramping 0 -> 1 over [t0, t1] (the panel edge
/// passing under the vehicle).
template <typename S>
struct GroundEffectTestEffect {
  S rho = S(5.71);
  S r_m = S(0.10);
  S t0 = S(-2), t1 = S(-1);
  S alpha(S t) const { return clamp((t - t0) / (t1 - t0), S(0), S(1)); }
  static S factor(S a, S rho_, S r, S h) {
    const S hh = h > S(0.06) ? h : S(0.06);
    return S(1) / (S(1) - a * rho_ * square(r / (S(4) * hh)));
  }
  void add_to(const model::QuadrotorState<S>& x, const Vector4<S>&, S t,
              model::ExternalWrench<S>& w) const {
    w.rotor_thrust_factor *= factor(alpha(t), rho, r_m, x.p_w.z());
  }
};

template <typename S>
struct Flight {
  // Scenario.
  S clog = S(1);              // in-flight Cd A / bench Cd A
  S z0 = S(1.0);              // height above the surface (m)
  S step_time = S(-1), step_m = S(0);
  S ge_t0 = S(-2), ge_t1 = S(-1);
  S spray_start = S(5), spray_stop = S(1e9);  // stop also when the blowdown model says empty
  S sweep_on = S(8), sweep_off = S(2);
  S duration = S(30);
  unsigned seed = 1;
  // Negative controls: hide the acceleration (a_z := 0) or the GE ratio (:= 1).
  bool hide_accel = false, hide_ge = false;
  // Results.
  std::vector<double> t, m_true, m_paper, m_blow, m_corr;
  double z_err_max = 0.0;
};

template <typename S>
void fly(Flight<S>& f) {
  using Effects = model::EffectSet<sim::TankPlant<S>, GroundEffectTestEffect<S>>;
  // Identification first, as a user would: bench test of the unclogged system.
  sim::TankPlantParams<S> tank_p;
  const auto bench = run_bench(tank_p, 100 + f.seed);
  const auto bfit = payload::fit_blowdown(payload::TankSpec<S>{}, bench.t, bench.v, bench.n);
  ASSERT_EQ(bfit.status, Status::kOk);
  const auto ffit = payload::fit_constant_flow(bench.t, bench.v, bench.n, S(10));
  ASSERT_EQ(ffit.status, Status::kOk);
  const payload::ValveLatency<S> lat{S(0.010), S(0.020)};  // datasheet, not the plant's
  payload::ConstantFlowMassEstimator<S> paper;
  payload::BlowdownMassEstimator<S> blow;
  payload::ThrustCorrectedMassEstimator<S> corr;
  ASSERT_EQ(paper.configure(bfit.value.tank, ffit.value, lat), Status::kOk);
  ASSERT_EQ(blow.configure(bfit.value.tank, bfit.value.params, lat), Status::kOk);
  payload::ThrustCorrectionOptions<S> cp;
  cp.thrust_lag_s = S(0.025);  // believed; the plant's motors have 30 ms
  ASSERT_EQ(corr.configure(bfit.value.tank, bfit.value.params, lat, cp), Status::kOk);

  // The world.
  tank_p.nozzle_cd_area_m2 *= f.clog;
  GroundEffectTestEffect<S> ge;
  ge.t0 = f.ge_t0;
  ge.t1 = f.ge_t1;
  sim::Plant<S, Effects> plant(Effects(sim::TankPlant<S>(tank_p), ge));
  model::QuadrotorParams<S> vehicle = model::paper_vehicle<S>();
  const model::QuadrotorParams<S> believed = vehicle;
  vehicle.k_f *= S(1.02);
  ASSERT_EQ(plant.configure(vehicle), Status::kOk);
  allocation::Mixer<S> mixer;
  ASSERT_EQ(mixer.configure(believed), Status::kOk);
  model::QuadrotorState<S> x0;
  x0.p_w.z() = f.z0;
  x0.rotor_speed_rad_s.setConstant(vehicle.hover_omega_rad_s(plant.effect().template get<0>().mass_kg()) /
                                   S(1.0));
  ASSERT_EQ(plant.reset(x0), Status::kOk);

  sim::Random rng(f.seed);
  // Physics at 500 Hz with the 500 Hz loop: RK4 at 2 ms resolves the 30 ms
  // motor lag to ~(2/30)^4 ~ 2e-5 relative.
  const S dt = S(2e-3);
  const int steps_per_ctrl = 1;
  const S dt_ctrl = dt * S(steps_per_ctrl);
  const S rho_believed = S(5.71) * S(0.85);
  S integ = S(0), vz_prev = S(0);
  bool spraying = false, valve = false;
  allocation::MixerOutput<S> out;
  const int n_ctrl = static_cast<int>(f.duration / dt_ctrl);
  for (int k = 0; k < n_ctrl; ++k) {
    const double t_s = double(k) * double(dt_ctrl);  // the estimators' clock, double for every S
    const S t = S(t_s);
    const auto& xs = plant.state();
    const S z_ref = f.z0 + (f.step_time >= S(0) && t >= f.step_time ? f.step_m : S(0));
    const S e = z_ref - xs.p_w.z();
    f.z_err_max = std::max(f.z_err_max, (f.step_time < S(0) || t < f.step_time) ? std::abs(double(e)) : 0.0);
    // Measured vertical acceleration over the last control period.
    const S az = (xs.v_w.z() - vz_prev) / dt_ctrl + S(rng.normal(0.0, 0.3)) + S(0.02);
    vz_prev = xs.v_w.z();
    // Vertical PID on the corrected estimate (what the cascade would use).
    integ += e * dt_ctrl;
    const S a_cmd = S(6) * e - S(4) * xs.v_w.z() + S(1.5) * integ;
    const S thrust_des = corr.mass_kg() * (kGravity<S> + a_cmd);
    // Paper eq. (6) collective, clipped at h_des = 0.27 m, with the believed rho.
    const S h_clip = std::max(xs.p_w.z(), S(0.27));
    const S gamma_b = GroundEffectTestEffect<S>::factor(ge.alpha(t), rho_believed, S(0.10), h_clip);
    const S thrust_cmd = thrust_des / gamma_b;
    // What the GE model believes the rotors really produce at the current
    // height (unclipped: the clip is a control choice, not physics).
    const S gamma_belief = GroundEffectTestEffect<S>::factor(ge.alpha(t), rho_believed, S(0.10), xs.p_w.z());
    ASSERT_EQ(mixer.mix(thrust_cmd, Vector3<S>::Zero(), out), Status::kOk);
    payload::ThrustMeasurement<S> z;
    z.thrust_cmd_n = out.achieved_wrench(0);
    z.ge_ratio = f.hide_ge ? S(1) : gamma_belief;
    z.q_wb = xs.q_wb;
    z.accel_z_w_m_s2 = f.hide_accel ? S(0) : az;
    ASSERT_EQ(corr.update(t_s, z), Status::kOk);
    ASSERT_EQ(paper.update(t_s), Status::kOk);
    ASSERT_EQ(blow.update(t_s), Status::kOk);
    // Valve schedule: sweeps, until the planner's (blowdown) model says empty.
    if (!spraying && t >= f.spray_start && t < f.spray_stop && !blow.empty()) spraying = true;
    if (spraying && (t >= f.spray_stop || blow.empty())) spraying = false;
    const S phase = std::fmod(t - f.spray_start, f.sweep_on + f.sweep_off);
    const bool want = spraying && phase < f.sweep_on;
    if (want != valve) {
      valve = want;
      plant.effect().template get<0>().command_valve(valve);
      ASSERT_EQ(paper.command_valve(t_s, valve), Status::kOk);
      ASSERT_EQ(blow.command_valve(t_s, valve), Status::kOk);
      ASSERT_EQ(corr.command_valve(t_s, valve), Status::kOk);
    }
    f.t.push_back(t_s);
    f.m_true.push_back(double(plant.effect().template get<0>().mass_kg()));
    f.m_paper.push_back(double(paper.mass_kg()));
    f.m_blow.push_back(double(blow.mass_kg()));
    f.m_corr.push_back(double(corr.mass_kg()));
    for (int i = 0; i < steps_per_ctrl; ++i) {
      auto& tank = plant.effect().template get<0>();
      ASSERT_EQ(tank.step(dt), Status::kOk);
      ASSERT_EQ(plant.step(dt, out.omega_rad_s, tank.mass_kg()), Status::kOk);
    }
  }
}

TYPED_TEST(PayloadTest, ThrustCorrectionFixesA30PercentFlowError) {
  using S = TypeParam;
  Flight<S> f;
  f.clog = S(0.7);
  f.duration = S(110);
  fly(f);
  ASSERT_FALSE(::testing::Test::HasFatalFailure());
  const double mt = f.m_true.back(), mp = f.m_paper.back(), mb = f.m_blow.back(),
               mc = f.m_corr.back();
  std::printf("[30%% low flow] true %.1f g released; final mass: true %.4f kg, paper eq.(7) %.4f "
              "(err %+.1f g), blowdown %.4f (err %+.1f g), thrust-corrected %.4f (err %+.1f g)\n",
              (f.m_true.front() - mt) * 1e3, mt, mp, (mp - mt) * 1e3, mb, (mb - mt) * 1e3, mc,
              (mc - mt) * 1e3);
  ::testing::Test::RecordProperty("paper_error_g", std::to_string((mp - mt) * 1e3));
  ::testing::Test::RecordProperty("corrected_error_g", std::to_string((mc - mt) * 1e3));
  // The schedule released what the planner believed to be the full 150 ml.
  EXPECT_LT(std::abs(mb - 1.41), 1e-3);
  EXPECT_GT(std::abs(mp - mt), 0.020);  // "tens of grams"
  EXPECT_LT(std::abs(mc - mt), 0.005);
  // And the error stayed small throughout the spray, not only at the end.
  double worst = 0.0;
  for (std::size_t i = 0; i < f.t.size(); ++i) worst = std::max(worst, std::abs(f.m_corr[i] - f.m_true[i]));
  std::printf("[30%% low flow] worst thrust-corrected error during the flight %.1f g\n", worst * 1e3);
  EXPECT_LT(worst, 0.010);
}

/// Largest change of the estimation error over [t_a, t_b] relative to its
/// value at t_a: what a manoeuvre did to the estimate.
double error_excursion(const std::vector<double>& t, const std::vector<double>& est,
                       const std::vector<double>& truth, double t_a, double t_b) {
  double e0 = 0.0, worst = 0.0;
  bool have = false;
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (t[i] < t_a || t[i] > t_b) continue;
    const double e = est[i] - truth[i];
    if (!have) {
      e0 = e;
      have = true;
    }
    worst = std::max(worst, std::abs(e - e0));
  }
  return worst;
}

/// Largest difference between two flights' estimates over [t_a, t_b]: the
/// flights share the noise sequence and everything else but the manoeuvre, so
/// this is what the manoeuvre alone did to the estimate.
double twin_difference(const std::vector<double>& t, const std::vector<double>& a,
                       const std::vector<double>& b, double t_a, double t_b) {
  double worst = 0.0;
  for (std::size_t i = 0; i < t.size() && i < b.size(); ++i) {
    if (t[i] >= t_a && t[i] <= t_b) worst = std::max(worst, std::abs(a[i] - b[i]));
  }
  return worst;
}

/// Flies `with` and the same flight without the manoeuvre; checks both the
/// twin difference and the change of the estimation error over the manoeuvre
/// window (the latter also contains the filter's ordinary wander).
template <typename S>
void check_manoeuvre(Flight<S> with, Flight<S> without, const char* name, double t_a, double t_b) {
  fly(with);
  ASSERT_FALSE(::testing::Test::HasFatalFailure());
  fly(without);
  ASSERT_FALSE(::testing::Test::HasFatalFailure());
  const double twin = twin_difference(with.t, with.m_corr, without.m_corr, t_a, t_b);
  const double ex = error_excursion(with.t, with.m_corr, with.m_true, t_a, t_b);
  std::printf("[%s, valve %s] estimate moved by the manoeuvre %.2f g; error excursion %.2f g\n",
              name, with.spray_stop < S(10) ? "closed" : "open", twin * 1e3, ex * 1e3);
  EXPECT_LT(twin, 0.005);
  EXPECT_LT(ex, 0.005);
}

/// Negative control: the same manoeuvre with an input hidden from the filter
/// must move the estimate by more than the 5 g bound (so the test can fail).
template <typename S>
double naive_difference(Flight<S> with, Flight<S> without, double t_a, double t_b) {
  fly(with);
  fly(without);
  return twin_difference(with.t, with.m_corr, without.m_corr, t_a, t_b);
}

/// check_manoeuvre() over 9.9-18 s and, with the valve open during the
/// manoeuvre (double only), the negative control: the same twins with the
/// input `hidden` kept from the filter.
template <typename S>
void check_manoeuvre_with_control(Flight<S> with, Flight<S> without, const char* name,
                                  bool Flight<S>::*hidden, const char* label, const char* what) {
  check_manoeuvre(with, without, name, 9.9, 18.0);
  if (without.spray_stop > S(10) && !kIsFloat<S>) {
    with.*hidden = without.*hidden = true;
    const double naive = naive_difference(with, without, 9.9, 18.0);
    std::printf("[%s, valve open] without %s: moved %.1f g\n", label, what, naive * 1e3);
    EXPECT_GT(naive, 0.005);
  }
}

/// The 18 s hover of the manoeuvre tests: spraying from 3 s to spray_stop, no sweeps.
template <typename S>
Flight<S> manoeuvre_hover(S z0, S spray_stop, unsigned seed) {
  Flight<S> f;
  f.z0 = z0;
  f.spray_start = S(3);
  f.spray_stop = spray_stop;
  f.sweep_on = S(100);
  f.duration = S(18);
  f.seed = seed;
  return f;
}

TYPED_TEST(PayloadTest, VerticalStepDoesNotMoveTheMassEstimate) {
  using S = TypeParam;
  for (const S spray_stop : {S(4), S(1e9)}) {  // valve closed / open during the step
    Flight<S> f = manoeuvre_hover(S(1.0), spray_stop, 3);
    Flight<S> step = f;
    step.step_time = S(10);
    step.step_m = S(0.3);
    check_manoeuvre_with_control(step, f, "0.3 m step", &Flight<S>::hide_accel, "0.3 m step",
                                 "a_z in the model");
  }
}

TYPED_TEST(PayloadTest, EnteringGroundEffectDoesNotMoveTheMassEstimate) {
  using S = TypeParam;
  for (const S spray_stop : {S(4), S(1e9)}) {
    Flight<S> f = manoeuvre_hover(S(0.25), spray_stop, 4);  // the coating height (paper Sec. V-B)
    f.ge_t0 = S(1e3);  // twin: the surface never arrives
    f.ge_t1 = S(1e3 + 1);
    Flight<S> enter = f;
    enter.ge_t0 = S(10);  // the panel edge passes under the vehicle in 0.7 s
    enter.ge_t1 = S(10.7);
    check_manoeuvre_with_control(enter, f, "entering GE at 25 cm", &Flight<S>::hide_ge,
                                 "entering GE", "the GE ratio");
  }
}

// ---------------------------------------------------------------------------
TYPED_TEST(PayloadTest, UpdatesDoNotAllocate) {
  using S = TypeParam;
  payload::ConstantFlowMassEstimator<S> paper;
  payload::BlowdownMassEstimator<S> blow;
  payload::BlowdownParams<S> poly;
  poly.polytropic_exponent = S(1.2);
  payload::BlowdownMassEstimator<S> blow_poly;
  ASSERT_EQ(blow_poly.configure(payload::TankSpec<S>{}, poly), Status::kOk);
  payload::ThrustCorrectedMassEstimator<S> corr;
  sim::TankPlant<S> tank;
  payload::ThrustMeasurement<S> z;
  z.thrust_cmd_n = S(15.3);
  const std::size_t n = pvcoat::testing::allocations_in([&] {
    for (int i = 0; i < 500; ++i) {
      const double t = i * 0.002;
      const bool open = (i / 50) % 2 == 1;
      paper.command_valve(t, open);
      blow.command_valve(t, open);
      blow_poly.command_valve(t, open);
      corr.command_valve(t, open);
      tank.command_valve(open);
      paper.update(t);
      blow.update(t);
      blow_poly.update(t);
      corr.update(t, z);
      tank.step(S(0.002));
    }
  });
  EXPECT_EQ(n, 0u);
  EXPECT_LT(blow.mass_kg(), payload::TankSpec<S>{}.initial_mass_kg());
  // The bench-test fit and the simulated bench test do not allocate either.
  static S t[100], v[100];
  sim::Random rng(1);
  Status fit_status = Status::kNotInitialized;
  const std::size_t n_fit = pvcoat::testing::allocations_in([&] {
    const auto b = sim::simulate_bench_test(sim::TankPlantParams<S>{}, S(80), S(1), S(1e-6), rng, t, v, 100);
    fit_status = payload::fit_blowdown(payload::TankSpec<S>{}, t, v, b.value).status;
  });
  EXPECT_EQ(n_fit, 0u);
  EXPECT_EQ(fit_status, Status::kOk);
}

}  // namespace
