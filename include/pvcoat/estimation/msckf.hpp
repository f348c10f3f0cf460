// pvcoat/estimation/msckf.hpp — multi-state constraint Kalman filter for a
// stereo camera and an IMU (Mourikis & Roumeliotis, ICRA 2007), with fixed
// capacities and no allocation after construction.
//
// The class here owns the state and orchestrates; each idea has its header
// in msckf/ (OpenVINS' StateHelper / Propagator / UpdaterMSCKF / UpdaterSLAM /
// UpdaterZeroVelocity are the model of the division):
//   config.hpp             the configuration type (capacities, calibration policy)
//   layout.hpp             the error-state vector and its column offsets
//   calibration.hpp        the online calibration policy (extrinsics, time offset)
//   options.hpp            MsckfOptions (tuning) and MsckfFrameStats
//   covariance.hpp         deferred cross-covariance, clone augmentation,
//                          marginalisation, symmetrisation
//   clone_window.hpp       the clone slots, sliding or keyframe window
//   tracks.hpp             track ingestion and the choice of a frame's tracks
//   feature_update.hpp     one track's rows, gate and projected information
//   landmark_update.hpp    SLAM landmarks: rows, promotion, initialisation
//   compressed_update.hpp  the EKF update with the compressed information
//   storage.hpp            the large matrices as arrays seen through Eigen Maps
//   zero_velocity.hpp      the zero-velocity pseudo-measurement
// State and error convention: imu_state.hpp; propagation per IMU sample
// (500 Hz): closed-form mean, analytic sparse transition, Kalibr-style
// discretised noise (imu_propagation.hpp), only the 15 x 15 IMU block per
// sample (covariance.hpp).
// Per stereo frame (update()):
//   1. propagate to the frame time, clone the IMU pose (covariance.hpp);
//   2. store the undistorted observations in their tracks;
//   3. take tracks that were lost or that reach the oldest clone (which is
//      about to be marginalised), longest first, at most kFeaturesPerUpdate;
//   4. per track: triangulate, whitened FEJ rows, chi2 gate, projected
//      information (feature_update.hpp);
//   5. SLAM landmarks seen in this frame add their gated rows to the same
//      information (landmark_update.hpp);
//   6. one EKF update with the compressed measurement (compressed_update.hpp);
//   7. tracks that reached the oldest clone while still tracked become
//      landmarks while slots are free (landmark_update.hpp);
//   8. marginalise a clone once the window is full (clone_window.hpp).
// Capacities and the calibration policy: the configuration type (config.hpp).
// The figures behind the defaults are printed by `paper_experiments
// --experiment E5` and by the tests named in the msckf/ headers
// (examples/paper/README.md).
//
// Memory: every buffer has its capacity's size, fixed at compile time; none
// is allocated after construction. The kDim x kDim covariance and the update
// buffers are arrays seen through Eigen Maps (msckf/storage.hpp), so that no
// configuration needs EIGEN_STACK_ALLOCATION_LIMIT raised. E5's 40-landmark
// filter is then a few MB: keep it in static storage or allocate it once.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <type_traits>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include "pvcoat/core/finite.hpp"
#include "pvcoat/core/scalar.hpp"
#include "pvcoat/core/so3.hpp"
#include "pvcoat/core/status.hpp"
#include "pvcoat/core/types.hpp"
#include "pvcoat/estimation/camera_model.hpp"
#include "pvcoat/estimation/feature_track.hpp"
#include "pvcoat/estimation/imu_propagation.hpp"
#include "pvcoat/estimation/imu_state.hpp"
#include "pvcoat/estimation/msckf/calibration.hpp"
#include "pvcoat/estimation/msckf/clone_window.hpp"
#include "pvcoat/estimation/msckf/compressed_update.hpp"
#include "pvcoat/estimation/msckf/config.hpp"
#include "pvcoat/estimation/msckf/covariance.hpp"
#include "pvcoat/estimation/msckf/feature_update.hpp"
#include "pvcoat/estimation/msckf/landmark_update.hpp"
#include "pvcoat/estimation/msckf/layout.hpp"
#include "pvcoat/estimation/msckf/options.hpp"
#include "pvcoat/estimation/msckf/storage.hpp"
#include "pvcoat/estimation/msckf/tracks.hpp"
#include "pvcoat/estimation/msckf/zero_velocity.hpp"

