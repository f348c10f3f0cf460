// pvcoat/estimation/static_initializer.hpp — initial attitude and gyro bias
// from IMU samples while the vehicle stands still.
//
// At rest a_m = R_wb^T (-g_w) + ba + n, omega_m = bg + n: the mean specific
// force gives world z in body axes (tilt; yaw is unobservable and set so that
// body x projects onto world x), the mean rate gives bg (Qin, Li, Shen,
// "VINS-Mono", T-RO 2018, Sec. V; OpenVINS StaticInitializer). Stillness is
// checked on the sample standard deviations of both signals.
#pragma once

#include <array>
#include <cmath>

#include "pvcoat/core/finite.hpp"
#include "pvcoat/core/scalar.hpp"
#include "pvcoat/core/status.hpp"
#include "pvcoat/core/types.hpp"
#include "pvcoat/estimation/imu_state.hpp"

namespace pvcoat::estimation {

template <typename Scalar, int Window = 500>
class StaticInitializer {
  static_assert(Window >= 10, "need at least 10 samples");

 public:
  /// Limits on the norm of the per-axis sample standard deviations; a
  /// 500 Hz EuRoC-class IMU at rest shows ~0.08 m/s^2 and ~0.007 rad/s.
  Scalar max_sigma_accel_m_s2 = Scalar(0.3);
  Scalar max_sigma_gyro_rad_s = Scalar(0.05);

  /// Adds one sample (rejects non-finite values; the window is a ring).
  Status add(const Vector3<Scalar>& omega_m, const Vector3<Scalar>& accel_m) {
    if (!all_finite(omega_m) || !all_finite(accel_m)) return Status::kNonFinite;
    w_[static_cast<std::size_t>(head_)] = omega_m;
    a_[static_cast<std::size_t>(head_)] = accel_m;
    head_ = (head_ + 1) % Window;
    if (count_ < Window) ++count_;
    return Status::kOk;
  }

  /// kNotInitialized until the window is full, kOutOfRange while moving.
  Status estimate(ImuState<Scalar>& out) const {
    if (count_ < Window) return Status::kNotInitialized;
    Vector3<Scalar> wm = Vector3<Scalar>::Zero(), am = Vector3<Scalar>::Zero();
    for (int i = 0; i < Window; ++i) {
      wm += w_[static_cast<std::size_t>(i)];
      am += a_[static_cast<std::size_t>(i)];
    }
    wm /= Scalar(Window);
    am /= Scalar(Window);
    Scalar vw = Scalar(0), va = Scalar(0);
    for (int i = 0; i < Window; ++i) {
      vw += (w_[static_cast<std::size_t>(i)] - wm).squaredNorm();
      va += (a_[static_cast<std::size_t>(i)] - am).squaredNorm();
    }
    vw /= Scalar(Window - 1);
    va /= Scalar(Window - 1);
    if (std::sqrt(va) > max_sigma_accel_m_s2 || std::sqrt(vw) > max_sigma_gyro_rad_s) {
      return Status::kOutOfRange;
    }
    const Scalar an = am.norm();
    if (!(std::abs(an - kGravity<Scalar>) < Scalar(0.2) * kGravity<Scalar>)) {
      return Status::kOutOfRange;
    }
    // Columns of R_bw are the world axes in body coordinates.
    const Vector3<Scalar> z = am / an;
    Vector3<Scalar> x = Vector3<Scalar>::UnitX() - z.x() * z;
    if (x.norm() < Scalar(0.1)) x = Vector3<Scalar>::UnitY() - z.y() * z;  // body x vertical
    x.normalize();
    const Vector3<Scalar> y = z.cross(x);
    Matrix3<Scalar> R_bw;
    R_bw.col(0) = x;
    R_bw.col(1) = y;
    R_bw.col(2) = z;
    out = ImuState<Scalar>{};
    out.q_wb = Quaternion<Scalar>(Matrix3<Scalar>(R_bw.transpose()));
    out.q_wb.normalize();
    out.bg_b = wm;
    return Status::kOk;
  }

  int count() const { return count_; }

 private:
  std::array<Vector3<Scalar>, static_cast<std::size_t>(Window)> w_{}, a_{};
  int head_ = 0;
  int count_ = 0;
};

}  // namespace pvcoat::estimation
