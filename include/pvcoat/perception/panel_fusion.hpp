// pvcoat/perception/panel_fusion.hpp — one panel estimate from successive
// detections (the detector runs at 2 Hz; the paper assumes the panel is
// stationary, so views can be averaged instead of tracked).
//
// Each view (PanelCorners in the world frame, from the pose at its time) gets
// the weight of its plane's information, w = n_inliers / rms^2: the variance
// of a least-squares plane offset from n points with residual sigma is
// sigma^2 / n (e.g. Shakarji 1998, the plane fit), and the corners, which
// come from the same inliers' outline, are weighted alike. The fused normal
// and a point of the plane are weighted means (the normal renormalised); the
// fused corners are weighted means projected onto the fused plane.
//
// Association: views are CCW from above, so a view's corners match the fused
// ones up to a cyclic shift (a rectangle's 180 deg symmetry is shift 2); the
// shift with the least squared distance is taken. Gating: a view whose
// matched corners move by more than gate_m or whose normal turns by more than
// gate_normal_rad is rejected as an outlier (a wrong detection, a reflection);
// after max_consecutive_rejections in a row the fused estimate is deemed the
// outlier and fusion restarts from the latest view.
//
// Convergence: the weighted spread of the accepted corners (West's weighted
// incremental variance: West, "Updating mean and variance estimates: an
// improved method", CACM 22(9), 1979) divided by the effective number of
// views (Kish: n_eff = (sum w)^2 / sum w^2) gives each fused corner's standard
// error; the estimate is converged when at least min_views were accepted and
// every corner's standard error is below converged_m, and the fused corners
// form a valid geometry::Panel (so converged() implies panel() == kOk).
//
// A view whose corners do not form a valid Panel (degenerate, non-convex,
// outside the +-1e6 m footprint range of geometry/convex_polygon.hpp) is
// refused with Panel::from_corners' Status and changes nothing: identical
// absurd views used to converge with zero spread while panel() failed.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "pvcoat/core/finite.hpp"
#include "pvcoat/core/scalar.hpp"
#include "pvcoat/core/status.hpp"
#include "pvcoat/core/types.hpp"
#include "pvcoat/geometry/panel.hpp"
#include "pvcoat/geometry/plane.hpp"
#include "pvcoat/perception/panel_corners.hpp"

namespace pvcoat::perception {

template <typename Scalar>
struct PanelFusionOptions {
  Scalar gate_m = Scalar(0.3);
  Scalar gate_normal_rad = Scalar(0.17);  // ~10 deg
  int min_views = 3;
  Scalar converged_m = Scalar(0.02);
  int max_consecutive_rejections = 3;
  /// Floor of a view's RMS in its weight (m): a fit on few points can report
  /// a near-zero residual that would give one view all the weight. In
  /// [1e-6, 1] m, so that n / rms^2 stays finite in float.
  Scalar min_rms_m = Scalar(0.002);
  /// Largest RMS a view may report (m): a plane that far from its points is
  /// no panel, and n / rms^2 of rms near the float limit was 0 (all weights
  /// 0, the fused plane 0 / 0).
  static constexpr Scalar kMaxRms = Scalar(1);

  Status validate() const {
    if (!is_finite(gate_m) || !is_finite(gate_normal_rad) || !is_finite(converged_m) ||
        !is_finite(min_rms_m)) {
      return Status::kNonFinite;
    }
    if (!(gate_m > Scalar(0)) || !(gate_normal_rad > Scalar(0)) || min_views < 1 ||
        !(converged_m > Scalar(0)) || max_consecutive_rejections < 1 || !(min_rms_m >= Scalar(1e-6)) ||
        !(min_rms_m <= kMaxRms)) {
      return Status::kInvalidParameter;
    }
    return Status::kOk;
  }
};

/// What happened to one view.
enum class FusionOutcome : std::uint8_t { kAccepted, kRejected, kRestarted };

template <typename Scalar>
class PanelFusion {
 public:
  PanelFusion() = default;
  /// Adopts options (validated) and clears the estimate.
  Status configure(const PanelFusionOptions<Scalar>& opt) {
    const Status s = opt.validate();
    if (s != Status::kOk) return s;
    opt_ = opt;
    reset();
    return Status::kOk;
  }
  void reset() {
    views_ = 0;
    rejected_in_row_ = 0;
    rejected_total_ = 0;
    fused_valid_ = false;
    w_sum_ = Scalar(0);
    w2_sum_ = Scalar(0);
  }

