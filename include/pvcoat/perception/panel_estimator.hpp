// pvcoat/perception/panel_estimator.hpp — the detection pipeline of paper
// Sec. III (Detection) for one detector output: the depth pixels in the
// detector's box -> RANSAC plane (ransac_plane.hpp) -> corners of the inliers'
// minimum-area rectangle checked against the panel size (panel_corners.hpp)
// -> multi-view fusion in the world frame (panel_fusion.hpp).
//
// The estimator owns the point buffer (MaxPoints), so it is a large value
// type: keep it in static storage or allocate it once at start-up. update()
// runs at the detector's rate (2 Hz in the paper) and does not allocate.
#pragma once

#include <cstdint>

#include "pvcoat/core/status.hpp"
#include "pvcoat/geometry/panel.hpp"
#include "pvcoat/perception/panel_corners.hpp"
#include "pvcoat/perception/panel_fusion.hpp"
#include "pvcoat/perception/ransac_plane.hpp"

namespace pvcoat::perception {

template <typename Scalar>
struct PanelEstimatorConfig {
  RansacOptions<Scalar> ransac{};
  PanelCornerOptions<Scalar> corners{};
  PanelFusionOptions<Scalar> fusion{};

  Status validate() const {
    Status s = ransac.validate();
    if (s != Status::kOk) return s;
    s = corners.validate();
    if (s != Status::kOk) return s;
    return fusion.validate();
  }
};

/// What one detection gave.
template <typename Scalar>
struct DetectionReport {
  Status status = Status::kNotInitialized;  // the first failing stage's status, kOk if fused
  PlaneEstimate<Scalar> plane{};
  PanelCorners<Scalar> corners{};
  FusionOutcome outcome = FusionOutcome::kRejected;
};

template <typename Scalar, int MaxPoints = 4096, typename Sampler = XorshiftSampler>
class PanelEstimator {
 public:
  explicit PanelEstimator(std::uint64_t seed = 1) : fitter_(seed) { (void)fusion_.configure({}); }

  Status configure(const PanelEstimatorConfig<Scalar>& cfg) {
    const Status s = cfg.validate();
    if (s != Status::kOk) return s;
    cfg_ = cfg;
    (void)fusion_.configure(cfg.fusion);
    return Status::kOk;
  }
  void reset() { fusion_.reset(); }

  /// One detection on an organised cloud (camera frame) with the camera pose.
  /// Returns the first failing stage's status; the fused estimate changes only
  /// when the detection reaches fusion (report.outcome says how).
  Status update(const Vector3<Scalar>* organised, int width, int height, const PixelBox& box,
                const CameraPose<Scalar>& T_wc, DetectionReport<Scalar>& report) {
    const Status s = fitter_.set_points_in_box(organised, width, height, box, T_wc);
    return s != Status::kOk ? (report.status = s) : run(report);
  }
  /// The same with the detector's mask as an index list into pts[0..n-1].
  Status update(const Vector3<Scalar>* pts, int n, const int* indices, int n_idx,
                const CameraPose<Scalar>& T_wc, DetectionReport<Scalar>& report) {
    const Status s = fitter_.set_points(pts, n, indices, n_idx, T_wc);
    return s != Status::kOk ? (report.status = s) : run(report);
  }

  const PanelFusion<Scalar>& fusion() const { return fusion_; }
  bool converged() const { return fusion_.converged(); }
  Status panel(geometry::Panel<Scalar>& out) const { return fusion_.panel(out); }
  const RansacPlaneFitter<Scalar, MaxPoints, Sampler>& fitter() const { return fitter_; }

 private:
  Status run(DetectionReport<Scalar>& report) {
    Status s = fitter_.fit(cfg_.ransac, report.plane);
    if (s == Status::kOk) {
      s = extract_panel_corners(report.plane.plane, fitter_.points_w(), report.plane.inlier_count,
                                cfg_.corners, report.corners);
    }
    if (s == Status::kOk) {
      s = fusion_.add(report.corners, report.plane.inlier_count, report.plane.rms_m, &report.outcome);
    }
    report.status = s;
    return s;
  }

  PanelEstimatorConfig<Scalar> cfg_{};
  RansacPlaneFitter<Scalar, MaxPoints, Sampler> fitter_;
  PanelFusion<Scalar> fusion_{};
};

}  // namespace pvcoat::perception
