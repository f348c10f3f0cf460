// pvcoat/perception/ransac_plane.hpp — the panel's plane from a depth point
// cloud: RANSAC over the detector's region of interest, refined by least
// squares on the inliers (paper Sec. III, Detection: "depth pixels within the
// bounding box form a 3D point cloud through which a plane is fitted using
// RANSAC, generating a binary mask of plane-belonging pixels").
//
// Frames: the points come in the camera frame c (any convention: the fit only
// needs the rigid map) and are moved into the world frame w, z up, with the
// pose T_wc given by the caller (the VIO estimate at the depth frame's time);
// with the identity the points are taken as world points. The plane is a
// geometry::Plane (unit normal up), so the steepness gate of
// geometry::fit_plane applies here too.
//
// Algorithm: minimal samples of 3 points (Fischler & Bolles, "Random sample
// consensus", CACM 24(6), 1981), scored by the truncated quadratic MSAC cost
// sum_i min(r_i^2, t^2) (Torr & Zisserman, "MLESAC", CVIU 78, 2000, eq. (6)),
// which prefers the better of two planes with equal inlier counts. The number
// of iterations adapts to the best inlier ratio w:
//   N = log(1 - p) / log(1 - w^3)        (Hartley & Zisserman 2004, eq. (4.18)),
// capped by max_iterations. The winner is refined by alternating inlier
// selection and the total-least-squares fit of geometry::fit_plane.
//
// Memory: the region of interest is copied (subsampled by a fixed stride if it
// holds more than MaxPoints) into a member buffer; no call allocates.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <utility>

#include "pvcoat/core/finite.hpp"
#include "pvcoat/core/scalar.hpp"
#include "pvcoat/core/status.hpp"
#include "pvcoat/core/types.hpp"
#include "pvcoat/geometry/plane.hpp"
#include "pvcoat/perception/index_sampler.hpp"

namespace pvcoat::perception {

/// Pose of the depth camera in the world: p_w = R_wc p_c + p_wc.
template <typename Scalar>
struct CameraPose {
  Matrix3<Scalar> R_wc = Matrix3<Scalar>::Identity();
  Vector3<Scalar> p_wc = Vector3<Scalar>::Zero();

  Vector3<Scalar> to_world(const Vector3<Scalar>& p_c) const { return R_wc * p_c + p_wc; }
  Status validate() const {
    if (!all_finite(R_wc) || !all_finite(p_wc)) return Status::kNonFinite;
    const Scalar err = (R_wc.transpose() * R_wc - Matrix3<Scalar>::Identity()).cwiseAbs().maxCoeff();
    if (!(err <= Scalar(100) * ScalarTraits<Scalar>::kNormTolerance) || !(R_wc.determinant() > Scalar(0))) {
      return Status::kInvalidParameter;
    }
    return Status::kOk;
  }
};

/// A detector's bounding box on an organised cloud, pixels [u_min, u_max) x [v_min, v_max).
struct PixelBox {
  int u_min = 0, v_min = 0, u_max = 0, v_max = 0;
};

template <typename Scalar>
struct RansacOptions {
  int max_iterations = 200;
  /// Orthogonal distance (m) within which a point belongs to the plane. About
  /// 3 sigma of the depth noise at the working range.
  Scalar inlier_threshold_m = Scalar(0.03);
  /// Probability that at least one minimal sample is all inliers (eq. (4.18)).
  Scalar confidence = Scalar(0.999);
  /// Fewer final inliers than this: no plane (kNotConverged).
  int min_inliers = 30;
  /// Inlier selection / least-squares rounds after the sampling.
  int refine_rounds = 2;
  /// Steepest plane accepted (minimum n_z), as geometry::PlaneFitOptions.
  Scalar min_normal_z = Scalar(0.259);

  Status validate() const {
    if (!is_finite(inlier_threshold_m) || !is_finite(confidence) || !is_finite(min_normal_z)) {
      return Status::kNonFinite;
    }
    if (max_iterations < 1 || !(inlier_threshold_m > Scalar(0)) || !(confidence > Scalar(0)) ||
        !(confidence < Scalar(1)) || min_inliers < 3 || refine_rounds < 1 ||
        !(min_normal_z >= Scalar(-1)) || !(min_normal_z <= Scalar(1))) {
      return Status::kInvalidParameter;
    }
    return Status::kOk;
  }
};

template <typename Scalar>
struct PlaneEstimate {
  geometry::Plane<Scalar> plane{};
  int inlier_count = 0;
  int point_count = 0;     // finite points in the region of interest (after subsampling)
  Scalar rms_m = Scalar(0);  // RMS orthogonal residual of the inliers
  int iterations = 0;      // minimal samples drawn
};

template <typename Scalar, int MaxPoints = 4096, typename Sampler = XorshiftSampler>
class RansacPlaneFitter {
  static_assert(MaxPoints >= 3, "RANSAC needs room for at least 3 points");
  static_assert(is_index_sampler_v<Sampler>,
                "Sampler must provide int index(int n) and void reseed(std::uint64_t)");
  static constexpr std::size_t kCap = static_cast<std::size_t>(MaxPoints);