namespace pvcoat::estimation {

/// The filter for one configuration (msckf/config.hpp), e.g.
///   Msckf<double>                                   DefaultMsckf<double>
///   Msckf<double, LandmarkMsckfConfig>              E5's 40-landmark filter
///   struct Mine : DefaultMsckfConfig { static constexpr int kClones = 8; };
template <typename Scalar, typename Config = DefaultMsckfConfig>
class Msckf {
  static_assert(is_msckf_config_v<Config>,
                "Msckf: Config is not an MSCKF configuration: it must provide static constexpr int "
                "kClones, kTracks, kFeaturesPerUpdate, kLandmarks and a type Calibration (derive it "
                "from DefaultMsckfConfig; estimation/msckf/config.hpp)");
  using Cfg = detail::MsckfConfigValues<Config>;
  using Calibration = typename Cfg::Calibration;
  static_assert(!is_msckf_config_v<Config> || is_msckf_calibration_v<Calibration>,
                "Msckf: Config::Calibration is not a calibration policy: it must provide static "
                "constexpr bool kExtrinsics and kTimeOffset (e.g. OnlineCalibration<true, false>; "
                "estimation/msckf/calibration.hpp)");
  static constexpr int MaxClones = Cfg::kClones;
  static constexpr int MaxTracks = Cfg::kTracks;
  static constexpr int MaxFeaturesPerUpdate = Cfg::kFeaturesPerUpdate;
  static constexpr int MaxLandmarks = Cfg::kLandmarks;
  static_assert(MaxClones >= 2 && MaxClones <= 30, "Msckf: Config::kClones in [2, 30]");
  static_assert(MaxLandmarks >= 0 && MaxLandmarks <= 40, "Msckf: Config::kLandmarks in [0, 40]");
  static_assert(MaxFeaturesPerUpdate >= 1, "Msckf: Config::kFeaturesPerUpdate >= 1");
  static_assert(MaxTracks >= 1, "Msckf: Config::kTracks >= 1");

 public:
  static constexpr bool kEstimateExtrinsics = detail::MsckfCalibrationFlags<Calibration>::kExtrinsics;
  static constexpr bool kEstimateTimeOffset = detail::MsckfCalibrationFlags<Calibration>::kTimeOffset;
  using Layout = MsckfLayout<kEstimateExtrinsics, kEstimateTimeOffset, MaxClones, MaxLandmarks>;
  static constexpr int kClones = MaxClones;
  static constexpr int kExtrinsicDim = Layout::kExtrinsicDim;  // 6 per camera
  static constexpr int kCalibDim = Layout::kCalibDim;
  static constexpr int kCalibCol = Layout::kCalibCol;            // first calibration column
  static constexpr int kExtrinsicCol = Layout::kExtrinsicCol;    // camera c at + 6 c
  static constexpr int kTimeOffsetCol = Layout::kTimeOffsetCol;
  static constexpr int kCloneCol = Layout::kCloneCol;            // first clone column
  static constexpr int kCloneCols = Layout::kCloneCols;
  static constexpr int kLandmarks = MaxLandmarks;
  static constexpr int kLandmarkCol = Layout::kLandmarkCol;      // landmark j at + 3 j
  static constexpr int kLandmarkCols = Layout::kLandmarkCols;
  /// Columns a camera update spans (the compressed measurement's support).
  static constexpr int kUpdCol = Layout::kUpdCol;
  static constexpr int kUpdCols = Layout::kUpdCols;
  static constexpr int kDim = Layout::kDim;
  /// Largest step (s) by which a clone is extrapolated from the latest IMU
  /// sample when the time offset is estimated.
  static constexpr double kMaxCloneExtrapolation_s = 0.05;
  static constexpr int kMaxViews = 2 * MaxClones;   // per feature
  static constexpr int kMaxRows = 2 * kMaxViews;    // per feature
  using State = ImuState<Scalar>;
  /// The covariance's matrix type. For large configurations Eigen refuses to
  /// construct it under its default EIGEN_STACK_ALLOCATION_LIMIT; read
  /// covariance() through its view, or copy it into a dynamic-size matrix.
  using Covariance = Eigen::Matrix<Scalar, kDim, kDim>;
  using CovarianceView = typename MatrixStorage<Scalar, kDim, kDim>::ConstView;
  using Matrix15 = Eigen::Matrix<Scalar, 15, 15>;
  using CalibCovariance = Eigen::Matrix<Scalar, kCalibDim, kCalibDim>;
  using Observation = FeatureObservation<Scalar>;
  using Options = MsckfOptions<Scalar>;
  using ScalarType = Scalar;
  using Vector3s = Vector3<Scalar>;
  using Clone = MsckfClone<Scalar>;
  /// A SLAM landmark (world frame) and its observations in the current frame.
  using Landmark = MsckfLandmark<Scalar>;

  Msckf() {
    P_.view().setZero();
    Phi_acc_.set_identity();
  }

  Status configure(const MsckfOptions<Scalar>& opt);
  const MsckfOptions<Scalar>& options() const { return opt_; }

  /// Starts from a given state and IMU covariance (15x15, symmetric PD).
  Status initialize(double t_s, const State& x, const Matrix15& P_imu);

  /// Starts from a given state with the options' initial standard deviations
  /// (tilt about world x, y; yaw about world z).
  Status initialize(double t_s, const State& x);

