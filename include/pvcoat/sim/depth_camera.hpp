// pvcoat/sim/depth_camera.hpp — what a depth camera and a panel detector
// give: an organised point cloud (camera frame) of a panel above the ground,
// with range-dependent depth noise, gross outliers (reflections on the glass)
// and missing returns, plus the detector's bounding box around the panel.
//
// Camera frame c (optical): x right, y down, z forward; the pose R_wc, p_wc
// maps camera points into the world (z up). Pinhole rays through pixel
// centres hit the nearest of the true panel (a geometry::Panel: inside its
// corners) and the ground plane z = ground_z_m.
//
// Depth noise of a stereo camera grows with the square of the range:
//   sigma_z = z^2 sigma_d / (f b)
// (disparity noise sigma_d, focal length f, baseline b; e.g. Keselman et al.,
// "Intel RealSense stereoscopic depth cameras", CVPR-W 2017, eq. (1)). Here
// sigma_z = sigma_depth_at_1m_m * z^2 with a floor, applied along the ray.
// Outliers take a uniform random depth between 30 % and 120 % of the true one
// (specular reflections that match a wrong disparity); dropouts, and points
// nearer than min_range_m or beyond max_range_m, are NaN.
// The simulator never sees the estimator's parameters: it renders the true
// panel only.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <limits>

#include "pvcoat/core/finite.hpp"
#include "pvcoat/core/scalar.hpp"
#include "pvcoat/core/status.hpp"
#include "pvcoat/core/types.hpp"
#include "pvcoat/geometry/panel.hpp"
#include "pvcoat/sim/random.hpp"
#include "pvcoat/sim/scene_ray.hpp"

namespace pvcoat::sim {

struct DepthCameraParams {
  double hfov_rad = 87.0 * kPi<double> / 180.0;  // RealSense D455 depth field of view
  double sigma_depth_at_1m_m = 0.005;
  double sigma_depth_floor_m = 0.001;
  double outlier_fraction = 0.02;
  double dropout_fraction = 0.02;
  double max_range_m = 6.0;
  /// Nearest depth (along the optical axis) a stereo camera matches: the
  /// disparity search range ends there. Intel's D400-series datasheet gives
  /// the D455 a Min-Z of about 52 cm at full resolution.
  double min_range_m = 0.52;
  double ground_z_m = 0.0;
  /// Detector: box margin around the panel's projected corners (px) and a
  /// uniform jitter of each box side (px).
  int box_margin_px = 2;
  int box_jitter_px = 1;
};

/// Pixel box [u_min, u_max) x [v_min, v_max) (layout of perception::PixelBox).
struct DetectorBox {
  int u_min = 0, v_min = 0, u_max = 0, v_max = 0;
};

template <typename Scalar, int Width = 96, int Height = 64>
class DepthCamera {
  static_assert(Width > 0 && Height > 0, "image size must be positive");
  static constexpr std::size_t kN = static_cast<std::size_t>(Width) * static_cast<std::size_t>(Height);

 public:
  static constexpr int kWidth = Width, kHeight = Height;
  using Cloud = std::array<Vector3<Scalar>, kN>;

  explicit DepthCamera(const DepthCameraParams& opt = {}, std::uint64_t seed = 7)
      : opt_(opt), rng_(seed) {
    fx_ = 0.5 * static_cast<double>(Width) / std::tan(0.5 * opt_.hfov_rad);
    cx_ = 0.5 * static_cast<double>(Width);
    cy_ = 0.5 * static_cast<double>(Height);
  }

