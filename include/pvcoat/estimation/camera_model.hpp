// pvcoat/estimation/camera_model.hpp — pinhole camera with Kalibr's
// radial-tangential ("radtan", OpenCV plumb-bob k1 k2 p1 p2) distortion, and
// a stereo rig of two of them with camera-IMU extrinsics.
//
// Frames: p_c = R_ci p_i + t_ci (Kalibr's T_cam_imu). Normalised coordinates
// are (x/z, y/z) of p_c before distortion; pixels are after distortion.
#pragma once

#include <cmath>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "pvcoat/core/finite.hpp"
#include "pvcoat/core/status.hpp"
#include "pvcoat/core/types.hpp"

namespace pvcoat::estimation {

template <typename Scalar>
struct PinholeRadtan {
  Scalar fx = Scalar(390), fy = Scalar(390), cx = Scalar(320), cy = Scalar(240);
  Scalar k1 = Scalar(0), k2 = Scalar(0), p1 = Scalar(0), p2 = Scalar(0);
  Scalar width = Scalar(640), height = Scalar(480);

  Status validate() const {
    const Scalar v[10] = {fx, fy, cx, cy, k1, k2, p1, p2, width, height};
    for (Scalar x : v) {
      if (!std::isfinite(x)) return Status::kNonFinite;
    }
    if (!(fx > 0) || !(fy > 0) || !(width > 0) || !(height > 0)) return Status::kInvalidParameter;
    return Status::kOk;
  }

  /// Distortion of a normalised point. Brown (1966); OpenCV/Kalibr "radtan":
  /// x_d = x (1 + k1 r^2 + k2 r^4) + 2 p1 x y + p2 (r^2 + 2 x^2), y_d likewise.
  Vector2<Scalar> distort(const Vector2<Scalar>& xn) const {
    const Scalar x = xn.x(), y = xn.y();
    const Scalar r2 = x * x + y * y;
    const Scalar radial = Scalar(1) + k1 * r2 + k2 * r2 * r2;
    return Vector2<Scalar>(x * radial + Scalar(2) * p1 * x * y + p2 * (r2 + Scalar(2) * x * x),
                           y * radial + p1 * (r2 + Scalar(2) * y * y) + Scalar(2) * p2 * x * y);
  }

  /// Jacobian of distort() with respect to the normalised point.
  Eigen::Matrix<Scalar, 2, 2> distort_jacobian(const Vector2<Scalar>& xn) const {
    const Scalar x = xn.x(), y = xn.y();
    const Scalar r2 = x * x + y * y;
    const Scalar radial = Scalar(1) + k1 * r2 + k2 * r2 * r2;
    const Scalar dradial_dr2 = k1 + Scalar(2) * k2 * r2;
    Eigen::Matrix<Scalar, 2, 2> J;
    J(0, 0) = radial + Scalar(2) * x * x * dradial_dr2 + Scalar(2) * p1 * y + Scalar(6) * p2 * x;
    J(0, 1) = Scalar(2) * x * y * dradial_dr2 + Scalar(2) * p1 * x + Scalar(2) * p2 * y;
    J(1, 0) = Scalar(2) * x * y * dradial_dr2 + Scalar(2) * p1 * x + Scalar(2) * p2 * y;
    J(1, 1) = radial + Scalar(2) * y * y * dradial_dr2 + Scalar(6) * p1 * y + Scalar(2) * p2 * x;
    return J;
  }

  /// d(pixel) / d(normalised point) at xn: K times distort_jacobian().
  Eigen::Matrix<Scalar, 2, 2> pixel_jacobian(const Vector2<Scalar>& xn) const {
    Eigen::Matrix<Scalar, 2, 2> J = distort_jacobian(xn);
    J.row(0) *= fx;
    J.row(1) *= fy;
    return J;
  }

  /// Normalised point -> distorted pixel.
  Vector2<Scalar> to_pixel(const Vector2<Scalar>& xn) const {
    const Vector2<Scalar> d = distort(xn);
    return Vector2<Scalar>(fx * d.x() + cx, fy * d.y() + cy);
  }

