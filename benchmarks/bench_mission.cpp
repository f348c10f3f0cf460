// Benchmarks of the detection-to-coating chain: one detection (RANSAC over the
// detector box of a simulated 160 x 120 depth frame, corners, fusion), the
// corner extraction alone, one coverage-path sample, planning a whole panel,
// the liquid-aware plan (budget + path at its speeds), one stage-manager
// step; float and double.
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

// The liquid-aware plan of the same panel: the budget's bisection over the
// sweeps (planning/liquid_budget.hpp) and the path at its speeds, from the
// paper's tank full (what CoatingMission does when it enters Approach).
template <typename S>
void BM_MissionLiquidPlan(benchmark::State& state) {
  const auto panel = bench_panel<S>();
  auto path = std::make_unique<pvcoat::planning::CoveragePath<S>>();
  const pvcoat::planning::CoverageOptions<S> opt;
  const Vector3<S> start(S(-1), S(-1), S(0.5));
  pvcoat::payload::BlowdownModel<S> model;
  auto lp = std::make_unique<pvcoat::planning::LiquidPlan<S, 256>>();
  const pvcoat::planning::ApplicationOptions<S> ao;
  const S full = model.liquid_m3(model.initial_state());
  for (auto _ : state) {
    (void)path->plan(panel, start, opt);
    (void)pvcoat::planning::plan_liquid(*path, opt, model, full, S(1), ao, *lp);
    benchmark::DoNotOptimize(path->plan(panel, start, opt, lp->speed_m_s.data(), lp->sweeps));
  }
  state.counters["sweeps_fed"] = static_cast<double>(lp->sweeps_fed);
}
BENCHMARK_TEMPLATE(BM_MissionLiquidPlan, float);
BENCHMARK_TEMPLATE(BM_MissionLiquidPlan, double);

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
    in.t_s += 0.01;
    benchmark::DoNotOptimize(sm.step(in, out));
  }
}
BENCHMARK_TEMPLATE(BM_MissionStageStep, float);
BENCHMARK_TEMPLATE(BM_MissionStageStep, double);

}  // namespace

// ---------------------------------------------------------------------------
// The flight-side tick of the whole mission with VIO in the loop: what the
// vehicle runs per 2 ms IMU sample (MsckfNavigation::imu + CoatingMission::step)
// plus, on the ticks a stereo frame arrives (30 Hz), the MSCKF update, so the
// frame cost is amortised over the ticks as on the vehicle. The world
// (sim::CoatingWorld) runs between ticks and is not timed (manual timing);
// sim::CoatingRun is the same set-up and feed as run_coating_mission's.
// The vehicle is first flown into the Coat stage (40 s of mission). Counters:
// median_us and max_us of the ticks, frame ticks included.
#include <algorithm>
#include <chrono>
#include <vector>

#include "pvcoat/sim/coating_scenario.hpp"

namespace {

void BM_CoatingMissionTick(benchmark::State& state) {
  namespace sim = pvcoat::sim;
  sim::CoatingScenario sc;
  const Eigen::Vector3d c(3.0, 0.0, 0.7);
  (void)sc.world.panel.from_centre(c, 1.1, 2.3, 12.4 * pvcoat::kPi<double> / 180.0);
  sc.mission.search_point_w = c + Eigen::Vector3d(0.0, 0.0, 2.3);
  const sim::VehicleIdentification id = sim::identify_vehicle(sc.world);
  auto run = std::make_unique<sim::CoatingRun<sim::VioNavigation>>();
  if (run->setup(sc, id) != pvcoat::Status::kOk) {
    state.SkipWithError("setup failed");
    return;
  }
  std::vector<double> ticks_us;
  ticks_us.reserve(1 << 20);
  pvcoat::mission::MissionCommands cmd;
  // One tick: the world until the next IMU sample (untimed), then the flight
  // side's work for it and for the stereo frame or detection that came with
  // it (timed), in the order run_coating_mission does it.
  const auto tick = [&](bool timed) {
    unsigned ev = 0;
    while (!(ev & sim::CoatingWorld::kEventImu)) ev |= run->step_world();
    cmd.start = run->world().time_s() > sc.start_at_s &&
                run->output().stage.stage == pvcoat::mission::Stage::kIdle;
    const auto t0 = std::chrono::steady_clock::now();
    run->fly_imu(cmd);
    if (ev & sim::CoatingWorld::kEventStereo) run->fly_frame();
    if (ev & sim::CoatingWorld::kEventDepth) run->fly_detection();
    if (ev & sim::CoatingWorld::kEventRange) run->fly_range();
    const auto t1 = std::chrono::steady_clock::now();
    const double us = std::chrono::duration<double, std::micro>(t1 - t0).count();
    if (timed) ticks_us.push_back(us);
    return us;
  };
  while (run->world().time_s() < 40.0) (void)tick(false);
  if (run->output().stage.stage != pvcoat::mission::Stage::kCoat) {
    state.SkipWithError("the mission did not reach Coat in 40 s");
    return;
  }
  for (auto _ : state) state.SetIterationTime(1e-6 * tick(true));
  std::sort(ticks_us.begin(), ticks_us.end());
  state.counters["median_us"] = ticks_us[ticks_us.size() / 2];
  state.counters["max_us"] = ticks_us.back();
}
BENCHMARK(BM_CoatingMissionTick)->UseManualTime()->Iterations(20000);

}  // namespace
