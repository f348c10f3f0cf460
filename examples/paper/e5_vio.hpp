// examples/e5_vio.hpp — experiment E5 of the paper (Table I): a 12-minute
// square flight with stereo VIO (MSCKF, 500 Hz IMU, 30 Hz stereo with up to
// 250 tracked landmarks, 11 clones as keyframes or as a sliding window, 40
// features per update, optionally 40 SLAM landmarks in the state) in the
// simulator with EuRoC-class sensor noise (accel 2e-3 m/s^2/sqrt(Hz), gyro
// 1.7e-4 rad/s/sqrt(Hz), 1 px), scored against truth over several seeds.
// Paper: 4.4 cm position RMSE, 2.6 deg attitude RMSE against motion capture.
// Header-only so that paper_experiments (or any program) can call run_e5().
#pragma once

#include <cmath>
#include <cstdint>

#include "pvcoat/estimation/msckf.hpp"
#include "pvcoat/sim/vio_scenario.hpp"

namespace pvcoat::examples {

struct E5Result {
  double rmse_pos_cm = 0.0;  // pooled over runs: sqrt(mean of per-run MSE)
  double rmse_att_deg = 0.0;
  double nees_pos = 0.0;     // mean over runs of the time-averaged 3-DoF NEES
  double nees_ori = 0.0;
  double worst_rmse_pos_cm = 0.0;
  int runs = 0;
  int failed_runs = 0;
};

/// The filter configurations E5 compares.
enum class E5Filter {
  kKeyframesLandmarks,  // keyframe window + 40 SLAM landmarks (the E5 filter)
  kKeyframes,           // keyframe window, pure MSCKF
  kSliding,             // OpenVINS' sliding window of the 11 latest frames, pure MSCKF
};

/// `seeds` runs of `duration_s` each (the paper: 720 s). Seeds 1..seeds.
/// Keyframe window (MsckfOptions): a new keyframe per stereo baseline of
/// travel (the pair's parallax again, from the camera rig, not tuned on this
/// experiment) or 0.1 rad of turn. Landmarks: 40, the filter's largest
/// capacity (OpenVINS' EuRoC configuration keeps up to 50).
inline E5Result run_e5(int seeds = 20, double duration_s = 720.0,
                       E5Filter filter = E5Filter::kKeyframesLandmarks) {
  const bool keyframes = filter != E5Filter::kSliding;
  E5Result out;
  double mse_p = 0.0, mse_a = 0.0;
  for (int s = 1; s <= seeds; ++s) {
    sim::VioScenarioOptions o;
    o.trajectory = sim::square_flight(3.0, 1.2, 30.0);
    o.duration_s = duration_s;
    o.seed = static_cast<std::uint64_t>(s);
    o.camera.max_features = 250;
    o.camera.sigma_pixel_px = 1.0;
    estimation::MsckfOptions<double> fo;
    if (keyframes) {
      // The scenario gives the filter this rig (sim/vio_scenario.hpp).
      const auto rig = estimation::StereoRig<double>::d455_like();
      fo.keyframe_min_translation_m = (rig.t_ci[1] - rig.t_ci[0]).norm();
      fo.keyframe_min_rotation_rad = 0.1;
    }
    const auto noop = [](double, auto&, const auto&) {};
    const auto r = filter == E5Filter::kKeyframesLandmarks
                       ? sim::run_vio_scenario<double, estimation::LandmarkMsckfConfig>(o, fo, noop)
                       : sim::run_vio_scenario<double>(o, fo, noop);
    if (!r.ok) {
      ++out.failed_runs;
      continue;
    }
    mse_p += r.rmse_pos_m * r.rmse_pos_m;
    mse_a += r.rmse_att_deg * r.rmse_att_deg;
    out.nees_pos += r.nees_pos;
    out.nees_ori += r.nees_ori;
    out.worst_rmse_pos_cm = std::fmax(out.worst_rmse_pos_cm, 100.0 * r.rmse_pos_m);
    ++out.runs;
  }
  if (out.runs > 0) {
    out.rmse_pos_cm = 100.0 * std::sqrt(mse_p / out.runs);
    out.rmse_att_deg = std::sqrt(mse_a / out.runs);
    out.nees_pos /= out.runs;
    out.nees_ori /= out.runs;
  }
  return out;
}

}  // namespace pvcoat::examples
