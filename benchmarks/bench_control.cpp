// One cascade step: position + attitude + rate + mixer (+ ground-effect
// compensation of 4 rotors over one panel, aero::GroundEffectCompensation,
// + mass estimate, payload::ConstantFlowMassEstimator), every stage run on every call (position at 500 Hz too, the
// worst case). Report medians:
//   pvcoat_bench --benchmark_filter=Cascade --benchmark_repetitions=5
//                --benchmark_report_aggregates_only=true
#include <array>
#include <cmath>

#include <benchmark/benchmark.h>

#include "pvcoat/aero.hpp"
#include "pvcoat/control.hpp"
#include "pvcoat/geometry.hpp"
#include "pvcoat/payload.hpp"

namespace {

using namespace pvcoat;

/// The real paper eq. (6) compensation over one 1.1 x 2.3 m panel tilted
/// 12.4 deg (rising along +y, 2.3 m along x), as in the paper's E2.
template <typename S>
geometry::Panel<S> bench_panel() {
  const S tilt = S(12.4) * kPi<S> / S(180);
  const S hx = S(1.15), hy = S(0.55) * std::cos(tilt), hz = S(0.55) * std::sin(tilt);
  geometry::Panel<S> p;
  (void)p.from_corners({Vector3<S>(-hx, -hy, -hz), Vector3<S>(hx, -hy, -hz),
                        Vector3<S>(hx, hy, hz), Vector3<S>(-hx, hy, hz)});
  return p;
}

template <typename S>
using BenchGroundEffect = aero::GroundEffectCompensation<geometry::Panel<S>>;

/// Over the tilted panel with the paper's rho, set explicitly (the policy has
/// no default rho; the cascade's configure() gives it the vehicle).
template <typename S>
BenchGroundEffect<S> bench_ground_effect() {
  BenchGroundEffect<S> ge(bench_panel<S>());
  (void)ge.configure(aero::GroundEffectCompensationParams<S>{});
  return ge;
}

/// Constant-flow mass estimate, paper eq. (7), 12 s into a spray.
template <typename S>
payload::ConstantFlowMassEstimator<S> bench_mass() {
  payload::ConstantFlowMassEstimator<S> m;
  (void)m.command_valve(S(0), true);
  (void)m.update(S(12));
  return m;
}

template <typename Cascade, typename S>
void run(benchmark::State& st, Cascade& c, const Vector3<S>& p_w = Vector3<S>(S(0.1), S(0.2), S(0.26))) {
  control::CascadeConfig<S> cfg;
  cfg.position_rate_hz = S(500);  // every stage, every call
  c.configure(model::QuadrotorParams<S>{}, cfg);
  model::QuadrotorState<S> x;
  x.p_w = p_w;
  x.v_w = Vector3<S>(S(0.3), S(0), S(0.01));
  x.q_wb = Quaternion<S>(Eigen::AngleAxis<S>(S(0.05), Vector3<S>(S(1), S(2), S(3)).normalized()));
  control::PositionSetpoint<S> sp;
  sp.p_w = p_w + Vector3<S>(S(0.02), S(0), S(-0.01));
  sp.v_w = Vector3<S>(S(0.3), S(0), S(0));
  sp.yaw_rad = S(0.1);
  control::CascadeOutput<S> out;
  std::array<S, 16> wiggle;
  for (std::size_t k = 0; k < wiggle.size(); ++k) wiggle[k] = S(0.01) * std::sin(S(k));
  std::size_t k = 0;
  for (auto _ : st) {
    x.omega_b = Vector3<S>(wiggle[k & 15u], -wiggle[(k + 5) & 15u], wiggle[(k + 9) & 15u]);
    ++k;
    benchmark::DoNotOptimize(x.omega_b);
    benchmark::DoNotOptimize(c.step(x, sp, S(0.002), out));
    benchmark::DoNotOptimize(out.omega_rad_s);
  }
}

/// Over the panel's interior: every rotor fully over it (alpha = 1).
template <typename S>
void BM_CascadeFull(benchmark::State& st) {
  control::Cascade<S, BenchGroundEffect<S>, payload::ConstantFlowMassEstimator<S>> c(
      bench_ground_effect<S>(), bench_mass<S>());
  run<decltype(c), S>(st, c);
}
/// Crossing the panel's long edge (y = 0.537 m): two rotors partly over it,
/// the exact disc/polygon overlap's general path.
template <typename S>
void BM_CascadeFullEdge(benchmark::State& st) {
  control::Cascade<S, BenchGroundEffect<S>, payload::ConstantFlowMassEstimator<S>> c(
      bench_ground_effect<S>(), bench_mass<S>());
  run<decltype(c), S>(st, c, Vector3<S>(S(0.1), S(0.45), S(0.36)));
}
template <typename S>
void BM_CascadeNoCompensation(benchmark::State& st) {
  control::Cascade<S> c;  // NoCompensation, ConstantMass
  run<decltype(c), S>(st, c);
}

BENCHMARK_TEMPLATE(BM_CascadeFull, double);
BENCHMARK_TEMPLATE(BM_CascadeFull, float);
BENCHMARK_TEMPLATE(BM_CascadeFullEdge, double);
BENCHMARK_TEMPLATE(BM_CascadeFullEdge, float);
BENCHMARK_TEMPLATE(BM_CascadeNoCompensation, double);
BENCHMARK_TEMPLATE(BM_CascadeNoCompensation, float);

}  // namespace
