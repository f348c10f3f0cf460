// pvcoat/estimation/point_measurement.hpp — a world point seen by one camera
// of the rig from one pose clone: predicted normalised coordinates and their
// Jacobians with respect to the clone error [dtheta_w, dp_w] and the point.
//
// Chain (frames as camera_model.hpp, errors as imu_state.hpp):
//   p_i = R_wi^T (p_f - p_wi),  p_c = R_ci p_i + t_ci,  z = (x_c/z_c, y_c/z_c)
//   dp_i/ddtheta_w = R_wi^T [p_f - p_wi]x   (from R^T = R_hat^T Exp(-dtheta))
//   dp_i/ddp_w = -R_wi^T,  dp_i/dp_f = R_wi^T
//   dz/dp_c = 1/z_c [1 0 -x_c/z_c; 0 1 -y_c/z_c]
// (Mourikis & Roumeliotis, "A multi-state constraint Kalman filter for
// vision-aided inertial navigation", ICRA 2007, eqs. 20-23, in this convention.)
// Online extrinsics use the error R_ci = Exp(dtheta_c) R_hat_ci (camera
// frame), t_ci = t_hat_ci + dt_ci, so dp_c/ddtheta_c = -[R_ci p_i]x and
// dp_c/ddt_ci = I (the same chain as OpenVINS' UpdaterHelper, written for
// this convention; Li & Mourikis, IJRR 2014, Sec. 3).
#pragma once

#include <Eigen/Core>

#include "pvcoat/core/so3.hpp"
#include "pvcoat/core/status.hpp"
#include "pvcoat/core/types.hpp"

namespace pvcoat::estimation {

template <typename Scalar>
struct PointMeasurement {
  Vector2<Scalar> z_hat;                   // predicted normalised coordinates
  Eigen::Matrix<Scalar, 2, 6> H_clone;     // wrt [dtheta_w, dp_w] of the clone
  Eigen::Matrix<Scalar, 2, 3> H_point;     // wrt p_f (world)
  Scalar depth_m = Scalar(0);              // z_c
  Eigen::Matrix<Scalar, 2, 6> H_extrinsic; // wrt [dtheta_c, dt_ci]; only predict_point_extrinsic()
};

/// kOutOfRange if the point is not in front of the camera (z_c <= min_depth).
template <typename Scalar>
inline Status predict_point(const Matrix3<Scalar>& R_wi, const Vector3<Scalar>& p_wi,
                            const Matrix3<Scalar>& R_ci, const Vector3<Scalar>& t_ci,
                            const Vector3<Scalar>& p_f, Scalar min_depth_m,
                            PointMeasurement<Scalar>& out) {
  const Vector3<Scalar> d_w = p_f - p_wi;
  const Vector3<Scalar> p_i = R_wi.transpose() * d_w;
  const Vector3<Scalar> p_c = R_ci * p_i + t_ci;
  if (!(p_c.z() > min_depth_m)) return Status::kOutOfRange;
  const Scalar iz = Scalar(1) / p_c.z();
  out.z_hat = Vector2<Scalar>(p_c.x() * iz, p_c.y() * iz);
  Eigen::Matrix<Scalar, 2, 3> dz_dpc;
  dz_dpc << iz, Scalar(0), -out.z_hat.x() * iz,  //
      Scalar(0), iz, -out.z_hat.y() * iz;
  const Eigen::Matrix<Scalar, 2, 3> dz_dpi = dz_dpc * R_ci;
  out.H_point.noalias() = dz_dpi * R_wi.transpose();
  out.H_clone.template leftCols<3>().noalias() = out.H_point * so3::skew(d_w);
  out.H_clone.template rightCols<3>() = -out.H_point;
  out.depth_m = p_c.z();
  return Status::kOk;
}

/// predict_point() and also H_extrinsic.
template <typename Scalar>
inline Status predict_point_extrinsic(const Matrix3<Scalar>& R_wi, const Vector3<Scalar>& p_wi,
                                      const Matrix3<Scalar>& R_ci, const Vector3<Scalar>& t_ci,
                                      const Vector3<Scalar>& p_f, Scalar min_depth_m,
                                      PointMeasurement<Scalar>& out) {
  const Status s = predict_point(R_wi, p_wi, R_ci, t_ci, p_f, min_depth_m, out);
  if (s != Status::kOk) return s;
  const Vector3<Scalar> Rp_i = R_ci * (R_wi.transpose() * (p_f - p_wi));
  const Scalar iz = Scalar(1) / out.depth_m;
  Eigen::Matrix<Scalar, 2, 3> dz_dpc;
  dz_dpc << iz, Scalar(0), -out.z_hat.x() * iz,  //
      Scalar(0), iz, -out.z_hat.y() * iz;
  out.H_extrinsic.template leftCols<3>().noalias() = -dz_dpc * so3::skew(Rp_i);
  out.H_extrinsic.template rightCols<3>() = dz_dpc;
  return Status::kOk;
}

}  // namespace pvcoat::estimation