  bool initialized() const { return initialized_; }
  double time_s() const { return t_s_; }
  const State& imu_state() const { return x_; }
  /// Bias-corrected body rate of the latest IMU sample (the controller's omega_b).
  Vector3<Scalar> omega_b() const { return have_meas_ ? Vector3<Scalar>(omega_last_ - x_.bg_b) : Vector3<Scalar>::Zero(); }
  /// IMU block of the covariance (always current).
  Matrix15 imu_covariance() const { return P_.view().template topLeftCorner<15, 15>(); }
  /// Variances of the position error (m^2, world frame), from the IMU block
  /// without copying it (a 500 Hz health check needs only these three).
  Vector3s position_variance_m2() const { return P_.view().diagonal().template segment<3>(layout::kPos); }
  /// Full covariance (applies pending cross-covariance propagation first), a
  /// view of the filter's own storage: valid while the filter is, and changed
  /// by its next propagate() or update().
  CovarianceView covariance();
  int num_clones() const { return window_.count(); }
  const Clone& clone(int slot) const { return window_.clones_[ui(slot)]; }
  /// Current extrinsics and time offset (the options' values for the parts
  /// that are not estimated).
  const CameraImuCalibration<Scalar>& calibration() const { return cal_; }
  /// Covariance of the calibration block [extrinsics (12) | t_d (1)] as enabled
  /// (always current: calibration states have identity transitions).
  CalibCovariance calibration_covariance() const {
    if constexpr (kCalibDim > 0) {
      return P_.view().template block<kCalibDim, kCalibDim>(kCalibCol, kCalibCol);
    } else {
      return CalibCovariance();
    }
  }
  int num_tracks() const { return tracks_.size(); }
  int num_landmarks() const { return lm_.count(); }
  /// Landmark slot j (0 <= j < kLandmarks); its covariance block starts at
  /// column kLandmarkCol + 3 j of covariance().
  const Landmark& landmark(int j) const { return lm_.landmarks_[ui(j)]; }

  /// One IMU sample at t_s (strictly after the previous one). The interval
  /// since the previous sample is integrated with the mean of both samples.
  /// kOutOfRange (nothing changes) outside check_imu_step's ranges: a step
  /// of at most 1 s and not denormal, rates up to 1e3 rad/s, accelerations
  /// up to 1e4 m/s^2.
  Status propagate(double t_s, const Vector3<Scalar>& omega_m, const Vector3<Scalar>& accel_m);

  /// A zero-velocity pseudo-measurement v_w = 0 with std sigma_m_s.
  Status update_zero_velocity(Scalar sigma_m_s);

  /// One stereo frame at t_s (not before the latest IMU sample's time minus
  /// nothing: t_s >= time_s(); the gap is bridged with the latest sample, and
  /// kOutOfRange, nothing changed, if that step is outside propagate()'s ranges).
  /// A non-finite pixel or a camera index > 1 rejects the whole frame;
  /// pixels outside the image or duplicates are skipped and counted.
  /// kDegenerate is the one Status that does not mean "unchanged"
  /// (core/status.hpp): the frame was taken in (its clone added, its tracks
  /// ingested, the oldest clone possibly marginalised) but the EKF update was
  /// refused because it would have lost definiteness or left a non-finite
  /// state; the filter flies on propagation until the next frame.
  Status update(double t_s, const Observation* obs, int n_obs, MsckfFrameStats* stats_out = nullptr);

 private:
  static constexpr std::size_t ui(int i) { return static_cast<std::size_t>(i); }
  using Tracks = TrackSelection<Scalar, MaxClones, MaxTracks, MaxFeaturesPerUpdate>;
  using Track = typename Tracks::Track;
  static constexpr int clone_col(int slot) { return Layout::clone_col(slot); }
  static constexpr int ext_col(int cam) { return Layout::ext_col(cam); }
  static constexpr int lm_col(int j) { return Layout::lm_col(j); }

  void reset_calibration() {
    for (int c = 0; c < 2; ++c) {
      cal_.R_ci[c] = opt_.rig.R_ci[c];
      cal_.t_ci[c] = opt_.rig.t_ci[c];
    }
    cal_.time_offset_s = opt_.time_offset_s;
  }

  // --- propagation -------------------------------------------------------
  /// One step, committed only if the mean, Phi, Q and the IMU block are
  /// finite (the checked forms of imu_propagation.hpp): initialize() takes any
  /// finite state and PD covariance, so a step inside check_imu_step's ranges
  /// can still overflow (P_imu = 1e302 I and a = 1e4 m/s^2 for 1 s gave an
  /// inf P_vv behind kOk). Its Status otherwise, nothing changed.
  Status step(Scalar dt, const Vector3<Scalar>& w, const Vector3<Scalar>& a) {
    State next;
    const bool fej = opt_.first_estimate_jacobians;
    const Status s =
        propagate_imu_checked(x_, w, a, dt, opt_.imu, fej ? p_fej_ : x_.p_w, fej ? v_fej_ : x_.v_w, next, F_, Q_);
    if (s != Status::kOk) return s;
    // P_II <- Phi P_II Phi^T + Q with the sparse Phi; Phi_acc <- Phi Phi_acc
    // (same sparsity) carries the cross-covariance with the clones until flush().
    auto P = P_.view();
    auto P_ii = P.template topLeftCorner<15, 15>();
    const Status sp = propagate_imu_covariance_checked(F_, Q_, P_ii);
    if (sp != Status::kOk) return sp;
    Phi_acc_.compose_left(F_);
    phi_pending_ = true;
    x_ = next;
    p_fej_ = x_.p_w;
    v_fej_ = x_.v_w;
    return Status::kOk;
  }

