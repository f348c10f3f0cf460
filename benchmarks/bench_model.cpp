// Loop-rate costs of the foundation: one RK4 step of the full plant (rigid body
// + motors + an external effect evaluated at each stage) and one mixer call.
#include <benchmark/benchmark.h>

#include "pvcoat/allocation.hpp"
#include "pvcoat/sim.hpp"

namespace {

template <typename S>
void BM_PlantRk4Step(benchmark::State& st) {
  pvcoat::model::ConstantWrench<S> wind;
  wind.wrench.force_w = pvcoat::Vector3<S>(S(0.1), S(-0.05), S(0));
  wind.wrench.rotor_thrust_factor = pvcoat::Vector4<S>(S(1.05), S(1.02), S(1.0), S(1.0));
  pvcoat::sim::Plant<S, pvcoat::model::ConstantWrench<S>> plant(wind);
  const auto& p = plant.model().params();
  pvcoat::model::QuadrotorState<S> x;
  x.rotor_speed_rad_s.setConstant(p.hover_omega_rad_s(p.mass_kg));
  x.omega_b = pvcoat::Vector3<S>(S(0.1), S(-0.2), S(0.05));
  (void)plant.reset(x);
  const pvcoat::Vector4<S> cmd(S(790), S(780), S(770), S(790));
  for (auto _ : st) {
    (void)plant.step(S(1e-3), cmd, S(1.56));
    benchmark::DoNotOptimize(plant.state());
  }
}
BENCHMARK_TEMPLATE(BM_PlantRk4Step, double);
BENCHMARK_TEMPLATE(BM_PlantRk4Step, float);

template <typename S>
void BM_MixerSaturated(benchmark::State& st) {
  const pvcoat::allocation::Mixer<S> mixer;
  pvcoat::allocation::MixerOutput<S> out;
  // near-maximum thrust with roll and yaw: every desaturation step runs
  S thrust = S(27.5);
  const pvcoat::Vector3<S> tau(S(0.3), S(-0.1), S(0.2));
  for (auto _ : st) {
    benchmark::DoNotOptimize(thrust);
    (void)mixer.mix(thrust, tau, out);
    benchmark::DoNotOptimize(out);
  }
}
BENCHMARK_TEMPLATE(BM_MixerSaturated, double);
BENCHMARK_TEMPLATE(BM_MixerSaturated, float);

template <typename S>
void BM_MixerUnsaturated(benchmark::State& st) {
  const pvcoat::allocation::Mixer<S> mixer;
  pvcoat::allocation::MixerOutput<S> out;
  S thrust = S(15.3);
  const pvcoat::Vector3<S> tau(S(0.02), S(-0.01), S(0.002));
  for (auto _ : st) {
    benchmark::DoNotOptimize(thrust);
    (void)mixer.mix(thrust, tau, out);
    benchmark::DoNotOptimize(out);
  }
}
BENCHMARK_TEMPLATE(BM_MixerUnsaturated, double);

}  // namespace
