// benchmarks/msckf_streams.hpp — the MSCKF's operating point, shared by the
// timing benchmarks (bench_estimation.cpp) and the instruction budgets
// (budget.cpp): the square flight simulated once (500 Hz IMU, 30 Hz stereo
// with up to 2 x 250 tracked features), and a filter started on it.
#pragma once

#include <algorithm>
#include <ctime>
#include <memory>
#include <vector>

#include "pvcoat/estimation.hpp"
#include "pvcoat/sim.hpp"

namespace pvcoat::bench {

struct Streams {
  struct Imu {
    double t;
    Eigen::Vector3d w, a;
  };
  struct Frame {
    double t;
    std::vector<estimation::FeatureObservation<double>> obs;
    std::vector<Imu> imu_before;  // samples with t <= frame time, after the previous frame
  };
  std::vector<Frame> frames;
  sim::TrajectorySample start;
};

inline const Streams& streams() {
  static const Streams s = [] {
    Streams out;
    const auto traj = sim::square_flight();
    auto field = std::make_unique<sim::LandmarkField<4096>>();
    sim::LandmarkField<4096>::Options lo;
    lo.n_ground = 1600;
    lo.n_walls = 2300;
    field->generate(lo, 3);
    sim::StereoSimParams so;
    so.max_features = 250;
    so.track_loss_prob = 0.005;
    const auto rig = estimation::StereoRig<double>::d455_like();
    auto cam = std::make_unique<sim::StereoFeatureSimulator<4096, 512>>(rig, *field, so, 9);
    sim::ImuSimulator imu(estimation::ImuNoise<double>{}, 500.0, 4);
    auto frame = std::make_unique<sim::StereoFeatureSimulator<4096, 512>::Frame>();
    out.start = traj.sample(0.0);
    const double dt_cam = 1.0 / 30.0;
    long imu_i = 1;
    for (int k = 1; k <= 300; ++k) {
      Streams::Frame f;
      f.t = k * dt_cam;
      while (double(imu_i) * 0.002 <= f.t + 1e-9) {
        Streams::Imu m;
        m.t = double(imu_i) * 0.002;
        imu.measure(traj.sample(m.t), m.w, m.a);
        f.imu_before.push_back(m);
        ++imu_i;
      }
      const auto sc = traj.sample(f.t);
      cam->render(f.t, sc.R_wb, sc.p_w, *frame);
      f.obs.assign(frame->obs.begin(), frame->obs.begin() + frame->n);
      out.frames.push_back(std::move(f));
    }
    return out;
  }();
  return s;
}

/// Thread CPU time (s): on a shared machine the wall clock also counts preemption.
inline double cpu_now() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

template <typename S, typename Config = estimation::DefaultMsckfConfig>
using Filter = estimation::Msckf<S, Config>;

/// keyframes: E5's keyframe window (a keyframe per stereo baseline of travel or 0.1 rad).
template <typename S, typename Config = estimation::DefaultMsckfConfig>
std::unique_ptr<Filter<S, Config>> make_filter(bool keyframes = false) {
  auto f = std::make_unique<Filter<S, Config>>();
  estimation::MsckfOptions<S> o;
  const auto rig = estimation::StereoRig<double>::d455_like();
  for (int c = 0; c < 2; ++c) {
    o.rig.cam[c].fx = S(rig.cam[c].fx);
    o.rig.cam[c].fy = S(rig.cam[c].fy);
    o.rig.cam[c].cx = S(rig.cam[c].cx);
    o.rig.cam[c].cy = S(rig.cam[c].cy);
    o.rig.cam[c].k1 = S(rig.cam[c].k1);
    o.rig.cam[c].k2 = S(rig.cam[c].k2);
    o.rig.cam[c].p1 = S(rig.cam[c].p1);
    o.rig.cam[c].p2 = S(rig.cam[c].p2);
    o.rig.R_ci[c] = rig.R_ci[c].cast<S>();
    o.rig.t_ci[c] = rig.t_ci[c].cast<S>();
  }
  if (keyframes) {
    o.keyframe_min_translation_m = (o.rig.t_ci[1] - o.rig.t_ci[0]).norm();
    o.keyframe_min_rotation_rad = S(0.1);
  }
  f->configure(o);
  const auto& s0 = streams().start;
  estimation::ImuState<S> x;
  x.q_wb = Quaternion<S>(Eigen::Quaterniond(s0.R_wb).cast<S>());
  x.p_w = s0.p_w.cast<S>();
  x.v_w = s0.v_w.cast<S>();
  f->initialize(0.0, x);
  return f;
}

/// A recorded frame's observations in the filter's scalar (obs holds >= as many).
template <typename Frame, typename S>
void to_filter_observations(const Frame& fr, std::vector<estimation::FeatureObservation<S>>& obs) {
  for (std::size_t j = 0; j < fr.obs.size(); ++j) {
    obs[j].id = fr.obs[j].id;
    obs[j].cam = fr.obs[j].cam;
    obs[j].u = S(fr.obs[j].u);
    obs[j].v = S(fr.obs[j].v);
  }
}

}  // namespace pvcoat::bench