  /// Fuses one view with inlier_count inliers of residual rms_m. kNonFinite /
  /// kInvalidParameter (inlier_count < 3, rms < 0, centre_w farther from the
  /// corners' mean than their larger diagonal) / kOutOfRange (rms above
  /// kMaxRms) / the corners' Panel::from_corners status leave the estimate
  /// as it was.
  Status add(const PanelCorners<Scalar>& view, int inlier_count, Scalar rms_m,
             FusionOutcome* outcome = nullptr) {
    for (const auto& c : view.corners_w) {
      if (!all_finite(c)) return Status::kNonFinite;
    }
    if (!all_finite(view.plane.normal_w) || !all_finite(view.centre_w) || !is_finite(rms_m)) {
      return Status::kNonFinite;
    }
    if (inlier_count < 3 || rms_m < Scalar(0) || !(view.plane.normal_w.norm() > Scalar(0.5))) {
      return Status::kInvalidParameter;
    }
    if (!(rms_m <= PanelFusionOptions<Scalar>::kMaxRms)) return Status::kOutOfRange;
    {
      geometry::Panel<Scalar> as_panel;
      const Status ps = as_panel.from_corners(view.corners_w);
      if (ps != Status::kOk) return ps;
    }
    // The view's plane point must lie on its panel: a centre off its own
    // corners (by more than their larger diagonal) contradicts the view,
    // and a finite but huge one overflowed the fused plane's offset.
    {
      const Vector3<Scalar> corner_mean =
          Scalar(0.25) * (view.corners_w[0] + view.corners_w[1] + view.corners_w[2] + view.corners_w[3]);
      const Scalar d02 = (view.corners_w[2] - view.corners_w[0]).norm();
      const Scalar d13 = (view.corners_w[3] - view.corners_w[1]).norm();
      if (!((view.centre_w - corner_mean).norm() <= (d02 > d13 ? d02 : d13))) return Status::kInvalidParameter;
    }
    const Scalar rms = rms_m > opt_.min_rms_m ? rms_m : opt_.min_rms_m;
    const Scalar w = static_cast<Scalar>(inlier_count) / square(rms);
    const Vector3<Scalar> n_view = view.plane.normal_w.normalized();
    if (views_ == 0) {
      start(view, n_view, w);
      update_fused_valid();
      if (outcome != nullptr) *outcome = FusionOutcome::kAccepted;
      return Status::kOk;
    }
    // Association by cyclic shift.
    int shift = 0;
    Scalar best = Scalar(-1);
    for (int s = 0; s < 4; ++s) {
      Scalar d2 = Scalar(0);
      for (int k = 0; k < 4; ++k) d2 += (view.corners_w[u(k + s)] - mean_c_[u(k)]).squaredNorm();
      if (best < Scalar(0) || d2 < best) {
        best = d2;
        shift = s;
      }
    }
    Scalar worst = Scalar(0);
    for (int k = 0; k < 4; ++k) {
      const Scalar d = (view.corners_w[u(k + shift)] - mean_c_[u(k)]).norm();
      worst = d > worst ? d : worst;
    }
    const Scalar cos_angle = clamp(n_view.dot(mean_n_.normalized()), Scalar(-1), Scalar(1));
    if (worst > opt_.gate_m || std::acos(cos_angle) > opt_.gate_normal_rad) {
      ++rejected_total_;
      if (++rejected_in_row_ >= opt_.max_consecutive_rejections) {
        start(view, n_view, w);
        update_fused_valid();
        if (outcome != nullptr) *outcome = FusionOutcome::kRestarted;
      } else if (outcome != nullptr) {
        *outcome = FusionOutcome::kRejected;
      }
      return Status::kOk;
    }
    rejected_in_row_ = 0;
    // West (1979) weighted incremental mean and M2.
    const Scalar w_new = w_sum_ + w;
    const Scalar f = w / w_new;
    for (int k = 0; k < 4; ++k) {
      const Vector3<Scalar> x = view.corners_w[u(k + shift)];
      const Vector3<Scalar> d_old = x - mean_c_[u(k)];
      mean_c_[u(k)] += f * d_old;
      m2_c_[u(k)] += w * d_old.dot(x - mean_c_[u(k)]);
    }
    mean_n_ += f * (n_view - mean_n_);
    mean_p_ += f * (view.centre_w - mean_p_);
    w_sum_ = w_new;
    w2_sum_ += w * w;
    ++views_;
    update_fused_valid();
    if (outcome != nullptr) *outcome = FusionOutcome::kAccepted;
    return Status::kOk;
  }