  /// Renders one frame of `panel` from the pose into `cloud` (camera frame,
  /// row-major, NaN for no return) and the detector box into `box`.
  /// kNotInitialized for an invalid panel, kNonFinite for a bad pose,
  /// kOutOfRange when a panel corner is behind the camera or outside the image
  /// (the detector would not report a whole panel). The cloud is written in
  /// any case except kNonFinite / kNotInitialized.
  Status render(const geometry::Panel<Scalar>& panel, const Matrix3<Scalar>& R_wc,
                const Vector3<Scalar>& p_wc, Cloud& cloud, DetectorBox& box) {
    if (!panel.valid()) return Status::kNotInitialized;
    if (!all_finite(R_wc) || !all_finite(p_wc)) return Status::kNonFinite;
    const Eigen::Matrix3d R = R_wc.template cast<double>();
    const Eigen::Vector3d o = p_wc.template cast<double>();
    const double nan = std::numeric_limits<double>::quiet_NaN();
    for (int v = 0; v < Height; ++v) {
      for (int u = 0; u < Width; ++u) {
        const Eigen::Vector3d ray_c((static_cast<double>(u) + 0.5 - cx_) / fx_,
                                    (static_cast<double>(v) + 0.5 - cy_) / fx_, 1.0);
        const Eigen::Vector3d ray_w = R * ray_c;  // z_c = 1 along this ray
        const double z = first_scene_hit(panel, opt_.ground_z_m, o, ray_w);
        // Draws in a fixed order per pixel (one uniform for the pixel's fate,
        // one normal, one uniform for an outlier depth).
        const double fate = rng_.uniform();
        const double noise = rng_.normal();
        const double outlier = rng_.uniform(0.3, 1.2);
        Eigen::Vector3d p(nan, nan, nan);
        if (z < opt_.max_range_m && z >= opt_.min_range_m && fate >= opt_.dropout_fraction) {
          double zm = z;
          if (fate < opt_.dropout_fraction + opt_.outlier_fraction) {
            zm = outlier * z;
          } else {
            const double sigma = std::max(opt_.sigma_depth_floor_m, opt_.sigma_depth_at_1m_m * z * z);
            zm = z + sigma * noise;
          }
          p = zm * ray_c;
        }
        cloud[static_cast<std::size_t>(v * Width + u)] = p.template cast<Scalar>();
      }
    }
    // Detector box from the projected corners.
    int u0 = Width, v0 = Height, u1 = -1, v1 = -1;
    bool whole = true;
    for (const auto& c : panel.corners_w()) {
      const Eigen::Vector3d pc = R.transpose() * (c.template cast<double>() - o);
      if (!(pc.z() > 0.05)) {
        whole = false;
        continue;
      }
      const double uu = fx_ * pc.x() / pc.z() + cx_, vv = fx_ * pc.y() / pc.z() + cy_;
      if (uu < 0.0 || vv < 0.0 || uu >= static_cast<double>(Width) || vv >= static_cast<double>(Height)) {
        whole = false;
      }
      u0 = std::min(u0, static_cast<int>(std::floor(uu)));
      v0 = std::min(v0, static_cast<int>(std::floor(vv)));
      u1 = std::max(u1, static_cast<int>(std::ceil(uu)));
      v1 = std::max(v1, static_cast<int>(std::ceil(vv)));
    }
    const int j = opt_.box_jitter_px;
    auto jitter = [&]() { return j > 0 ? static_cast<int>(std::floor(rng_.uniform(-j, j + 1.0))) : 0; };
    const int ju0 = jitter(), jv0 = jitter(), ju1 = jitter(), jv1 = jitter();
    DetectorBox b;
    b.u_min = std::max(0, u0 - opt_.box_margin_px + ju0);
    b.v_min = std::max(0, v0 - opt_.box_margin_px + jv0);
    b.u_max = std::min(Width, u1 + opt_.box_margin_px + ju1);
    b.v_max = std::min(Height, v1 + opt_.box_margin_px + jv1);
    box = b;
    if (!whole || b.u_min >= b.u_max || b.v_min >= b.v_max) return Status::kOutOfRange;
    return Status::kOk;
  }

  double focal_px() const { return fx_; }

 private:
  DepthCameraParams opt_;
  Random rng_;
  double fx_ = 1.0, cx_ = 0.0, cy_ = 0.0;
};

/// A camera looking straight down from p_wc (image x along world +x, image y
/// along world -y): R_wc for the optical frame.
template <typename Scalar>
inline Matrix3<Scalar> nadir_camera_rotation() {
  Matrix3<Scalar> R;
  R << Scalar(1), Scalar(0), Scalar(0),   //
      Scalar(0), Scalar(-1), Scalar(0),  //
      Scalar(0), Scalar(0), Scalar(-1);
  return R;
}

}  // namespace pvcoat::sim
