// Benchmarks of the ground-effect path: one rotor's exact overlap, and the
// compensation of all 4 rotors (overlap + heights + ratios) over 1, 4 and 16
// panels, double and float. Poses cycle through 16 points around the panel's
// edge so that every overlap case (inside, partial, corner, outside) occurs.
// Run: build/ci/benchmarks/pvcoat_bench --benchmark_filter=Aero
//      --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <array>
#include <cmath>

#include "pvcoat/aero.hpp"
#include "pvcoat/geometry.hpp"

namespace {

using pvcoat::Quaternion;
using pvcoat::Vector2;
using pvcoat::Vector3;
using pvcoat::Vector4;

template <typename S>
std::array<Vector3<S>, 4> panel_corners(int k) {
  // Row of 1.1 x 2.3 m panels, 5 cm gaps, tilted 12.4 deg about x.
  const S t = S(12.4 * 3.14159265358979 / 180.0);
  const S x0 = S(1.15) * S(k), x1 = x0 + S(1.1);
  const S c = S(2.3) * std::cos(t), z = S(2.3) * std::sin(t);
  return {Vector3<S>(x0, 0, 0), Vector3<S>(x1, 0, 0), Vector3<S>(x1, c, z), Vector3<S>(x0, c, z)};
}

/// 16 poses on a circle of `radius_m` around the first panel's corner (1.1, 0)
/// at 25 cm: with 0.15 m inside, across both edges and outside.
template <typename S>
std::array<Vector3<S>, 16> poses(S radius_m = S(0.15)) {
  std::array<Vector3<S>, 16> p;
  for (std::size_t i = 0; i < 16; ++i) {
    const S a = S(2 * 3.14159265358979 / 16.0) * S(i);
    p[i] = Vector3<S>(S(1.1) + radius_m * std::cos(a), radius_m * std::sin(a), S(0.25));
  }
  return p;
}

/// One rotor's overlap with the first panel, cycling through poses(radius_m).
template <typename S>
void overlap_one_rotor(benchmark::State& state, S radius_m) {
  pvcoat::geometry::Panel<S> panel;
  (void)panel.from_corners(panel_corners<S>(0));
  const auto p = poses<S>(radius_m);
  std::size_t i = 0;
  for (auto _ : state) {
    S alpha = panel.overlap_fraction(p[i], S(0.1));
    benchmark::DoNotOptimize(alpha);
    i = (i + 1) & 15u;
  }
}

template <typename S>
void BM_AeroOverlapOneRotor(benchmark::State& state) {
  overlap_one_rotor<S>(state, S(0.15));
}

// The general (corner) path: the panel corner lies inside every disc.
template <typename S>
void BM_AeroOverlapOneRotorCorner(benchmark::State& state) {
  overlap_one_rotor<S>(state, S(0.05));
}

template <typename S, int N>
void BM_AeroCompensation4Rotors(benchmark::State& state) {
  pvcoat::geometry::PanelArray<S, N> arr;
  for (int k = 0; k < N; ++k) (void)arr.add_from_corners(panel_corners<S>(k));
  pvcoat::aero::GroundEffectCompensation<pvcoat::geometry::PanelArray<S, N>> comp(arr);
  // The paper's rho and vehicle, set explicitly (unconfigured it returns kNotInitialized).
  (void)comp.configure(pvcoat::aero::GroundEffectCompensationParams<S>{}, pvcoat::model::paper_vehicle<S>());
  const auto p = poses<S>();
  const Quaternion<S> q(Eigen::AngleAxis<S>(S(0.05), Vector3<S>::UnitX()));
  Vector4<S> ratio;
  std::size_t i = 0;
  for (auto _ : state) {
    const auto s = comp.rotor_force_ratio(p[i], q, p[i], ratio);
    benchmark::DoNotOptimize(s);
    benchmark::DoNotOptimize(ratio);
    i = (i + 1) & 15u;
  }
}

template <typename S>
void BM_AeroCompensation4RotorsOnePanel(benchmark::State& state) {
  pvcoat::geometry::Panel<S> panel;
  (void)panel.from_corners(panel_corners<S>(0));
  pvcoat::aero::GroundEffectCompensation<pvcoat::geometry::Panel<S>> comp(panel);
  // The paper's rho and vehicle, set explicitly (unconfigured it returns kNotInitialized).
  (void)comp.configure(pvcoat::aero::GroundEffectCompensationParams<S>{}, pvcoat::model::paper_vehicle<S>());
  const auto p = poses<S>();
  const Quaternion<S> q(Eigen::AngleAxis<S>(S(0.05), Vector3<S>::UnitX()));
  Vector4<S> ratio;
  std::size_t i = 0;
  for (auto _ : state) {
    const auto s = comp.rotor_force_ratio(p[i], q, p[i], ratio);
    benchmark::DoNotOptimize(s);
    benchmark::DoNotOptimize(ratio);
    i = (i + 1) & 15u;
  }
}

BENCHMARK_TEMPLATE(BM_AeroOverlapOneRotor, double);
BENCHMARK_TEMPLATE(BM_AeroOverlapOneRotor, float);
BENCHMARK_TEMPLATE(BM_AeroOverlapOneRotorCorner, double);
BENCHMARK_TEMPLATE(BM_AeroOverlapOneRotorCorner, float);
BENCHMARK_TEMPLATE(BM_AeroCompensation4RotorsOnePanel, double);
BENCHMARK_TEMPLATE(BM_AeroCompensation4RotorsOnePanel, float);
BENCHMARK_TEMPLATE(BM_AeroCompensation4Rotors, double, 1);
BENCHMARK_TEMPLATE(BM_AeroCompensation4Rotors, double, 4);
BENCHMARK_TEMPLATE(BM_AeroCompensation4Rotors, double, 16);
BENCHMARK_TEMPLATE(BM_AeroCompensation4Rotors, float, 1);
BENCHMARK_TEMPLATE(BM_AeroCompensation4Rotors, float, 4);
BENCHMARK_TEMPLATE(BM_AeroCompensation4Rotors, float, 16);

}  // namespace
