// pvcoat/sim/rangefinder.hpp — a downward single-beam time-of-flight
// rangefinder: the distance along the body's -z axis from its mount to the
// nearest of the true panel (inside its corners) and the ground plane.
//
// Error model of a small ToF sensor (e.g. ST VL53L1X, datasheet DS12385:
// 4 m range, a few centimetres of ranging error; Benewake TF-Luna: 8 m,
// +-2 cm): Gaussian noise sigma = sigma_floor_m + sigma_per_m * range, a
// dropout fraction (no return: NaN) and no return outside
// [min_range_m, max_range_m]. The paper's vehicle has no such sensor; this
// one is an option of the simulated world (CoatingWorldParams::rangefinder),
// so an experiment states whether it flew with one.
#pragma once

#include <cmath>
#include <limits>

#include "pvcoat/core/finite.hpp"
#include "pvcoat/core/status.hpp"
#include "pvcoat/core/types.hpp"
#include "pvcoat/geometry/panel.hpp"
#include "pvcoat/sim/random.hpp"
#include "pvcoat/sim/scene_ray.hpp"

namespace pvcoat::sim {

struct RangefinderParams {
  bool fitted = false;  // false: the world has no rangefinder (no range events)
  double rate_hz = 50.0;
  double sigma_floor_m = 0.005;
  double sigma_per_m = 0.01;
  double min_range_m = 0.04, max_range_m = 4.0;
  double dropout_fraction = 0.01;
  Eigen::Vector3d p_b = Eigen::Vector3d(-0.05, 0.0, -0.04);  // mount in the body (m); beam along -z_b

  Status validate() const {
    const double v[] = {rate_hz, sigma_floor_m, sigma_per_m, min_range_m, max_range_m, dropout_fraction};
    for (double x : v) {
      if (!std::isfinite(x)) return Status::kNonFinite;
    }
    if (!all_finite(p_b)) return Status::kNonFinite;
    if (!(rate_hz > 0.0) || sigma_floor_m < 0.0 || sigma_per_m < 0.0 || !(min_range_m >= 0.0) ||
        !(max_range_m > min_range_m) || !(dropout_fraction >= 0.0 && dropout_fraction < 1.0)) {
      return Status::kInvalidParameter;
    }
    return Status::kOk;
  }
};

/// Distance (m) from o along the unit direction u to the nearest of the
/// panel (ray-plane intersection inside the footprint) and the ground plane
/// z = ground_z_m; +infinity when the ray meets neither.
inline double true_range_m(const geometry::Panel<double>& panel, double ground_z_m, const Eigen::Vector3d& o,
                           const Eigen::Vector3d& u) {
  return first_scene_hit(panel, ground_z_m, o, u);
}

/// One reading from the body pose (R_wb, p_w): the true range with the
/// sensor's noise, or NaN (dropout, or no return within its range).
inline double measure_range_m(const RangefinderParams& rf, const geometry::Panel<double>& panel, double ground_z_m,
                              const Eigen::Matrix3d& R_wb, const Eigen::Vector3d& p_w, Random& rng) {
  // Draws in a fixed order (fate, then noise) whatever the outcome.
  const double fate = rng.uniform();
  const double noise = rng.normal();
  const double r = true_range_m(panel, ground_z_m, p_w + R_wb * rf.p_b, -R_wb.col(2));
  if (fate < rf.dropout_fraction || !(r >= rf.min_range_m && r <= rf.max_range_m)) {
    return std::numeric_limits<double>::quiet_NaN();
  }
  return r + (rf.sigma_floor_m + rf.sigma_per_m * r) * noise;
}

}  // namespace pvcoat::sim