  void flush() {
    if (!phi_pending_) return;
    auto P = P_.view();
    apply_deferred_cross_covariance(Phi_acc_, P);
    phi_pending_ = false;
  }

  // --- clones ----------------------------------------------------------------
  int oldest_slot() const { return window_.oldest_slot(); }

  void marginalize_slot(int s) {
    auto P = P_.view();
    marginalize_block<6>(P, clone_col(s));
    window_.clones_[ui(s)].seq = 0;
  }
  int choose_victim() const {
    return window_.choose_victim(opt_.keyframe_recent_clones, opt_.keyframe_min_translation_m,
                                 opt_.keyframe_min_rotation_rad);
  }

  /// Clone the IMU pose into a free slot (covariance.hpp). With the time
  /// offset estimated the clone, `back_s` before the latest sample
  /// (negative: after it), is extrapolated at constant rate and velocity.
  int augment(double t_s, Scalar back_s) {
    int slot = window_.free_slot();
    if (slot < 0) {
      slot = oldest_slot();
      marginalize_slot(slot);
    }
    Clone& c = window_.clones_[ui(slot)];
    c.t_s = t_s;
    c.seq = ++seq_;
    const int col = clone_col(slot);
    auto P = P_.view();
    if constexpr (kEstimateTimeOffset) {
      const Vector3<Scalar> w_w = x_.q_wb * omega_b();
      c.q_wb = so3::exp_quat(Vector3<Scalar>(-back_s * w_w)) * x_.q_wb;
      c.q_wb.normalize();
      c.p_w = x_.p_w - back_s * x_.v_w;
      // d(clone)/d(t_d) = (w_w, v_w). Fixed-size halves, not the comma
      // initialiser: its dynamic-size blocks make GCC 12 at -O3 see a packet
      // load past the 3-vector (-Warray-bounds) on a path that never runs.
      Eigen::Matrix<Scalar, 6, 1> j_td;
      j_td.template head<3>() = w_w;
      j_td.template tail<3>() = x_.v_w;
      augment_clone_covariance(P, Aug_, col, back_s, j_td, kTimeOffsetCol);
    } else {
      (void)back_s;
      c.q_wb = x_.q_wb;
      c.p_w = x_.p_w;
      augment_clone_covariance(P, col);
    }
    c.q_fej = c.q_wb;
    c.p_fej = c.p_w;
    return slot;
  }

  // --- one feature -----------------------------------------------------------
  /// The track's rows into the frame's information (feature_update.hpp);
  /// with promote, its normal equations are kept for a landmark if its point
  /// is near-linear (landmark_update.hpp).
  Status add_feature(const Track& t, MsckfFrameStats& stats, bool promote) {
    Vector3<Scalar> p_f;
    auto Lambda = upd_.Lambda();
    const Status s = feat_.add(t, window_, cal_, opt_, sigma_n_, P_.view(), Lambda, upd_.g_, stats, p_f);
    if (s != Status::kOk) return s;
    if constexpr (MaxLandmarks > 0) {
      const bool linear = promote && Landmarks::linear_enough(p_f, feat_.Minv_, window_, cal_, opt_);
      if (promote && !linear) ++stats.landmarks_too_nonlinear;
      if (linear) lm_.push_promotion(t.id, p_f, feat_);
    } else {
      (void)promote;
    }
    return Status::kOk;
  }

  // --- the EKF update --------------------------------------------------------
  Status ekf_update(MsckfFrameStats& stats) {
    const int rank = upd_.compress();
    stats.compressed_rows = rank;
    if (rank == 0) return Status::kOk;
    auto P = P_.view();
    P_backup_.view() = P;
    if (!upd_.apply(rank, P, dx_, opt_.joseph_form)) return Status::kDegenerate;
    return finish_update();
  }

  /// Symmetrises, checks the covariance and applies dx_; on failure restores P.
  Status finish_update() {
    auto P = P_.view();
    symmetrize_in_place(P);
    bool good = all_finite(P) && all_finite(dx_);
    for (int i = 0; good && i < kDim; ++i) {
      bool empty_slot = false;
      if (i >= kLandmarkCol) {
        if constexpr (MaxLandmarks > 0) empty_slot = !lm_.landmarks_[ui((i - kLandmarkCol) / 3)].active;
      } else if (i >= kCloneCol) {
        empty_slot = window_.clones_[ui((i - kCloneCol) / layout::kCloneDim)].seq == 0;
      }
      if (!empty_slot && !(P(i, i) > Scalar(0))) good = false;
    }
    // A finite dx_ can still leave the state non-finite: a zero-velocity
    // update at v_w = 1e300 m/s (initialize() takes any finite state) gave a
    // rotation correction of 5e299 rad, whose exp is NaN, behind kOk.
    if (good) good = apply_correction<false>();
    if (!good) {
      P = P_backup_.view();
      return Status::kDegenerate;
    }
    apply_correction<true>();
    return Status::kOk;
  }

