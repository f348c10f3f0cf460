// MSCKF cost at the operating point: 500 Hz IMU, 30 Hz stereo with up
// to 2 x 250 tracked features, 11 clones, at most 40 features per update.
// The streams are simulated once (square flight), then replayed; the timed
// region is exactly Msckf::update (per frame) or Msckf::propagate (per sample).
#include <algorithm>
#include <chrono>
#include <ctime>
#include <memory>
#include <vector>

#include <benchmark/benchmark.h>

#include "msckf_streams.hpp"

namespace {

using namespace pvcoat;
using namespace pvcoat::bench;

template <typename S, typename Config = estimation::DefaultMsckfConfig, bool Keyframes = false>
void BM_MsckfFrame(benchmark::State& state) {
  const Streams& st = streams();
  auto f = make_filter<S, Config>(Keyframes);
  std::vector<estimation::FeatureObservation<S>> obs(512);
  std::size_t k = 0;
  double max_s = 0.0, sum_s = 0.0, sum_feat = 0.0, sum_obs = 0.0, sum_slam = 0.0, cpu_max = 0.0, cpu_sum = 0.0;
  long n = 0;
  for (auto _ : state) {
    if (k == st.frames.size()) {
      k = 0;
      f = make_filter<S, Config>(Keyframes);
    }
    const auto& fr = st.frames[k++];
    for (const auto& m : fr.imu_before) f->propagate(m.t, m.w.cast<S>(), m.a.cast<S>());
    to_filter_observations(fr, obs);
    estimation::MsckfFrameStats stats;
    const double c0 = cpu_now();
    const auto t0 = std::chrono::steady_clock::now();
    f->update(fr.t, obs.data(), static_cast<int>(fr.obs.size()), &stats);
    const auto t1 = std::chrono::steady_clock::now();
    const double cdt = cpu_now() - c0;
    const double dt = std::chrono::duration<double>(t1 - t0).count();
    state.SetIterationTime(dt);
    if (k > 15) {  // after the window has filled
      max_s = std::max(max_s, dt);
      sum_s += dt;
      cpu_max = std::max(cpu_max, cdt);
      cpu_sum += cdt;
      sum_feat += stats.features_used;
      sum_slam += stats.slam_updates;
      sum_obs += double(fr.obs.size());
      ++n;
    }
  }
  state.counters["max_ms"] = max_s * 1e3;
  state.counters["mean_ms"] = n ? sum_s / double(n) * 1e3 : 0.0;
  state.counters["cpu_max_ms"] = cpu_max * 1e3;
  state.counters["cpu_mean_ms"] = n ? cpu_sum / double(n) * 1e3 : 0.0;
  state.counters["features_per_update"] = n ? sum_feat / double(n) : 0.0;
  state.counters["observations_per_frame"] = n ? sum_obs / double(n) : 0.0;
  state.counters["landmarks_per_update"] = n ? sum_slam / double(n) : 0.0;
}

template <typename S>
void BM_MsckfImuSample(benchmark::State& state) {
  const Streams& st = streams();
  auto f = make_filter<S>();
  // fill the window first so the cross-covariance with 11 clones is carried
  std::vector<estimation::FeatureObservation<S>> obs(512);
  for (std::size_t k = 0; k < 30; ++k) {
    const auto& fr = st.frames[k];
    for (const auto& m : fr.imu_before) f->propagate(m.t, m.w.cast<S>(), m.a.cast<S>());
    to_filter_observations(fr, obs);
    f->update(fr.t, obs.data(), static_cast<int>(fr.obs.size()));
  }
  const Vector3<S> w(S(0.01), S(-0.02), S(0.03)), a(S(0.1), S(0.05), S(9.81));
  double t = f->time_s();
  for (auto _ : state) {
    t += 0.002;
    benchmark::DoNotOptimize(f->propagate(t, w, a));
  }
}

BENCHMARK_TEMPLATE(BM_MsckfFrame, double)->UseManualTime()->Iterations(3000)->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_MsckfFrame, float)->UseManualTime()->Iterations(3000)->Unit(benchmark::kMillisecond);
// Online extrinsics (2 x 6) and time offset estimated: 13 more states.
BENCHMARK_TEMPLATE(BM_MsckfFrame, double, estimation::CalibratingMsckfConfig)->UseManualTime()->Iterations(3000)->Unit(benchmark::kMillisecond);
// E5's keyframe window (the same filter type; fewer views per update).
BENCHMARK_TEMPLATE(BM_MsckfFrame, double, estimation::DefaultMsckfConfig, true)->UseManualTime()->Iterations(3000)->Unit(benchmark::kMillisecond);
// E5's filter: keyframe window and 40 SLAM landmarks (120 more states).
BENCHMARK_TEMPLATE(BM_MsckfFrame, double, estimation::LandmarkMsckfConfig, true)->UseManualTime()->Iterations(3000)->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_MsckfImuSample, double)->Unit(benchmark::kMicrosecond);
BENCHMARK_TEMPLATE(BM_MsckfImuSample, float)->Unit(benchmark::kMicrosecond);

}  // namespace
