// pvcoat/estimation/msckf/tracks.hpp — the MSCKF's track ingestion and the
// choice of the tracks a frame's update uses.
//
// Observations are stored undistorted per track and clone slot, tagged with
// the clone's sequence number, so a view at a marginalised or dropped clone
// goes stale without being erased (clone_window.hpp). A frame's update takes
// the tracks that were lost and those seen at the oldest clone when the
// window is full (that clone is about to leave it), longest first, at most
// kFeaturesPerUpdate (which bounds the worst-case frame time; OpenVINS'
// UpdaterMSCKF takes lost features the same way).
#pragma once

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>

#include "pvcoat/core/status.hpp"
#include "pvcoat/estimation/camera_model.hpp"
#include "pvcoat/estimation/feature_track.hpp"
#include "pvcoat/estimation/msckf/clone_window.hpp"
#include "pvcoat/estimation/msckf/options.hpp"

namespace pvcoat::estimation {

template <typename Scalar, int MaxClones, int MaxTracks, int MaxFeaturesPerUpdate>
struct TrackSelection {
  using Table = TrackTable<Scalar, MaxClones, MaxTracks>;
  using Track = typename Table::Track;
  struct Cand {
    int views;
    int track;
    bool alive;
  };
  static constexpr std::size_t ui(int i) { return static_cast<std::size_t>(i); }

  /// Stores the frame's undistorted observations (clone `slot`) in their
  /// tracks, or in their landmark's current view; rejects (and counts) those
  /// outside the image, failing undistortion, duplicates and those for which
  /// the table has no room.
  template <typename LandmarksT>
  static void ingest(const FeatureObservation<Scalar>* obs, int n_obs, int slot, const CloneWindow<Scalar, MaxClones>& window_,
                     const StereoRig<Scalar>& rig, LandmarksT& lm_, Table& tracks_, MsckfFrameStats& stats) {
    const std::uint32_t seq = window_.clones_[ui(slot)].seq;
    for (int i = 0; i < n_obs; ++i) {
      const FeatureObservation<Scalar>& o = obs[i];
      const PinholeRadtan<Scalar>& cam = rig.cam[o.cam];
      const Vector2<Scalar> uv(o.u, o.v);
      Vector2<Scalar> xn;
      if (!cam.in_image(uv) || cam.undistort(uv, xn) != Status::kOk) {
        ++stats.observations_rejected;
        ++stats.observations_outside;
        continue;
      }
      // A landmark is marginalised in the first frame that does not see it
      // (LandmarkUpdate::add_rows), so an id found here was seen in the
      // previous frame: a returning id never reaches a landmark.
      if constexpr (LandmarksT::MaxLandmarks > 0) {
        const int j = lm_.find(o.id);
        if (j >= 0) {
          auto& l = lm_.landmarks_[ui(j)];
          if (l.seen_seq[o.cam] == seq) {
            ++stats.observations_rejected;
            ++stats.observations_duplicate;
          } else {
            l.xn[o.cam] = xn;
            l.seen_seq[o.cam] = seq;
          }
          continue;
        }
      }
      // cleanup() erases a track in the first frame without it, so an id
      // found here was seen in the previous frame: an id that returns after
      // a gap starts a new track (the gap is not bridged).
      int ti = tracks_.find(o.id);
      if (ti < 0) ti = tracks_.insert(o.id);
      if (ti < 0) {
        ++stats.observations_rejected;
        ++stats.observations_over_capacity;
        continue;
      }
      auto& t = tracks_.track(ti);
      auto& slot_obs = t.obs[ui(slot)][o.cam];
      if (slot_obs.seq == seq) {
        ++stats.observations_rejected;
        ++stats.observations_duplicate;
        continue;
      }
      slot_obs.xn = xn;
      slot_obs.seq = seq;
      t.last_seen_seq = seq;
    }
  }

  static int count_views(const Track& t, const CloneWindow<Scalar, MaxClones>& window_) {
    int n = 0;
    for (int s = 0; s < MaxClones; ++s) {
      const std::uint32_t q = window_.clones_[ui(s)].seq;
      if (q == 0) continue;
      n += (t.obs[ui(s)][0].seq == q) ? 1 : 0;
      n += (t.obs[ui(s)][1].seq == q) ? 1 : 0;
    }
    return n;
  }

  /// Tracks for this frame's update: those that ended, and those seen at
  /// clone slot `old` (-1: none).
  int select(const Table& tracks_, const CloneWindow<Scalar, MaxClones>& window_, std::uint32_t seq_, int old,
             MsckfFrameStats& stats) {
    const std::uint32_t old_seq = old >= 0 ? window_.clones_[ui(old)].seq : 0;
    int n = 0;
    for (int k = 0; k < tracks_.size(); ++k) {
      const int ti = tracks_.active(k);
      const auto& t = tracks_.track(ti);
      const bool lost = t.last_seen_seq != seq_;
      const bool at_oldest = old >= 0 &&
                             (t.obs[ui(old)][0].seq == old_seq || t.obs[ui(old)][1].seq == old_seq);
      if (!lost && !at_oldest) continue;
      const int nv = count_views(t, window_);
      if (nv < 2) {  // a single observation constrains nothing
        if (lost) ++stats.tracks_single_view;
        continue;
      }
      cand_[ui(n)] = {nv, ti, !lost};
      ++n;
    }
    stats.candidates = n;
    std::sort(cand_.begin(), cand_.begin() + n,
              [](const Cand& a, const Cand& b) { return a.views > b.views; });
    const int n_sel = std::min(n, MaxFeaturesPerUpdate);
    stats.candidates_over_budget = n - n_sel;
    for (int k = 0; k < n_sel; ++k) {
      selected_[ui(k)] = cand_[ui(k)].track;
      alive_[ui(k)] = cand_[ui(k)].alive;
    }
    return n_sel;
  }

  /// Clears the used tracks' observations and drops the lost tracks.
  void cleanup(Table& tracks_, std::uint32_t seq_, int n_sel) const {
    for (int k = 0; k < n_sel; ++k) {
      if (used_[ui(k)]) tracks_.track(selected_[ui(k)]).clear_observations();
    }
    for (int k = tracks_.size() - 1; k >= 0; --k) {
      const int ti = tracks_.active(k);
      if (tracks_.track(ti).last_seen_seq != seq_) tracks_.erase(ti);
    }
  }

  std::array<Cand, static_cast<std::size_t>(MaxTracks)> cand_{};
  std::array<int, static_cast<std::size_t>(MaxFeaturesPerUpdate)> selected_{};  // track indices
  std::array<bool, static_cast<std::size_t>(MaxFeaturesPerUpdate)> used_{};     // rows went into the update
  std::array<bool, static_cast<std::size_t>(MaxFeaturesPerUpdate)> alive_{};    // still tracked
};

}  // namespace pvcoat::estimation