  /// x <- x (+) dx_ for the IMU state, calibration, clones and landmarks
  /// (kApply), or only whether every corrected value is finite.
  template <bool kApply>
  bool apply_correction() {
    using namespace layout;
    bool finite = true;
    auto rot = [&](const Quaternion<Scalar>& q, int col) {
      Quaternion<Scalar> r = so3::exp_quat(Vector3<Scalar>(dx_.template segment<3>(col))) * q;
      r.normalize();
      finite = finite && all_finite(r);
      return r;
    };
    auto add = [&](const Vector3<Scalar>& v, int col) {
      const Vector3<Scalar> r = v + dx_.template segment<3>(col);
      finite = finite && all_finite(r);
      return r;
    };
    const Quaternion<Scalar> q = rot(x_.q_wb, kTheta);
    const Vector3<Scalar> p = add(x_.p_w, kPos), v = add(x_.v_w, kVel);
    const Vector3<Scalar> bg = add(x_.bg_b, kBg), ba = add(x_.ba_b, kBa);
    if constexpr (kApply) {
      x_.q_wb = q;
      x_.p_w = p;
      x_.v_w = v;
      x_.bg_b = bg;
      x_.ba_b = ba;
    }
    if constexpr (kEstimateExtrinsics) {
      for (int c = 0; c < 2; ++c) {
        const Quaternion<Scalar> q_ci = rot(Quaternion<Scalar>(cal_.R_ci[c]), ext_col(c));
        const Vector3<Scalar> t_ci = add(cal_.t_ci[c], ext_col(c) + 3);
        if constexpr (kApply) {
          cal_.R_ci[c] = q_ci.toRotationMatrix();
          cal_.t_ci[c] = t_ci;
        }
      }
    }
    if constexpr (kEstimateTimeOffset) {
      const Scalar t_d = cal_.time_offset_s + dx_(kTimeOffsetCol);
      finite = finite && is_finite(t_d);
      if constexpr (kApply) cal_.time_offset_s = t_d;
    }
    for (int s = 0; s < MaxClones; ++s) {
      Clone& c = window_.clones_[ui(s)];
      if (c.seq == 0) continue;
      const int col = clone_col(s);
      const Quaternion<Scalar> q_c = rot(c.q_wb, col);
      const Vector3<Scalar> p_c = add(c.p_w, col + 3);
      if constexpr (kApply) {
        c.q_wb = q_c;
        c.p_w = p_c;
      }
    }
    if constexpr (MaxLandmarks > 0) {
      for (int j = 0; j < MaxLandmarks; ++j) {
        auto& l = lm_.landmarks_[ui(j)];
        if (!l.active) continue;
        const Vector3<Scalar> p_l = add(l.p_w, lm_col(j));
        if constexpr (kApply) l.p_w = p_l;
      }
    }
    return finite;
  }

  using Features = FeatureUpdate<Scalar, Layout, kEstimateExtrinsics>;
  using Landmarks = LandmarkUpdate<Scalar, Layout, kEstimateExtrinsics>;

  MsckfOptions<Scalar> opt_{};
  Scalar sigma_n_[2] = {Scalar(1), Scalar(1)};
  State x_{};
  Vector3<Scalar> p_fej_ = Vector3<Scalar>::Zero(), v_fej_ = Vector3<Scalar>::Zero();
  Vector3<Scalar> omega_last_ = Vector3<Scalar>::Zero(), accel_last_ = Vector3<Scalar>::Zero();
  bool have_meas_ = false;
  bool initialized_ = false;
  bool phi_pending_ = false;
  double t_s_ = 0.0;
  double last_frame_t_s_ = -1e300;
  std::uint32_t seq_ = 0;

  MatrixStorage<Scalar, kDim, kDim> P_;
  MatrixStorage<Scalar, kDim, kDim> P_backup_;  // restored when an update fails its checks
  TransitionBlocks<Scalar> Phi_acc_{};  // product of the transitions since the last flush()
  TransitionBlocks<Scalar> F_{};
  ProcessNoise<Scalar> Q_{};
  CloneWindow<Scalar, MaxClones> window_{};
  CameraImuCalibration<Scalar> cal_{};
  Eigen::Matrix<Scalar, 6, kDim> Aug_;  // clone augmentation J P (time offset)
  TrackTable<Scalar, MaxClones, MaxTracks> tracks_;

  Tracks sel_{};

