// pvcoat/sim/stereo_feature_simulator.hpp — what a stereo feature tracker
// would output: IDs that persist while a landmark stays visible (and are
// renewed after it leaves the view or the tracker randomly loses it),
// distorted pixels with Gaussian noise, gross-outlier tracks (a mismatched
// track jumps by tens of pixels), and camera dropouts (empty frames, all
// tracks lost). The true camera model is the estimation::StereoRig given at
// construction; the filter under test should be given its own calibration.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>

#include <Eigen/Core>

#include "pvcoat/estimation/camera_model.hpp"
#include "pvcoat/estimation/feature_track.hpp"
#include "pvcoat/sim/landmark_field.hpp"
#include "pvcoat/sim/random.hpp"

namespace pvcoat::sim {

struct StereoSimParams {
  int max_features = 250;              // landmarks tracked at once (each up to 2 observations)
  double sigma_pixel_px = 1.0;            // px
  double outlier_track_fraction = 0.0; // fraction of new tracks that are gross mismatches
  double outlier_jump_px = 25.0;       // typical size of a mismatch error
  double track_loss_prob = 0.01;       // per frame per track
  double min_depth_m = 0.2, max_depth_m = 15.0;
  double dropout_start_s = -1.0, dropout_end_s = -1.0;  // one dropout window
};

template <int MaxLandmarks = 4096, int MaxObs = 512>
class StereoFeatureSimulator {
 public:
  using Observation = estimation::FeatureObservation<double>;
  struct Frame {
    std::array<Observation, static_cast<std::size_t>(MaxObs)> obs{};
    int n = 0;
  };

  StereoFeatureSimulator(const estimation::StereoRig<double>& rig,
                         const LandmarkField<MaxLandmarks>& field, const StereoSimParams& opt,
                         std::uint64_t seed)
      : rig_(rig), field_(&field), opt_(opt), rng_(seed), outlier_rng_(seed ^ 0x5DEECE66Dull) {
    id_.fill(0);
    outlier_.fill(false);
  }

  /// Renders the frame at time t for the IMU pose (R_wb, p_wb).
  void render(double t, const Eigen::Matrix3d& R_wb, const Eigen::Vector3d& p_wb, Frame& out) {
    out.n = 0;
    const bool dropped = t >= opt_.dropout_start_s && t < opt_.dropout_end_s;
    const int n_lm = field_->size();
    int tracked = 0;
    // pass 1: continue existing tracks; pass 2: start new ones from a random offset
    for (int pass = 0; pass < 2; ++pass) {
      const int start = pass == 0 ? 0 : static_cast<int>(rng_.uniform() * n_lm);
      for (int k = 0; k < n_lm; ++k) {
        const int i = (start + k) % n_lm;
        const std::size_t ui = static_cast<std::size_t>(i);
        if ((pass == 0) != (id_[ui] != 0)) continue;
        if (pass == 1 && tracked >= opt_.max_features) break;
        Eigen::Vector2d uv[2];
        bool vis[2];
        const Eigen::Vector3d p_i = R_wb.transpose() * (field_->point(i) - p_wb);
        for (int c = 0; c < 2; ++c) {
          const Eigen::Vector3d p_c = rig_.R_ci[c] * p_i + rig_.t_ci[c];
          vis[c] = p_c.z() > opt_.min_depth_m && p_c.z() < opt_.max_depth_m &&
                   rig_.cam[c].project(p_c, uv[c]) == Status::kOk && rig_.cam[c].in_image(uv[c]);
        }
        const bool lose = pass == 0 && rng_.uniform() < opt_.track_loss_prob;
        if (dropped || !(vis[0] || vis[1]) || lose || (pass == 0 && tracked >= opt_.max_features)) {
          id_[ui] = 0;
          continue;
        }
        if (pass == 1) {
          index_of_id_[static_cast<std::size_t>(next_id_ % kIdRing)] = i;
          id_[ui] = next_id_++;
          outlier_[ui] = outlier_rng_.uniform() < opt_.outlier_track_fraction;
        }
        ++tracked;
        for (int c = 0; c < 2; ++c) {
          if (!vis[c] || out.n >= MaxObs) continue;
          Eigen::Vector2d px = uv[c] + opt_.sigma_pixel_px * rng_.normal_vector<2>();
          if (outlier_[ui]) {
            px += opt_.outlier_jump_px * outlier_rng_.uniform_vector<2>(-1, 1);
          }
          if (!rig_.cam[c].in_image(px)) continue;
          Observation& o = out.obs[static_cast<std::size_t>(out.n++)];
          o.id = id_[ui];
          o.cam = static_cast<std::uint8_t>(c);
          o.u = px.x();
          o.v = px.y();
        }
      }
    }
  }

  /// True position (world) of the landmark behind a live track ID, for
  /// scoring estimated landmarks; false if the track is not live.
  bool landmark_position(std::uint64_t id, Eigen::Vector3d& p_w) const {
    const int i = index_of_id_[static_cast<std::size_t>(id % kIdRing)];
    if (i < 0 || id_[static_cast<std::size_t>(i)] != id) return false;
    p_w = field_->point(i);
    return true;
  }

 private:
  static constexpr std::uint64_t kIdRing = 8192;
  estimation::StereoRig<double> rig_;
  const LandmarkField<MaxLandmarks>* field_;
  StereoSimParams opt_;
  Random rng_;
  Random outlier_rng_;  // separate stream: outliers do not change the clean tracks' noise
  std::array<std::uint64_t, static_cast<std::size_t>(MaxLandmarks)> id_{};
  std::array<bool, static_cast<std::size_t>(MaxLandmarks)> outlier_{};
  std::uint64_t next_id_ = 1;
  std::array<int, kIdRing> index_of_id_ = make_ring();
  static std::array<int, kIdRing> make_ring() {
    std::array<int, kIdRing> r{};
    r.fill(-1);
    return r;
  }
};

}  // namespace pvcoat::sim
