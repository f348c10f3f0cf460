// pvcoat/estimation/imu_noise.hpp — IMU noise model in Kalibr's units.
//
// Kalibr "IMU Noise Model" (github.com/ethz-asl/kalibr/wiki/IMU-Noise-Model):
// continuous-time white noise densities sigma_g [rad/s/sqrt(Hz)], sigma_a
// [m/s^2/sqrt(Hz)] and bias random walks sigma_bg [rad/s^2/sqrt(Hz)],
// sigma_ba [m/s^3/sqrt(Hz)]. A sample at period dt then has white-noise std
// sigma / sqrt(dt) and the bias moves by sigma_b * sqrt(dt) per sample.
#pragma once

#include <cmath>

#include "pvcoat/core/status.hpp"

namespace pvcoat::estimation {

template <typename Scalar>
struct ImuNoise {
  Scalar gyro_noise_density = Scalar(1.6968e-4);   // rad/s/sqrt(Hz) (EuRoC ADIS16448)
  Scalar accel_noise_density = Scalar(2.0e-3);     // m/s^2/sqrt(Hz)
  Scalar gyro_random_walk = Scalar(1.9393e-5);     // rad/s^2/sqrt(Hz)
  Scalar accel_random_walk = Scalar(3.0e-3);       // m/s^3/sqrt(Hz)

  Status validate() const {
    const Scalar v[4] = {gyro_noise_density, accel_noise_density, gyro_random_walk,
                         accel_random_walk};
    for (Scalar x : v) {
      if (!std::isfinite(x)) return Status::kNonFinite;
      if (!(x > Scalar(0))) return Status::kInvalidParameter;
    }
    return Status::kOk;
  }
};

}  // namespace pvcoat::estimation