  /// Camera-frame point -> distorted pixel; kOutOfRange behind the camera.
  Status project(const Vector3<Scalar>& p_c, Vector2<Scalar>& uv) const {
    if (!all_finite(p_c)) return Status::kNonFinite;
    if (!(p_c.z() > Scalar(1e-6))) return Status::kOutOfRange;
    uv = to_pixel(Vector2<Scalar>(p_c.x() / p_c.z(), p_c.y() / p_c.z()));
    return Status::kOk;
  }

  bool in_image(const Vector2<Scalar>& uv) const {
    return uv.x() >= Scalar(0) && uv.y() >= Scalar(0) && uv.x() < width && uv.y() < height;
  }

  /// Distorted pixel -> normalised point by Gauss-Newton on distort(xn) = xd
  /// (a 2x2 solve per iteration, started at xd; converges in a few steps for
  /// the mild distortion of machine-vision lenses). kNotConverged otherwise.
  Status undistort(const Vector2<Scalar>& uv, Vector2<Scalar>& xn_out) const {
    if (!all_finite(uv)) return Status::kNonFinite;
    const Vector2<Scalar> xd((uv.x() - cx) / fx, (uv.y() - cy) / fy);
    Vector2<Scalar> xn = xd;
    const Scalar tol = std::is_same<Scalar, float>::value ? Scalar(1e-6) : Scalar(1e-12);
    for (int it = 0; it < 20; ++it) {
      const Vector2<Scalar> e = distort(xn) - xd;
      if (e.squaredNorm() < tol * tol) {
        xn_out = xn;
        return Status::kOk;
      }
      const Eigen::Matrix<Scalar, 2, 2> J = distort_jacobian(xn);
      const Scalar det = J.determinant();
      if (!(std::abs(det) > Scalar(1e-6))) return Status::kNotConverged;
      xn -= J.inverse() * e;
      if (!all_finite(xn)) return Status::kNotConverged;
    }
    if ((distort(xn) - xd).squaredNorm() < Scalar(100) * tol * tol) {
      xn_out = xn;
      return Status::kOk;
    }
    return Status::kNotConverged;
  }
};

/// Two cameras and their extrinsics (Kalibr camchain: T_cam_imu per camera).
template <typename Scalar>
struct StereoRig {
  PinholeRadtan<Scalar> cam[2];
  Matrix3<Scalar> R_ci[2] = {Matrix3<Scalar>::Identity(), Matrix3<Scalar>::Identity()};
  Vector3<Scalar> t_ci[2] = {Vector3<Scalar>::Zero(), Vector3<Scalar>::Zero()};

  Status validate() const {
    for (int c = 0; c < 2; ++c) {
      const Status s = cam[c].validate();
      if (s != Status::kOk) return s;
      if (!all_finite(R_ci[c]) || !all_finite(t_ci[c])) return Status::kNonFinite;
      const Scalar orth = (R_ci[c] * R_ci[c].transpose() - Matrix3<Scalar>::Identity()).norm();
      if (!(orth < Scalar(1e-3)) || !(R_ci[c].determinant() > Scalar(0))) {
        return Status::kInvalidParameter;
      }
    }
    return Status::kOk;
  }

