// pvcoat/estimation/msckf/options.hpp — the MSCKF's tuning (Options: the
// algorithm; the sensors' physical models are its ImuNoise and StereoRig) and
// the per-frame diagnostics it returns.
//
// Why the keyframe defaults (keyframe_min_translation_m / _rotation_rad, after
// S-MSCKF's camera-state pruning, Sun et al. RA-L 2018). Off by default
// (OpenVINS' sliding window of the latest frames). On, a full window drops the
// second-newest clone unless it moved or turned enough since the clone before
// it, so 11 clones span about ten keyframe spacings of flight instead of ten
// frames and tracks triangulate over a longer baseline; the dropped clones'
// views go unused (information lost, never overconfidence). It pays on long
// flights (E5's msckf_keyframes against msckf_sliding); on short ones the
// sliding window is as good or better (vio_replay on the 30 s vio_export
// flight, with and without --keyframe-m 0.095 --keyframe-rad 0.1). E5's
// thresholds are the rig's geometry, not values fitted to the experiment: a
// keyframe per stereo baseline of travel (95 mm), which gives each keyframe at
// least the stereo pair's parallax, or 0.1 rad of turn.
// keyframe_recent_clones = 1: keeping 3 recent clones at the full frame rate
// made no difference beyond E5's seed-to-seed spread.
#pragma once

#include <cmath>

#include "pvcoat/core/status.hpp"
#include "pvcoat/estimation/camera_model.hpp"
#include "pvcoat/estimation/imu_noise.hpp"
#include "pvcoat/estimation/triangulation.hpp"

namespace pvcoat::estimation {

template <typename Scalar>
struct MsckfOptions {
  ImuNoise<Scalar> imu;
  StereoRig<Scalar> rig;
  Scalar sigma_pixel_px = Scalar(1);         // px, isotropic, both cameras
  TriangulationOptions<Scalar> triangulation;
  bool first_estimate_jacobians = true;   // Li & Mourikis IJRR 2013
  /// With first_estimate_jacobians: false linearises the clones' camera rows
  /// at their current positions (rotations stay at first estimates). Set it
  /// false when estimating the extrinsic translation: the clones' first
  /// position estimates are propagated values, off by the start-up velocity
  /// error, and their wrong relative displacements, seen against the
  /// estimated stereo baseline t_c1 - t_c0, feed the filter false
  /// information on the weakly observable baseline / scale (an inconsistent
  /// position; Msckf.OnlineExtrinsicTranslationIsConsistent checks false). Keep
  /// it true otherwise: with the translation held, first estimates keep the
  /// yaw null space exactly and the rotation / time-offset estimates are
  /// better (tests/test_msckf_calibration.cpp).
  bool clone_position_fej = true;
  Scalar chi2_multiplier = Scalar(1);     // gate: chi2 <= mult * chi2_95(dof)
  /// Keyframe window, after the camera-state pruning of S-MSCKF (Sun et al.,
  /// "Robust Stereo Visual Inertial Odometry for Fast Autonomous Flight",
  /// RA-L 2018): when the window is full, the clone `keyframe_recent_clones`
  /// places from the newest is dropped if it moved less than the thresholds
  /// from the clone before it (a non-keyframe; a threshold of 0 is not a
  /// criterion), else the oldest is marginalised. The window then spans more
  /// motion, so tracks triangulate over a longer baseline, at the price of
  /// the dropped clones' views, which are never used (information lost,
  /// never overconfidence). Both 0 (the default): OpenVINS' sliding window,
  /// always the oldest. A translation of the order of the stereo baseline
  /// gives each keyframe at least the stereo pair's parallax (E5 flies 95 mm /
  /// 0.1 rad; its result: examples/paper/README.md).
  Scalar keyframe_min_translation_m = Scalar(0);
  Scalar keyframe_min_rotation_rad = Scalar(0);
  /// Newest clones always kept at the full frame rate: >= 1, and with
  /// keyframes on <= the window's capacity - 2 (Msckf::configure checks it).
  int keyframe_recent_clones = 1;
  /// SLAM landmarks (Msckf's MaxLandmarks > 0) are world xyz points, whose
  /// measurement model is near-linear only when the depth is well known. A
  /// track becomes a landmark only if Civera's linearity index of its
  /// triangulated point, L = 4 sigma_d / d (sigma_d along the ray from the
  /// newest camera, from the track's own rows; d the depth), is at most this
  /// (Civera, Davison & Montiel, "Inverse Depth Parametrization for Monocular
  /// SLAM", IEEE T-RO 2008: xyz is adequate below about 0.1). 0 disables
  /// the check; the track is then used as an MSCKF feature as usual.
  Scalar landmark_max_linearity_index = Scalar(0.1);
  /// true: Joseph form (I-KH) P (I-KH)^T + K R K^T (Bucy & Joseph 1968);
  /// false: P - W W^T with W = P H^T L^-T, S = L L^T (symmetric by
  /// construction, about half the cost). Both are followed by the PD check.
  bool joseph_form = false;
  /// Camera time + time_offset_s = IMU time: the initial estimate when the
  /// filter estimates it, a fixed known offset otherwise.
  Scalar time_offset_s = Scalar(0);
  // Initial standard deviations of the online calibration (used only by a
  // filter whose OnlineCalibration policy enables the block).
  // Translation: 0.1 mm, i.e. held at the given value (calibrate it offline,
  // e.g. with Kalibr). It can be estimated (a mm-level prior and
  // clone_position_fej = false), but its stereo baseline sets the scale,
  // which a slow flight observes weakly, so a free translation costs
  // position accuracy (the header comment, "Online calibration").
  Scalar init_sigma_extrinsic_rot_rad = Scalar(0.02);
  Scalar init_sigma_extrinsic_pos_m = Scalar(1e-4);
  Scalar init_sigma_time_offset_s = Scalar(0.01);
  // Initial standard deviations used by initialize(t, state).
  Scalar init_sigma_tilt_rad = Scalar(0.02);
  Scalar init_sigma_yaw_rad = Scalar(1e-3);
  Scalar init_sigma_pos_m = Scalar(1e-3);
  Scalar init_sigma_vel_m_s = Scalar(0.05);
  Scalar init_sigma_bg_rad_s = Scalar(5e-3);
  Scalar init_sigma_ba_m_s2 = Scalar(0.05);

