// Benchmarks of the detection-to-coating chain: one detection (RANSAC over the
// detector box of a simulated 160 x 120 depth frame, corners, fusion), the
// corner extraction alone, one coverage-path sample, planning a whole panel,
// one stage-manager step; float and double.
// Run: build/ci/benchmarks/pvcoat_bench --benchmark_filter=Mission
//      --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <array>
#include <cmath>
#include <memory>

#include "pvcoat/mission.hpp"
#include "pvcoat/perception.hpp"
#include "pvcoat/planning.hpp"
#include "pvcoat/sim/depth_camera.hpp"

namespace {

using pvcoat::Vector3;

template <typename S>
pvcoat::geometry::Panel<S> bench_panel() {
  const double t = 12.4 * 3.14159265358979 / 180.0;
  const double c = 1.1 * std::cos(t), z = 1.1 * std::sin(t);
  std::array<Vector3<S>, 4> k = {Vector3<S>(S(0), S(0), S(0.8)), Vector3<S>(S(2.3), S(0), S(0.8)),
                                 Vector3<S>(S(2.3), S(c), S(0.8 + z)), Vector3<S>(S(0), S(c), S(0.8 + z))};
  pvcoat::geometry::Panel<S> p;
  (void)p.from_corners(k);
  return p;
}

template <typename S>
void BM_MissionDetection(benchmark::State& state) {
  using Cam = pvcoat::sim::DepthCamera<S, 160, 120>;
  const auto panel = bench_panel<S>();
  auto cam = std::make_unique<Cam>();
  auto cloud = std::make_unique<typename Cam::Cloud>();
  pvcoat::sim::DetectorBox b;
  const Vector3<S> p_wc(S(1.15), S(0.55), S(2.9));
  (void)cam->render(panel, pvcoat::sim::nadir_camera_rotation<S>(), p_wc, *cloud, b);
  auto est = std::make_unique<pvcoat::perception::PanelEstimator<S, 4096>>(3);
  pvcoat::perception::CameraPose<S> T;
  T.R_wc = pvcoat::sim::nadir_camera_rotation<S>();
  T.p_wc = p_wc;
  pvcoat::perception::DetectionReport<S> rep;
  for (auto _ : state) {
    est->reset();
    benchmark::DoNotOptimize(est->update(cloud->data(), 160, 120, {b.u_min, b.v_min, b.u_max, b.v_max}, T, rep));
  }
  state.counters["points"] = static_cast<double>(rep.plane.point_count);
  state.counters["iterations"] = static_cast<double>(rep.plane.iterations);
}
BENCHMARK_TEMPLATE(BM_MissionDetection, float);
BENCHMARK_TEMPLATE(BM_MissionDetection, double);

template <typename S>
void BM_MissionPlan(benchmark::State& state) {
  const auto panel = bench_panel<S>();
  auto path = std::make_unique<pvcoat::planning::CoveragePath<S>>();
  const pvcoat::planning::CoverageOptions<S> opt;
  for (auto _ : state) {
    benchmark::DoNotOptimize(path->plan(panel, Vector3<S>(S(-1), S(-1), S(0.5)), opt));
  }
}
BENCHMARK_TEMPLATE(BM_MissionPlan, float);
BENCHMARK_TEMPLATE(BM_MissionPlan, double);

template <typename S>
void BM_MissionSample(benchmark::State& state) {
  const auto panel = bench_panel<S>();
  auto path = std::make_unique<pvcoat::planning::CoveragePath<S>>();
  (void)path->plan(panel, Vector3<S>(S(-1), S(-1), S(0.5)), pvcoat::planning::CoverageOptions<S>{});
  pvcoat::planning::CoverageSample<S> smp;
  S t = S(0);
  const S T = path->duration_s();
  for (auto _ : state) {
    t += S(0.37);
    if (t > T) t -= T;
    benchmark::DoNotOptimize(path->sample(t, smp));
    benchmark::DoNotOptimize(smp.p_w);
  }
}
BENCHMARK_TEMPLATE(BM_MissionSample, float);
BENCHMARK_TEMPLATE(BM_MissionSample, double);

template <typename S>
void BM_MissionStageStep(benchmark::State& state) {
  pvcoat::mission::StageManager<S> sm;
  pvcoat::mission::StageInputs<S> in;
  pvcoat::mission::StageOutput<S> out;
  in.start_command = true;
  for (auto _ : state) {
    in.t_s += S(0.01);
    benchmark::DoNotOptimize(sm.step(in, out));
  }
}
BENCHMARK_TEMPLATE(BM_MissionStageStep, float);
BENCHMARK_TEMPLATE(BM_MissionStageStep, double);

}  // namespace