  bool has_estimate() const { return views_ > 0; }
  int accepted_views() const { return views_; }
  int rejected_views() const { return rejected_total_; }
  /// Standard error (m) of fused corner k; +inf-like large value for one view.
  Scalar corner_standard_error_m(int k) const {
    if (views_ < 2 || !(w_sum_ > Scalar(0))) return Scalar(1e6);
    const Scalar var = m2_c_[u(k)] / w_sum_;
    const Scalar n_eff = square(w_sum_) / w2_sum_;
    return std::sqrt((var > Scalar(0) ? var : Scalar(0)) / n_eff);
  }
  bool converged() const {
    if (views_ < opt_.min_views || views_ < 2 || !fused_valid_) return false;
    for (int k = 0; k < 4; ++k) {
      if (!(corner_standard_error_m(k) <= opt_.converged_m)) return false;
    }
    return true;
  }
  /// The fused plane (unit normal up through the weighted mean centre).
  geometry::Plane<Scalar> plane() const {
    geometry::Plane<Scalar> p;
    p.normal_w = mean_n_.normalized();
    p.offset_m = p.normal_w.dot(mean_p_);
    return p;
  }
  /// Fused corners on the fused plane, in the first view's order (CCW from above).
  std::array<Vector3<Scalar>, 4> corners_w() const {
    const geometry::Plane<Scalar> p = plane();
    std::array<Vector3<Scalar>, 4> c;
    for (int k = 0; k < 4; ++k) {
      c[u(k)] = mean_c_[u(k)] - p.normal_w * p.signed_distance_m(mean_c_[u(k)]);
    }
    return c;
  }
  /// The fused estimate as a Panel. kNotInitialized before the first view,
  /// else Panel::from_corners' status (the panel is unchanged on failure).
  Status panel(geometry::Panel<Scalar>& out) const {
    if (views_ == 0) return Status::kNotInitialized;
    return out.from_corners(corners_w());
  }

 private:
  static constexpr std::size_t u(int k) { return static_cast<std::size_t>(k % 4); }

  /// Whether the fused corners form a valid Panel (cached for converged()).
  void update_fused_valid() {
    geometry::Panel<Scalar> p;
    fused_valid_ = p.from_corners(corners_w()) == Status::kOk;
  }

  void start(const PanelCorners<Scalar>& view, const Vector3<Scalar>& n_view, Scalar w) {
    for (int k = 0; k < 4; ++k) {
      mean_c_[u(k)] = view.corners_w[u(k)];
      m2_c_[u(k)] = Scalar(0);
    }
    mean_n_ = n_view;
    mean_p_ = view.centre_w;
    w_sum_ = w;
    w2_sum_ = w * w;
    views_ = 1;
    rejected_in_row_ = 0;
  }

  PanelFusionOptions<Scalar> opt_{};
  std::array<Vector3<Scalar>, 4> mean_c_{};
  std::array<Scalar, 4> m2_c_{};
  Vector3<Scalar> mean_n_ = Vector3<Scalar>::UnitZ();
  Vector3<Scalar> mean_p_ = Vector3<Scalar>::Zero();
  Scalar w_sum_ = Scalar(0), w2_sum_ = Scalar(0);
  int views_ = 0;
  int rejected_in_row_ = 0;
  int rejected_total_ = 0;
  bool fused_valid_ = false;
};

}  // namespace pvcoat::perception
