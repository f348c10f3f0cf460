// pvcoat/sim/scene_ray.hpp — where a ray from a sensor first meets the
// simulated scene: the true panel (its plane, inside its corners) or the flat
// ground z = ground_z_m. The rangefinder's beam and every depth-camera pixel
// ask this, so both sensors see the same scene.
//
// Ray o + lambda d (world frame, z up; d need not be unit length). The plane
// {n . x = offset} is met at lambda = (offset - n . o) / (n . d) (ray-plane
// intersection, e.g. Hartley & Zisserman, "Multiple View Geometry", 2nd ed.,
// Sec. 3.2); a ray within 1e-9 of parallel to either surface does not meet
// it (lambda would exceed 1e9 times the sensor's distance from it, beyond
// every sensor's range). Computed in double for either Scalar of the panel.
#pragma once

#include <cmath>
#include <limits>

#include "pvcoat/core/types.hpp"
#include "pvcoat/geometry/panel.hpp"

namespace pvcoat::sim {

/// The smallest lambda > 0 at which o + lambda d meets the panel or the
/// ground; +infinity when it meets neither. Units of lambda: metres for a
/// unit d, depth along the optical axis for a pixel ray with z_c = 1.
template <typename Scalar>
double first_scene_hit(const geometry::Panel<Scalar>& panel, double ground_z_m, const Eigen::Vector3d& o,
                       const Eigen::Vector3d& d) {
  double lam_hit = std::numeric_limits<double>::infinity();
  const Eigen::Vector3d n = panel.plane().normal_w.template cast<double>();
  const double den = n.dot(d);
  if (std::abs(den) > 1e-9) {
    const double lam = (static_cast<double>(panel.plane().offset_m) - n.dot(o)) / den;
    if (lam > 0.0) {
      const Eigen::Vector3d hit = o + lam * d;
      const Vector2<Scalar> xy(static_cast<Scalar>(hit.x()), static_cast<Scalar>(hit.y()));
      if (panel.footprint().contains(xy)) lam_hit = lam;
    }
  }
  if (std::abs(d.z()) > 1e-9) {
    const double lam = (ground_z_m - o.z()) / d.z();
    if (lam > 0.0 && lam < lam_hit) lam_hit = lam;
  }
  return lam_hit;
}

}  // namespace pvcoat::sim