  /// The D455 mount of d455_like() with EuRoC's lenses: MT9V034 cameras
  /// at 752 x 480 with the intrinsics and strong radtan distortion of the
  /// EuRoC MAV dataset's Kalibr calibration (Burri et al., "The EuRoC micro
  /// aerial vehicle datasets", IJRR 2016; cam0 k1 = -0.283), 110 mm apart.
  /// Noise added to such distorted pixels is stretched by undistortion
  /// towards the image border, unlike d455_like()'s mild lens.
  static StereoRig euroc_lenses(Scalar pitch_down_rad = Scalar(0.35)) {
    StereoRig rig = d455_like(pitch_down_rad);
    const Scalar k[2][8] = {{Scalar(458.654), Scalar(457.296), Scalar(367.215), Scalar(248.375), Scalar(-0.28340811),
                             Scalar(0.07395907), Scalar(0.00019359), Scalar(1.76187114e-05)},
                            {Scalar(457.587), Scalar(456.134), Scalar(379.999), Scalar(255.238), Scalar(-0.28368365),
                             Scalar(0.07451284), Scalar(-0.00010473), Scalar(-3.55590700e-05)}};
    for (int c = 0; c < 2; ++c) {
      PinholeRadtan<Scalar>& cam = rig.cam[c];
      cam.fx = k[c][0];
      cam.fy = k[c][1];
      cam.cx = k[c][2];
      cam.cy = k[c][3];
      cam.k1 = k[c][4];
      cam.k2 = k[c][5];
      cam.p1 = k[c][6];
      cam.p2 = k[c][7];
      cam.width = Scalar(752);
      cam.height = Scalar(480);
    }
    // Camera 1 110 mm to the right of camera 0 (body -y), as EuRoC's pair.
    const Matrix3<Scalar> R_bc = rig.R_ci[0].transpose();
    const Vector3<Scalar> p_b_cam0 = -R_bc * rig.t_ci[0];
    const Vector3<Scalar> p_b_cam1 = p_b_cam0 - Vector3<Scalar>(Scalar(0), Scalar(0.110), Scalar(0));
    rig.t_ci[1] = -R_bc.transpose() * p_b_cam1;
    return rig;
  }

  /// A RealSense D455-class rig (95 mm baseline, ~640x480 at 87 deg HFOV
  /// scaled) looking along body x (forward) and slightly down: camera z =
  /// body x, camera x = -body y, camera y = -body z, pitched down by
  /// `pitch_down_rad`. Camera 1 sits 95 mm to the right (-y body) of camera 0.
  static StereoRig d455_like(Scalar pitch_down_rad = Scalar(0.35)) {
    StereoRig rig;
    for (int c = 0; c < 2; ++c) {
      PinholeRadtan<Scalar>& k = rig.cam[c];
      k.fx = Scalar(382.6) + Scalar(c) * Scalar(0.9);
      k.fy = Scalar(382.1) + Scalar(c) * Scalar(0.7);
      k.cx = Scalar(320.4) - Scalar(c) * Scalar(1.3);
      k.cy = Scalar(238.9) + Scalar(c) * Scalar(0.6);
      k.k1 = Scalar(-0.042);
      k.k2 = Scalar(0.031);
      k.p1 = Scalar(4e-4);
      k.p2 = Scalar(-2e-4);
      k.width = Scalar(640);
      k.height = Scalar(480);
    }
    // R_bc: columns are camera axes in body: x_c = -y_b, y_c = -z_b, z_c = x_b, then pitch.
    Matrix3<Scalar> R_bc0;
    R_bc0 << Scalar(0), Scalar(0), Scalar(1),  //
        Scalar(-1), Scalar(0), Scalar(0),      //
        Scalar(0), Scalar(-1), Scalar(0);
    const Matrix3<Scalar> pitch =
        Eigen::AngleAxis<Scalar>(pitch_down_rad, Vector3<Scalar>::UnitY()).toRotationMatrix();
    const Matrix3<Scalar> R_bc = pitch * R_bc0;
    const Vector3<Scalar> p_b_cam0(Scalar(0.08), Scalar(0.0475), Scalar(0.02));
    const Vector3<Scalar> p_b_cam1(Scalar(0.08), Scalar(-0.0475), Scalar(0.02));
    rig.R_ci[0] = R_bc.transpose();
    rig.R_ci[1] = R_bc.transpose();
    rig.t_ci[0] = -R_bc.transpose() * p_b_cam0;
    rig.t_ci[1] = -R_bc.transpose() * p_b_cam1;
    return rig;
  }
};

}  // namespace pvcoat::estimation
