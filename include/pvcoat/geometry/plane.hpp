// pvcoat/geometry/plane.hpp — a plane in the world frame and its least-squares
// fit to N points.
//
// World frame z up. The plane is {x : n . x = offset} with a unit normal
// pointing up (n_z > 0), so "above" is n . x > offset. The fit minimises the
// sum of squared orthogonal distances: the plane passes through the centroid
// and its normal is the eigenvector of the smallest eigenvalue of the scatter
// matrix (total least squares; e.g. Shakarji, "Least-squares fitting
// algorithms of the NIST algorithm testing system", J. Res. NIST 103(6), 1998,
// the plane fit).
#pragma once

#include <array>
#include <cmath>
#include <cstddef>

#include <Eigen/Eigenvalues>

#include "pvcoat/core/finite.hpp"
#include "pvcoat/core/scalar.hpp"
#include "pvcoat/core/status.hpp"
#include "pvcoat/core/types.hpp"

namespace pvcoat::geometry {

template <typename Scalar>
struct Plane {
  Vector3<Scalar> normal_w = Vector3<Scalar>::UnitZ();  // unit, n_z > 0
  Scalar offset_m = Scalar(0);                          // n . x on the plane

  /// Distance along the normal (> 0 above).
  Scalar signed_distance_m(const Vector3<Scalar>& p_w) const { return normal_w.dot(p_w) - offset_m; }
  /// Vertical height of p above the plane (the paper's h: "vertical distance of
  /// the propeller from the surface"): the normal distance over n_z.
  Scalar height_above_m(const Vector3<Scalar>& p_w) const {
    return signed_distance_m(p_w) / normal_w.z();
  }
  /// The point of the plane straight below (or above) p.
  Vector3<Scalar> point_below_w(const Vector3<Scalar>& p_w) const {
    return Vector3<Scalar>(p_w.x(), p_w.y(), p_w.z() - height_above_m(p_w));
  }
  /// Angle between the plane and the horizontal (rad).
  Scalar tilt_rad() const { return std::acos(clamp(normal_w.z(), Scalar(-1), Scalar(1))); }
};

/// In the fit's own Scalar: a float fit never touches double (soft-double on
/// a Cortex-M4F).
template <typename Scalar>
struct PlaneFitOptions {
  /// Steepest plane accepted, as the minimum n_z: a near-vertical plane is a
  /// wall, not a surface a rotor can be above. cos(75 deg) = 0.259.
  Scalar min_normal_z = Scalar(0.259);
};

/// Least-squares plane through pts[0..n-1]. kNonFinite for NaN/Inf points;
/// kDegenerate for fewer than 3 points, coincident or collinear points (the
/// second-smallest scatter eigenvalue vanishes) or a plane steeper than the
/// option allows. `rms_m` (optional) receives the RMS orthogonal residual.
/// `out` is written only on kOk.
template <typename Scalar>
inline Status fit_plane(const Vector3<Scalar>* pts, int n, Plane<Scalar>& out,
                        Scalar* rms_m = nullptr,
                        const PlaneFitOptions<Scalar>& opt = PlaneFitOptions<Scalar>{}) {
  if (pts == nullptr || n < 3) return Status::kDegenerate;
  Vector3<Scalar> centroid = Vector3<Scalar>::Zero();
  for (int i = 0; i < n; ++i) {
    if (!all_finite(pts[i])) return Status::kNonFinite;
    centroid += pts[i];
  }
  centroid /= static_cast<Scalar>(n);
  Matrix3<Scalar> scatter = Matrix3<Scalar>::Zero();
  Scalar spread = Scalar(0);
  for (int i = 0; i < n; ++i) {
    const Vector3<Scalar> d = pts[i] - centroid;
    scatter.noalias() += d * d.transpose();
    spread += d.squaredNorm();
  }
  if (!(spread > Scalar(0))) return Status::kDegenerate;
  Eigen::SelfAdjointEigenSolver<Matrix3<Scalar>> es(scatter);
  if (es.info() != Eigen::Success) return Status::kDegenerate;
  const Vector3<Scalar> ev = es.eigenvalues();  // ascending
  // Collinear: the in-plane spread along the second axis is nil.
  if (!(ev(1) > Scalar(1e3) * ScalarTraits<Scalar>::kEpsilon * spread)) return Status::kDegenerate;
  Vector3<Scalar> nrm = es.eigenvectors().col(0).normalized();
  if (nrm.z() < Scalar(0)) nrm = -nrm;
  if (!(nrm.z() >= opt.min_normal_z)) return Status::kDegenerate;
  out.normal_w = nrm;
  out.offset_m = nrm.dot(centroid);
  if (rms_m != nullptr) {
    *rms_m = std::sqrt((ev(0) > Scalar(0) ? ev(0) : Scalar(0)) / static_cast<Scalar>(n));
  }
  return Status::kOk;
}

template <typename Scalar, std::size_t N>
inline Status fit_plane(const std::array<Vector3<Scalar>, N>& pts, Plane<Scalar>& out,
                        Scalar* rms_m = nullptr,
                        const PlaneFitOptions<Scalar>& opt = PlaneFitOptions<Scalar>{}) {
  return fit_plane(pts.data(), static_cast<int>(N), out, rms_m, opt);
}

}  // namespace pvcoat::geometry
