// pvcoat/sim/stereo_feature_simulator.hpp — what a stereo feature tracker
// would output: IDs that persist while a landmark stays visible (and are
// renewed after it leaves the view or the tracker randomly loses it),
// distorted pixels with Gaussian noise, gross-outlier tracks (a mismatched
// track jumps by tens of pixels), and camera dropouts (empty frames, all
// tracks lost). The true camera model is the estimation::StereoRig given at
// construction; the filter under test should be given its own calibration.
//
// Two stream kinds (StereoSimParams::selection, ::ids):
// - kKeepTracks + kPerAppearance, the default: a KLT-style tracker. Live
//   tracks continue first; free capacity starts new ones from a random place
//   in the map; an id is never reused, so a landmark that comes back into
//   view gets a new id. A track whose pixel the noise pushes out of both
//   images for a frame keeps its id (the tracker finds the point again).
// - kFirstVisible + kPerLandmark: what OpenVINS' simulator writes
//   (ov_msckf/src/sim/Simulator.cpp, project_pointcloud): each camera reports
//   the first max_features points of the map, in map order, that it sees, and
//   a point's id is its place in the map, so an id returns after every gap
//   and cam0 and cam1 may report different sets.
// Either selection goes with either id rule, so the two id rules can be
// compared on the same stream.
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

/// Which visible landmarks a frame reports (header comment).
enum class FeatureSelection : std::uint8_t {
  kKeepTracks,    // live tracks first, then new ones from a random start; max_features landmarks
  kFirstVisible,  // per camera, the first max_features visible points in map order
};

/// How a landmark's observations are labelled (header comment).
enum class FeatureIds : std::uint8_t {
  kPerAppearance,  // a new id per track (kFirstVisible: per run of frames that report the point)
  kPerLandmark,    // id = map index + 1 in every frame: ids return after gaps
};

struct StereoSimParams {
  FeatureSelection selection = FeatureSelection::kKeepTracks;
  FeatureIds ids = FeatureIds::kPerAppearance;
  int max_features = 250;              // kKeepTracks: landmarks at once; kFirstVisible: points per camera
  double sigma_pixel_px = 1.0;            // px
  double outlier_track_fraction = 0.0; // fraction of new tracks that are gross mismatches
  double outlier_jump_px = 25.0;       // typical size of a mismatch error
  double track_loss_prob = 0.01;       // per frame per track (kFirstVisible: per reported point)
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
    if (opt_.selection == FeatureSelection::kFirstVisible) {
      render_first_visible(dropped, R_wb, p_wb, out);
      return;
    }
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
        if (pass == 1) start_appearance(i);
        ++tracked;
        for (int c = 0; c < 2; ++c) {
          if (vis[c]) emit(i, c, uv[c], out);
        }
      }
    }
  }

  /// True position (world) of the landmark behind a live track ID, for
  /// scoring estimated landmarks; false if the track is not live.
  bool landmark_position(std::uint64_t id, Eigen::Vector3d& p_w) const {
    int i = -1;
    if (opt_.ids == FeatureIds::kPerLandmark) {
      if (id >= 1 && id <= static_cast<std::uint64_t>(field_->size())) i = static_cast<int>(id - 1);
    } else {
      i = index_of_id_[static_cast<std::size_t>(id % kIdRing)];
    }
    if (i < 0 || id_[static_cast<std::size_t>(i)] != id) return false;
    p_w = field_->point(i);
    return true;
  }

 private:
  /// kFirstVisible: every camera takes the first max_features points of the
  /// map it sees; a point either camera reports is one landmark observation.
  void render_first_visible(bool dropped, const Eigen::Matrix3d& R_wb, const Eigen::Vector3d& p_wb, Frame& out) {
    int taken[2] = {0, 0};
    const int n_lm = field_->size();
    for (int i = 0; i < n_lm; ++i) {
      const std::size_t ui = static_cast<std::size_t>(i);
      Eigen::Vector2d uv[2];
      bool report[2] = {false, false};
      if (!dropped && (taken[0] < opt_.max_features || taken[1] < opt_.max_features)) {
        const Eigen::Vector3d p_i = R_wb.transpose() * (field_->point(i) - p_wb);
        for (int c = 0; c < 2; ++c) {
          if (taken[c] >= opt_.max_features) continue;
          const Eigen::Vector3d p_c = rig_.R_ci[c] * p_i + rig_.t_ci[c];
          report[c] = p_c.z() > opt_.min_depth_m && p_c.z() < opt_.max_depth_m &&
                      rig_.cam[c].project(p_c, uv[c]) == Status::kOk && rig_.cam[c].in_image(uv[c]);
          taken[c] += report[c] ? 1 : 0;
        }
      }
      if (!(report[0] || report[1]) || rng_.uniform() < opt_.track_loss_prob) {
        id_[ui] = 0;
        continue;
      }
      if (id_[ui] == 0) start_appearance(i);
      bool emitted = false;
      for (int c = 0; c < 2; ++c) {
        if (report[c]) emitted = emit(i, c, uv[c], out) || emitted;
      }
      // Noise pushed it out of both images: this appearance ends here.
      if (!emitted) id_[ui] = 0;
    }
  }

  /// Landmark i is reported after a frame without it: its id for this
  /// appearance (FeatureIds) and whether the tracker mismatched it.
  void start_appearance(int i) {
    const std::size_t ui = static_cast<std::size_t>(i);
    if (opt_.ids == FeatureIds::kPerLandmark) {
      id_[ui] = static_cast<std::uint64_t>(i) + 1;
    } else {
      index_of_id_[static_cast<std::size_t>(next_id_ % kIdRing)] = i;
      id_[ui] = next_id_++;
    }
    outlier_[ui] = outlier_rng_.uniform() < opt_.outlier_track_fraction;
  }

  /// Landmark i's noisy (and, for a mismatched track, displaced) pixel in
  /// camera c, unless it falls outside the image or the frame is full
  /// (false: nothing written).
  bool emit(int i, int c, const Eigen::Vector2d& uv, Frame& out) {
    const std::size_t ui = static_cast<std::size_t>(i);
    if (out.n >= MaxObs) return false;
    Eigen::Vector2d px = uv + opt_.sigma_pixel_px * rng_.normal_vector<2>();
    if (outlier_[ui]) px += opt_.outlier_jump_px * outlier_rng_.uniform_vector<2>(-1, 1);
    if (!rig_.cam[c].in_image(px)) return false;
    Observation& o = out.obs[static_cast<std::size_t>(out.n++)];
    o.id = id_[ui];
    o.cam = static_cast<std::uint8_t>(c);
    o.u = px.x();
    o.v = px.y();
    return true;
  }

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
