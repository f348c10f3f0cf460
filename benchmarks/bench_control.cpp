// One cascade step: position + attitude + rate + mixer (+ ground-effect
// compensation of 4 rotors over one panel, aero::GroundEffectCompensation,
// + mass estimate, payload::ConstantFlowMassEstimator), every stage run on every call (position at 500 Hz too, the
// worst case). Report medians:
//   pvcoat_bench --benchmark_filter=Cascade --benchmark_repetitions=5
//                --benchmark_report_aggregates_only=true
#include <array>
#include <cmath>

#include <benchmark/benchmark.h>

#include "cascade_setup.hpp"

namespace {

using namespace pvcoat;
using namespace pvcoat::bench;

template <typename Cascade, typename S>
void run(benchmark::State& st, Cascade& c, const Vector3<S>& p_w = Vector3<S>(S(0.1), S(0.2), S(0.26))) {
  OperatingPoint<S> op(c, p_w);
  model::QuadrotorState<S>& x = op.x;
  const control::PositionSetpoint<S>& sp = op.sp;
  control::CascadeOutput<S> out;
  std::size_t k = 0;
  for (auto _ : st) {
    op.wiggle(k++);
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