 public:
  using Point = Vector3<Scalar>;
  static constexpr int kMaxPoints = MaxPoints;

  explicit RansacPlaneFitter(std::uint64_t seed = 1) : sampler_(seed) {}

  /// Restarts the sampler: the same points and seed give the same plane.
  void reseed(std::uint64_t seed) { sampler_.reseed(seed); }
  Sampler& sampler() { return sampler_; }

  /// Adopts all of pts[0..n-1]. Non-finite points (no depth return) and
  /// points whose world position is not finite are skipped. kInvalidParameter
  /// for a null pointer or n < 0, kNonFinite or kInvalidParameter for a bad
  /// pose, kDegenerate for fewer than 3 such points. The previous point set
  /// is kept on failure.
  Status set_points(const Point* pts, int n, const CameraPose<Scalar>& T_wc = {}) {
    if (pts == nullptr || n < 0) return Status::kInvalidParameter;
    return gather(T_wc, n, [&](int k) -> const Point& { return pts[k]; },
                  [](int k) { return k; });
  }

  /// Adopts pts[indices[k]] for k in [0, n_idx) (the detector's mask as an
  /// index list). kOutOfRange for an index outside [0, n).
  Status set_points(const Point* pts, int n, const int* indices, int n_idx,
                    const CameraPose<Scalar>& T_wc = {}) {
    if (pts == nullptr || indices == nullptr || n < 0 || n_idx < 0) return Status::kInvalidParameter;
    for (int k = 0; k < n_idx; ++k) {
      if (indices[k] < 0 || indices[k] >= n) return Status::kOutOfRange;
    }
    return gather(T_wc, n_idx, [&](int k) -> const Point& { return pts[indices[k]]; },
                  [&](int k) { return indices[k]; });
  }

  /// Adopts the pixels of an organised cloud (row-major, width x height) inside
  /// the box. kOutOfRange for an empty box or one reaching outside the image.
  Status set_points_in_box(const Point* organised, int width, int height, const PixelBox& box,
                           const CameraPose<Scalar>& T_wc = {}) {
    if (organised == nullptr || width <= 0 || height <= 0) return Status::kInvalidParameter;
    if (box.u_min < 0 || box.v_min < 0 || box.u_max > width || box.v_max > height ||
        box.u_min >= box.u_max || box.v_min >= box.v_max) {
      return Status::kOutOfRange;
    }
    const int bw = box.u_max - box.u_min;
    const int n = bw * (box.v_max - box.v_min);
    auto pixel = [&](int k) { return (box.v_min + k / bw) * width + box.u_min + k % bw; };
    return gather(T_wc, n, [&](int k) -> const Point& { return organised[pixel(k)]; }, pixel);
  }