  Landmarks lm_{};
  Features feat_{};
  CompressedUpdate<Scalar, Layout> upd_{};
  Eigen::Matrix<Scalar, kDim, 1> dx_;
  ZeroVelocityUpdate<Scalar, kDim> zupt_{};
};

// Out of the class body: under an explicit instantiation declaration
// (PVCOAT_MSCKF_INSTANTIATE, below) a compiler does not instantiate these in
// the including translation unit, as it would for members defined in the
// class (implicitly inline). They reach every private helper, so the whole
// filter is compiled once, where it is explicitly instantiated.

template <typename Scalar, typename Config>
Status Msckf<Scalar, Config>::configure(const MsckfOptions<Scalar>& opt) {
  const Status s = opt.validate();
  if (s != Status::kOk) return s;
  const bool keyframes = opt.keyframe_min_translation_m > Scalar(0) || opt.keyframe_min_rotation_rad > Scalar(0);
  if (keyframes && opt.keyframe_recent_clones > MaxClones - 2) return Status::kInvalidParameter;
  opt_ = opt;
  for (int c = 0; c < 2; ++c) {
    sigma_n_[c] = opt.sigma_pixel_px / std::sqrt(opt.rig.cam[c].fx * opt.rig.cam[c].fy);
  }
  reset_calibration();
  return Status::kOk;
}

template <typename Scalar, typename Config>
Status Msckf<Scalar, Config>::initialize(double t_s, const State& x, const Matrix15& P_imu) {
  if (!std::isfinite(t_s) || !all_finite(x.q_wb) || !all_finite(x.p_w) || !all_finite(x.v_w) ||
      !all_finite(x.bg_b) || !all_finite(x.ba_b) || !all_finite(P_imu)) {
    return Status::kNonFinite;
  }
  if (std::abs(x.q_wb.norm() - Scalar(1)) > ScalarTraits<Scalar>::kUnitNormBand) return Status::kInvalidParameter;
  if (!((P_imu - P_imu.transpose()).cwiseAbs().maxCoeff() <=
        Scalar(1e-6) * (Scalar(1) + P_imu.cwiseAbs().maxCoeff()))) {
    return Status::kInvalidParameter;
  }
  // The symmetric part is kept: the check above admits rounding asymmetry,
  // which the filter's algebra (one triangle read by LLT, mirrored blocks)
  // would otherwise carry on.
  const Matrix15 P_sym = Scalar(0.5) * (P_imu + P_imu.transpose());
  Eigen::LLT<Matrix15> llt(P_sym);
  if (llt.info() != Eigen::Success) return Status::kInvalidParameter;
  x_ = x;
  x_.q_wb.normalize();
  p_fej_ = x_.p_w;
  v_fej_ = x_.v_w;
  auto P = P_.view();
  P.setZero();
  P.template topLeftCorner<15, 15>() = P_sym;
  reset_calibration();
  if constexpr (kEstimateExtrinsics) {
    for (int c = 0; c < 2; ++c) {
      P.diagonal().template segment<3>(kExtrinsicCol + 6 * c).setConstant(square(opt_.init_sigma_extrinsic_rot_rad));
      P.diagonal().template segment<3>(kExtrinsicCol + 6 * c + 3).setConstant(square(opt_.init_sigma_extrinsic_pos_m));
    }
  }
  if constexpr (kEstimateTimeOffset) P(kTimeOffsetCol, kTimeOffsetCol) = square(opt_.init_sigma_time_offset_s);
  Phi_acc_.set_identity();
  phi_pending_ = false;
  for (auto& c : window_.clones_) c.seq = 0;
  for (auto& l : lm_.landmarks_) l.active = false;
  tracks_.clear();
  t_s_ = t_s;
  last_frame_t_s_ = -1e300;
  have_meas_ = false;
  seq_ = 0;
  initialized_ = true;
  return Status::kOk;
}

template <typename Scalar, typename Config>
Status Msckf<Scalar, Config>::initialize(double t_s, const State& x) {
  Matrix15 P0 = Matrix15::Zero();
  using namespace layout;
  P0.diagonal().template segment<2>(kTheta).setConstant(square(opt_.init_sigma_tilt_rad));
  P0(kTheta + 2, kTheta + 2) = square(opt_.init_sigma_yaw_rad);
  P0.diagonal().template segment<3>(kPos).setConstant(square(opt_.init_sigma_pos_m));
  P0.diagonal().template segment<3>(kVel).setConstant(square(opt_.init_sigma_vel_m_s));
  P0.diagonal().template segment<3>(kBg).setConstant(square(opt_.init_sigma_bg_rad_s));
  P0.diagonal().template segment<3>(kBa).setConstant(square(opt_.init_sigma_ba_m_s2));
  return initialize(t_s, x, P0);
}

template <typename Scalar, typename Config>
auto Msckf<Scalar, Config>::covariance() -> CovarianceView {
  flush();
  return P_.cview();
}

template <typename Scalar, typename Config>
Status Msckf<Scalar, Config>::propagate(double t_s, const Vector3<Scalar>& omega_m, const Vector3<Scalar>& accel_m) {
  if (!initialized_) return Status::kNotInitialized;
  if (!std::isfinite(t_s) || !all_finite(omega_m) || !all_finite(accel_m)) {
    return Status::kNonFinite;
  }
  if (!(t_s > t_s_)) return Status::kOutOfOrder;
  const Scalar dt = static_cast<Scalar>(t_s - t_s_);
  if (!(dt > Scalar(0))) return Status::kOutOfOrder;
  const Vector3<Scalar> w = have_meas_ ? Vector3<Scalar>(Scalar(0.5) * (omega_last_ + omega_m)) : omega_m;
  const Vector3<Scalar> a = have_meas_ ? Vector3<Scalar>(Scalar(0.5) * (accel_last_ + accel_m)) : accel_m;
  // The physical ranges of imu_propagation.hpp: a denormal step makes the
  // discrete noise sigma^2 / dt infinite and a gap of 1e53 s its dt^6 terms,
  // either of which leaves the covariance NaN for ever. kOutOfRange (an IMU
  // silent for more than 1 s has failed: initialize() again); kNonFinite if
  // the step overflows all the same (step()).
  const Status range = step(dt, w, a);
  if (range != Status::kOk) return range;
  omega_last_ = omega_m;
  accel_last_ = accel_m;
  have_meas_ = true;
  t_s_ = t_s;
  return Status::kOk;
}

template <typename Scalar, typename Config>
Status Msckf<Scalar, Config>::update_zero_velocity(Scalar sigma_m_s) {
  if (!initialized_) return Status::kNotInitialized;
  if (!std::isfinite(sigma_m_s)) return Status::kNonFinite;
  if (!(sigma_m_s > Scalar(0))) return Status::kInvalidParameter;
  flush();
  auto P = P_.view();
  P_backup_.view() = P;
  if (!zupt_.apply(sigma_m_s, x_.v_w, P, dx_)) return Status::kDegenerate;
  return finish_update();
}

template <typename Scalar, typename Config>
Status Msckf<Scalar, Config>::update(double t_s, const Observation* obs, int n_obs, MsckfFrameStats* stats_out) {
  MsckfFrameStats stats;
  if (!initialized_ || !have_meas_) return Status::kNotInitialized;
  if (!std::isfinite(t_s)) return Status::kNonFinite;
  // IMU time of the exposure. With an estimated offset it moves with the
  // estimate, so the clone is extrapolated from the latest IMU sample
  // (either direction, augment()) instead of propagating the IMU state
  // past samples that have not arrived yet.
  const double t_clone = t_s + static_cast<double>(cal_.time_offset_s);
  Scalar back_s = Scalar(0);
  if (!(t_s > last_frame_t_s_)) return Status::kOutOfOrder;
  if (kEstimateTimeOffset) {
    if (!(std::abs(t_s_ - t_clone) <= kMaxCloneExtrapolation_s)) return Status::kOutOfOrder;
    back_s = static_cast<Scalar>(t_s_ - t_clone);
  } else if (t_clone < t_s_) {
    return Status::kOutOfOrder;
  }
  if (n_obs < 0 || (n_obs > 0 && obs == nullptr)) return Status::kInvalidParameter;
  for (int i = 0; i < n_obs; ++i) {
    if (!std::isfinite(obs[i].u) || !std::isfinite(obs[i].v)) return Status::kNonFinite;
    if (obs[i].cam > 1) return Status::kInvalidParameter;
  }
  if (!kEstimateTimeOffset && t_clone > t_s_) {
    // The gap is integrated with the latest sample, so propagate()'s ranges
    // hold for it too: a frame 1e300 s after the last sample left the
    // covariance NaN behind kOk. A gap below the smallest normal step is none.
    const Scalar gap = static_cast<Scalar>(t_clone - t_s_);
    if (gap >= ImuStepRange<Scalar>::kMinDt) {
      const Status range = step(gap, omega_last_, accel_last_);
      if (range != Status::kOk) return range == Status::kNonPositiveStep ? Status::kOutOfRange : range;
    }
    t_s_ = t_clone;
  }
  flush();
  last_frame_t_s_ = t_s;
  const int slot = augment(t_clone, back_s);
  Tracks::ingest(obs, n_obs, slot, window_, opt_.rig, lm_, tracks_, stats);
  // A full window forces the tracks seen at the oldest clone into this
  // update, also when a non-keyframe is the one dropped below: deferred to
  // the oldest clone's own marginalisation, its views would be used only
  // after more of them have left the window.
  const bool full = num_clones() == MaxClones;
  const int victim = full ? choose_victim() : -1;
  const int n_sel = sel_.select(tracks_, window_, seq_, full ? oldest_slot() : -1, stats);
  upd_.clear();
  lm_.n_promote_ = 0;
  int free_landmarks = 0;
  if constexpr (MaxLandmarks > 0) {
    free_landmarks = MaxLandmarks - num_landmarks();
    lm_.drop_landmark_.fill(false);
  }
  int n_used = 0;
  for (int k = 0; k < n_sel; ++k) {
    const int ti = sel_.selected_[ui(k)];
    // Still tracked at the oldest clone: a long track, worth keeping as a landmark.
    const bool promote = lm_.n_promote_ < free_landmarks && sel_.alive_[ui(k)];
    const Status s = add_feature(tracks_.track(ti), stats, promote);
    sel_.used_[ui(k)] = (s == Status::kOk);
    if (s == Status::kOk) ++n_used;
  }
  stats.features_used = n_used;
  int n_slam = 0;
  if constexpr (MaxLandmarks > 0) {
    auto Lambda = upd_.Lambda();
    n_slam = lm_.add_rows(slot, window_, cal_, opt_, sigma_n_, P_.view(), Lambda, upd_.g_, stats);
  }
  stats.slam_updates = n_slam;
  Status result = Status::kOk;
  dx_.setZero();
  if (n_used > 0 || n_slam > 0) result = ekf_update(stats);
  if (result != Status::kOk) dx_.setZero();  // P restored, nothing applied
  if constexpr (MaxLandmarks > 0) {
    for (int k = 0; k < lm_.n_promote_; ++k) {
      auto P = P_.view();
      if (!lm_.initialize(lm_.promotions_[ui(k)], P, dx_, stats)) continue;
      // Its later observations go to the landmark (TrackSelection::ingest).
      const int ti = tracks_.find(lm_.promotions_[ui(k)].id);
      if (ti >= 0) tracks_.erase(ti);
    }
    for (int j = 0; j < MaxLandmarks; ++j) {
      if (lm_.landmarks_[ui(j)].active && lm_.drop_landmark_[ui(j)]) {
        auto P = P_.view();
        lm_.marginalize(j, P);
        ++stats.landmarks_marginalized;
      }
    }
  }
  sel_.cleanup(tracks_, seq_, n_sel);
  if (victim >= 0) marginalize_slot(victim);
  if (stats_out) *stats_out = stats;
  return result;
}
// The configurations pvcoat ships (config.hpp). A program that defines
// PVCOAT_EXTERN_INSTANTIATIONS compiles each once (below).
/// The default stereo filter: 11 clones, 512 tracks, 40 features per update.
template <typename Scalar>
using DefaultMsckf = Msckf<Scalar>;
/// The default filter estimating both cameras' extrinsics and the time offset.
template <typename Scalar>
using CalibratingMsckf = Msckf<Scalar, CalibratingMsckfConfig>;
/// The default filter with 40 SLAM landmarks (E5's): about 3 MB in double.
using LandmarkMsckf = Msckf<double, LandmarkMsckfConfig>;
/// The landmark filter estimating the calibration too.
using CalibratingLandmarkMsckf = Msckf<double, CalibratingLandmarkMsckfConfig>;

}  // namespace pvcoat::estimation