  Status validate() const {
    Status s = imu.validate();
    if (s != Status::kOk) return s;
    s = rig.validate();
    if (s != Status::kOk) return s;
    if (!std::isfinite(time_offset_s)) return Status::kNonFinite;
    const Scalar v[11] = {sigma_pixel_px,         chi2_multiplier,    init_sigma_tilt_rad,
                          init_sigma_yaw_rad,  init_sigma_pos_m,   init_sigma_vel_m_s,
                          init_sigma_bg_rad_s, init_sigma_ba_m_s2, init_sigma_extrinsic_rot_rad,
                          init_sigma_extrinsic_pos_m, init_sigma_time_offset_s};
    for (Scalar x : v) {
      if (!std::isfinite(x)) return Status::kNonFinite;
      if (!(x > Scalar(0))) return Status::kInvalidParameter;
    }
    const Scalar kf[2] = {keyframe_min_translation_m, keyframe_min_rotation_rad};
    for (Scalar x : kf) {
      if (!std::isfinite(x)) return Status::kNonFinite;
      if (x < Scalar(0)) return Status::kInvalidParameter;
    }
    if (keyframe_recent_clones < 1) return Status::kInvalidParameter;
    if (!std::isfinite(landmark_max_linearity_index)) return Status::kNonFinite;
    if (landmark_max_linearity_index < Scalar(0)) return Status::kInvalidParameter;
    return Status::kOk;
  }
};

/// What happened in one update() call (diagnostics; the filter does no I/O).
struct MsckfFrameStats {
  // Every observation is stored or counted once here: rejected = outside +
  // duplicate + over_capacity.
  int observations_rejected = 0;       // not stored, for any of the reasons below
  int observations_outside = 0;        // outside the image or undistortion failed
  int observations_duplicate = 0;      // (id, camera) already in this frame: the first one is kept
  int observations_over_capacity = 0;  // a new id while all kTracks tracks are in use
  int candidates = 0;             // tracks ready for an update
  int candidates_over_budget = 0; // candidates beyond kFeaturesPerUpdate (the shortest): not used
  int tracks_single_view = 0;     // lost with one view, which constrains nothing: dropped
  int triangulation_failed = 0;
  int gated_out = 0;              // chi2 test failed
  int features_used = 0;
  int rows = 0;                   // projected rows before compression
  int compressed_rows = 0;        // rank of the stacked information
  int slam_updates = 0;           // landmarks whose rows entered the update
  int slam_gated_out = 0;         // landmarks that failed chi2 (then marginalised)
  int landmarks_initialized = 0;
  int landmarks_marginalized = 0; // lost, gated out or behind the camera
  int landmarks_too_nonlinear = 0; // promotions refused by landmark_max_linearity_index
};

}  // namespace pvcoat::estimation