  /// RANSAC + refinement on the adopted points. kNotInitialized without
  /// points, kInvalidParameter for bad options, kNotConverged when no
  /// acceptable plane has min_inliers. On kOk the buffer is reordered so that
  /// the inliers come first: point_w(i), source_index(i) for i < inlier_count.
  /// `out` is written only on kOk.
  Status fit(const RansacOptions<Scalar>& opt, PlaneEstimate<Scalar>& out) {
    if (n_ < 3) return Status::kNotInitialized;
    const Status os = opt.validate();
    if (os != Status::kOk) return os;
    const Scalar t2 = square(opt.inlier_threshold_m);
    // Cross products of sample edges below this are collinear triples (1 mm^2
    // of triangle area against panel-sized spreads of metres).
    const Scalar min_area2 = Scalar(1e-6);

    geometry::Plane<Scalar> best;
    Scalar best_cost = std::numeric_limits<Scalar>::infinity();
    int best_count = 0;
    int needed = opt.max_iterations;
    int it = 0;
    for (; it < needed; ++it) {
      int i0 = sampler_.index(n_);
      int i1 = sampler_.index(n_ - 1);
      if (i1 >= i0) ++i1;
      const int lo = i0 < i1 ? i0 : i1, hi = i0 < i1 ? i1 : i0;
      int i2 = sampler_.index(n_ - 2);
      if (i2 >= lo) ++i2;
      if (i2 >= hi) ++i2;
      const Point& a = pts_[idx(i0)];
      Vector3<Scalar> nrm = (pts_[idx(i1)] - a).cross(pts_[idx(i2)] - a);
      const Scalar len2 = nrm.squaredNorm();
      if (!(len2 > min_area2)) continue;
      nrm /= std::sqrt(len2);
      if (nrm.z() < Scalar(0)) nrm = -nrm;
      if (!(nrm.z() >= opt.min_normal_z)) continue;
      const Scalar d = nrm.dot(a);
      Scalar cost = Scalar(0);
      int count = 0;
      for (int i = 0; i < n_; ++i) {
        const Scalar r2 = square(nrm.dot(pts_[idx(i)]) - d);
        if (r2 < t2) {
          cost += r2;
          ++count;
        } else {
          cost += t2;
        }
        if (cost >= best_cost) break;  // cannot win any more
      }
      if (cost < best_cost) {
        best_cost = cost;
        best.normal_w = nrm;
        best.offset_m = d;
        if (count > best_count) {
          best_count = count;
          const Scalar w = static_cast<Scalar>(count) / static_cast<Scalar>(n_);
          const Scalar miss = Scalar(1) - w * w * w;
          if (miss <= ScalarTraits<Scalar>::kEpsilon) {
            needed = it + 1;
          } else {
            const Scalar nn = std::log(Scalar(1) - opt.confidence) / std::log(miss);
            if (nn < static_cast<Scalar>(needed)) needed = static_cast<int>(nn) + 1;
          }
        }
      }
    }
    if (best_count < 3) return Status::kNotConverged;

    // Refinement: inliers of the current plane to the front, least squares on them.
    geometry::PlaneFitOptions<Scalar> fo;
    fo.min_normal_z = opt.min_normal_z;
    geometry::Plane<Scalar> plane = best;
    Scalar rms = Scalar(0);
    int count = 0;
    for (int r = 0; r < opt.refine_rounds; ++r) {
      const int c = partition(plane, t2);
      if (c < opt.min_inliers) return Status::kNotConverged;
      geometry::Plane<Scalar> refined;
      if (geometry::fit_plane(pts_.data(), c, refined, static_cast<Scalar*>(nullptr), fo) != Status::kOk) {
        return Status::kNotConverged;
      }
      plane = refined;
    }
    // The reported inliers are those of the reported plane, and the RMS theirs.
    count = partition(plane, t2);
    if (count < opt.min_inliers) return Status::kNotConverged;
    Scalar ss = Scalar(0);
    for (int i = 0; i < count; ++i) ss += square(plane.signed_distance_m(pts_[idx(i)]));
    rms = std::sqrt(ss / static_cast<Scalar>(count));
    out.plane = plane;
    out.inlier_count = count;
    out.point_count = n_;
    out.rms_m = rms;
    out.iterations = it;
    inliers_ = count;
    return Status::kOk;
  }

  int point_count() const { return n_; }
  /// Inliers of the last successful fit (the first inlier_count() points).
  int inlier_count() const { return inliers_; }
  const Point* points_w() const { return pts_.data(); }
  const Point& point_w(int i) const { return pts_[idx(i)]; }
  /// Index of point i in the caller's cloud (pixel index for the box form).
  int source_index(int i) const { return src_[idx(i)]; }

 private:
  static constexpr std::size_t idx(int i) { return static_cast<std::size_t>(i); }

  template <typename Get, typename Src>
  Status gather(const CameraPose<Scalar>& T_wc, int n, Get get, Src src) {
    const Status ps = T_wc.validate();
    if (ps != Status::kOk) return ps;
    // A fixed stride keeps the spatial spread of a region larger than the buffer.
    const int stride = n > MaxPoints ? (n + MaxPoints - 1) / MaxPoints : 1;
    // A finite camera point can leave the range in the world frame (3e38 m
    // turned by the pose is inf in float): skipped like a missing depth, so
    // the buffer never holds a non-finite point.
    auto usable = [&](const Point& p) { return all_finite(p) && all_finite(T_wc.to_world(p)); };
    int finite = 0;
    for (int k = 0; k < n; k += stride) finite += usable(get(k)) ? 1 : 0;
    if (finite < 3) return Status::kDegenerate;
    int m = 0;
    for (int k = 0; k < n && m < MaxPoints; k += stride) {
      const Point& p = get(k);
      if (!usable(p)) continue;
      pts_[idx(m)] = T_wc.to_world(p);
      src_[idx(m)] = src(k);
      ++m;
    }
    n_ = m;
    inliers_ = 0;
    return Status::kOk;
  }

  /// Moves the points within the threshold of `plane` to the front; returns their count.
  int partition(const geometry::Plane<Scalar>& plane, Scalar t2) {
    int c = 0;
    for (int i = 0; i < n_; ++i) {
      if (square(plane.signed_distance_m(pts_[idx(i)])) < t2) {
        std::swap(pts_[idx(i)], pts_[idx(c)]);
        std::swap(src_[idx(i)], src_[idx(c)]);
        ++c;
      }
    }
    return c;
  }

  std::array<Point, kCap> pts_{};
  std::array<int, kCap> src_{};
  int n_ = 0;
  int inliers_ = 0;
  Sampler sampler_;
};

}  // namespace pvcoat::perception
