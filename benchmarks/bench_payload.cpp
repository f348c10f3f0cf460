// Benchmarks of the mass estimators' loop-rate update (one call per 2 ms
// control tick with the valve open: the expensive case) and of the simulated
// tank. Every estimator is restarted full every 10000 calls (20 s of open
// time, less than the ~65 s to empty) so the flowing path is what is timed;
// the restart is amortised to < 0.1 % of the time.
// Run: build/ci/benchmarks/pvcoat_bench --benchmark_filter=Payload
//        --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include "pvcoat/payload.hpp"
#include "pvcoat/sim/tank_plant.hpp"

namespace {

using namespace pvcoat;  // NOLINT: benchmark file

constexpr int kRestartEvery = 10000;

template <typename S>
void BM_Payload_ConstantFlowUpdate(benchmark::State& state) {
  payload::ConstantFlowMassEstimator<S> est;
  int i = 0;
  est.command_valve(S(0), true);
  for (auto _ : state) {
    if (++i == kRestartEvery) {
      i = 0;
      est.configure(payload::TankSpec<S>{}, payload::kDefaultFlowRateM3PerS<S>);
      est.command_valve(S(0), true);
    }
    benchmark::DoNotOptimize(est.update(S(i) * S(0.002)));
    benchmark::DoNotOptimize(est.mass_kg());
  }
}

template <typename S>
void blowdown_update(benchmark::State& state, S n_poly) {
  payload::BlowdownParams<S> bp;
  bp.polytropic_exponent = n_poly;
  payload::BlowdownMassEstimator<S> est;
  est.configure(payload::TankSpec<S>{}, bp);
  est.command_valve(S(0), true);
  int i = 0;
  for (auto _ : state) {
    if (++i == kRestartEvery) {
      i = 0;
      est.configure(payload::TankSpec<S>{}, bp);
      est.command_valve(S(0), true);
    }
    benchmark::DoNotOptimize(est.update(S(i) * S(0.002)));
    benchmark::DoNotOptimize(est.mass_kg());
  }
}
template <typename S>
void BM_Payload_BlowdownUpdateIsothermal(benchmark::State& state) {
  blowdown_update<S>(state, S(1));
}
template <typename S>
void BM_Payload_BlowdownUpdatePolytropic(benchmark::State& state) {
  blowdown_update<S>(state, S(1.2));
}

template <typename S>
void BM_Payload_ThrustCorrectedUpdate(benchmark::State& state) {
  payload::ThrustCorrectedMassEstimator<S> est;
  est.command_valve(S(0), true);
  payload::ThrustMeasurement<S> z;
  z.thrust_cmd_n = S(15.3);
  z.ge_ratio = S(1.05);
  z.accel_z_w_m_s2 = S(0.01);
  int i = 0;
  for (auto _ : state) {
    if (++i == kRestartEvery) {
      i = 0;
      est.configure(payload::TankSpec<S>{}, payload::BlowdownParams<S>{},
                    payload::ValveLatency<S>{}, payload::ThrustCorrectionOptions<S>{});
      est.command_valve(S(0), true);
    }
    z.accel_z_w_m_s2 = -z.accel_z_w_m_s2;  // keep the innovation inside the gate
    benchmark::DoNotOptimize(est.update(S(i) * S(0.002), z));
    benchmark::DoNotOptimize(est.mass_kg());
  }
}

template <typename S>
void BM_Payload_TankPlantStep1ms(benchmark::State& state) {
  sim::TankPlant<S> tank;
  tank.command_valve(true);
  int i = 0;
  for (auto _ : state) {
    if (++i == 20 * kRestartEvery) {
      i = 0;
      tank.reset();
      tank.command_valve(true);
    }
    benchmark::DoNotOptimize(tank.step(S(1e-3)));
    benchmark::DoNotOptimize(tank.mass_kg());
  }
}

BENCHMARK_TEMPLATE(BM_Payload_ConstantFlowUpdate, double);
BENCHMARK_TEMPLATE(BM_Payload_ConstantFlowUpdate, float);
BENCHMARK_TEMPLATE(BM_Payload_BlowdownUpdateIsothermal, double);
BENCHMARK_TEMPLATE(BM_Payload_BlowdownUpdateIsothermal, float);
BENCHMARK_TEMPLATE(BM_Payload_BlowdownUpdatePolytropic, double);
BENCHMARK_TEMPLATE(BM_Payload_BlowdownUpdatePolytropic, float);
BENCHMARK_TEMPLATE(BM_Payload_ThrustCorrectedUpdate, double);
BENCHMARK_TEMPLATE(BM_Payload_ThrustCorrectedUpdate, float);
BENCHMARK_TEMPLATE(BM_Payload_TankPlantStep1ms, double);
BENCHMARK_TEMPLATE(BM_Payload_TankPlantStep1ms, float);

}  // namespace