// Explicit instantiation (as Eigen's EIGEN_EXTERN_INSTANTIATIONS once did).
// A filter configuration costs tens of seconds and over a gigabyte to
// compile, nearly all of it in the members below (every private helper is
// reached from them). PVCOAT_MSCKF_INSTANTIATE(extern, <Msckf's template
// arguments: Scalar[, Config]>) declares them for one configuration, and
// PVCOAT_MSCKF_INSTANTIATE(, <arguments>) defines them (the class is named by
// its template-id: an explicit instantiation may not name it through an
// alias). With PVCOAT_EXTERN_INSTANTIATIONS defined, every translation unit
// that includes this header sees the declarations for the shipped
// configurations and compiles none of it; one translation unit of the program
// must then hold the definitions, e.g.
//   #include <pvcoat/estimation/msckf.hpp>
//   PVCOAT_MSCKF_INSTANTIATE(, double)  // DefaultMsckf<double>
// for each configuration the program uses. The members defined in the class
// (accessors, constructor) stay inline and are compiled where they are used.
#define PVCOAT_MSCKF_INSTANTIATE(ext, ...)                                                        \
  ext template pvcoat::Status pvcoat::estimation::Msckf<__VA_ARGS__>::configure(                  \
      const pvcoat::estimation::Msckf<__VA_ARGS__>::Options&);                                    \
  ext template pvcoat::Status pvcoat::estimation::Msckf<__VA_ARGS__>::initialize(                 \
      double, const pvcoat::estimation::Msckf<__VA_ARGS__>::State&,                               \
      const pvcoat::estimation::Msckf<__VA_ARGS__>::Matrix15&);                                   \
  ext template pvcoat::Status pvcoat::estimation::Msckf<__VA_ARGS__>::initialize(                 \
      double, const pvcoat::estimation::Msckf<__VA_ARGS__>::State&);                              \
  ext template pvcoat::estimation::Msckf<__VA_ARGS__>::CovarianceView                             \
  pvcoat::estimation::Msckf<__VA_ARGS__>::covariance();                                           \
  ext template pvcoat::Status pvcoat::estimation::Msckf<__VA_ARGS__>::propagate(                  \
      double, const pvcoat::estimation::Msckf<__VA_ARGS__>::Vector3s&,                           \
      const pvcoat::estimation::Msckf<__VA_ARGS__>::Vector3s&);                                   \
  ext template pvcoat::Status pvcoat::estimation::Msckf<__VA_ARGS__>::update_zero_velocity(       \
      pvcoat::estimation::Msckf<__VA_ARGS__>::ScalarType);                                        \
  ext template pvcoat::Status pvcoat::estimation::Msckf<__VA_ARGS__>::update(                     \
      double, const pvcoat::estimation::Msckf<__VA_ARGS__>::Observation*, int,                   \
      pvcoat::estimation::MsckfFrameStats*);

#if defined(PVCOAT_EXTERN_INSTANTIATIONS)
PVCOAT_MSCKF_INSTANTIATE(extern, double)  // DefaultMsckf<double>
PVCOAT_MSCKF_INSTANTIATE(extern, float)   // DefaultMsckf<float>
PVCOAT_MSCKF_INSTANTIATE(extern, double, pvcoat::estimation::CalibratingMsckfConfig)
PVCOAT_MSCKF_INSTANTIATE(extern, double, pvcoat::estimation::LandmarkMsckfConfig)
PVCOAT_MSCKF_INSTANTIATE(extern, double, pvcoat::estimation::CalibratingLandmarkMsckfConfig)
#endif
