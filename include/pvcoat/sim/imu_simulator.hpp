// pvcoat/sim/imu_simulator.hpp — IMU samples from a trajectory with white
// noise and bias random walk in Kalibr's units (see estimation/imu_noise.hpp):
//   omega_m = omega_b + bg + sigma_g/sqrt(dt) n,  bg += sigma_bg sqrt(dt) n
//   a_m = R_wb^T (a_w - g_w) + ba + sigma_a/sqrt(dt) n,  ba likewise.
// (Kalibr wiki "IMU Noise Model", discrete-time equations.)
#pragma once

#include <cmath>
#include <cstdint>

#include <Eigen/Core>

#include "pvcoat/core/scalar.hpp"
#include "pvcoat/estimation/imu_noise.hpp"
#include "pvcoat/sim/random.hpp"
#include "pvcoat/sim/smooth_trajectory.hpp"

namespace pvcoat::sim {

class ImuSimulator {
 public:
  ImuSimulator(const estimation::ImuNoise<double>& noise, double rate_hz, std::uint64_t seed,
               const Eigen::Vector3d& bg0 = Eigen::Vector3d::Zero(),
               const Eigen::Vector3d& ba0 = Eigen::Vector3d::Zero())
      : noise_(noise), dt_(1.0 / rate_hz), rng_(seed), bg_(bg0), ba_(ba0) {}

  /// The sample at trajectory state `s` (call once per period, in order).
  void measure(const TrajectorySample& s, Eigen::Vector3d& omega_m, Eigen::Vector3d& accel_m) {
    const double sq = std::sqrt(dt_);
    for (int i = 0; i < 3; ++i) {
      bg_(i) += noise_.gyro_random_walk * sq * rng_.normal();
      ba_(i) += noise_.accel_random_walk * sq * rng_.normal();
    }
    const Eigen::Vector3d g_w(0.0, 0.0, -kGravity<double>);
    omega_m = s.omega_b + bg_;
    accel_m = s.R_wb.transpose() * (s.a_w - g_w) + ba_;
    for (int i = 0; i < 3; ++i) {
      omega_m(i) += noise_.gyro_noise_density / sq * rng_.normal();
      accel_m(i) += noise_.accel_noise_density / sq * rng_.normal();
    }
  }

  double dt() const { return dt_; }
  const Eigen::Vector3d& gyro_bias() const { return bg_; }
  const Eigen::Vector3d& accel_bias() const { return ba_; }

 private:
  estimation::ImuNoise<double> noise_;
  double dt_;
  Random rng_;
  Eigen::Vector3d bg_, ba_;
};

}  // namespace pvcoat::sim
