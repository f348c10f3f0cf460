// pvcoat/estimation/triangulation.hpp — a 3-D point from its normalised
// observations in known camera poses.
//
// 1. Linear initialisation: the point closest (least squares) to all bearing
//    rays, sum_j (I - b_j b_j^T) (p - c_j) = 0 (Hartley & Zisserman, "Multiple
//    View Geometry", 2nd ed., Sec. 12.2, midpoint generalised to n views).
// 2. Gauss-Newton with Levenberg damping on the anchored inverse depth
//    (alpha, beta, rho) of the first view (Mourikis & Roumeliotis ICRA 2007,
//    eqs. 27-37; Civera et al., T-RO 2008): in view j,
//    h_j = R_ja (alpha, beta, 1)^T + rho t_ja,  z_j = h_j.xy / h_j.z.
// Checks (each a Status, nothing written on failure): conditioning of the
// linear system, depth range in every view, baseline-to-depth ratio and the
// final Gauss-Newton Hessian's conditioning.
#pragma once

#include <cmath>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>

#include "pvcoat/core/finite.hpp"
#include "pvcoat/core/status.hpp"
#include "pvcoat/core/types.hpp"

namespace pvcoat::estimation {

template <typename Scalar>
struct TriangulationOptions {
  Scalar min_depth_m = Scalar(0.1);
  Scalar max_depth_m = Scalar(60);
  /// Largest camera-centre separation divided by depth must exceed this
  /// (0.01 ~ 0.6 deg of parallax).
  Scalar min_baseline_ratio = Scalar(0.01);
  /// Smallest/largest eigenvalue of the normal matrices must exceed this.
  Scalar min_condition = std::is_same<Scalar, float>::value ? Scalar(1e-6) : Scalar(1e-9);
  int max_iterations = 5;
};

/// One view of the point: camera pose in world (p_w = R_wc p_c + p_wc) and the
/// undistorted normalised observation.
template <typename Scalar>
struct CameraView {
  Matrix3<Scalar> R_wc;
  Vector3<Scalar> p_wc;
  Vector2<Scalar> xn;
};

template <typename Scalar>
inline Status triangulate(const CameraView<Scalar>* views, int n,
                          const TriangulationOptions<Scalar>& opt, Vector3<Scalar>& p_w_out) {
  if (n < 2) return Status::kDegenerate;
  // --- linear initialisation
  Matrix3<Scalar> A = Matrix3<Scalar>::Zero();
  Vector3<Scalar> b = Vector3<Scalar>::Zero();
  Scalar max_sep = Scalar(0);
  for (int j = 0; j < n; ++j) {
    const CameraView<Scalar>& v = views[j];
    if (!all_finite(v.xn)) return Status::kNonFinite;
    const Vector3<Scalar> bearing = (v.R_wc * Vector3<Scalar>(v.xn.x(), v.xn.y(), Scalar(1))).normalized();
    const Matrix3<Scalar> M = Matrix3<Scalar>::Identity() - bearing * bearing.transpose();
    A += M;
    b += M * v.p_wc;
    max_sep = std::fmax(max_sep, (v.p_wc - views[0].p_wc).norm());
  }
  Eigen::SelfAdjointEigenSolver<Matrix3<Scalar>> es;
  es.computeDirect(A);
  const Scalar lmax = es.eigenvalues()(2);
  if (!(lmax > Scalar(0)) || !(es.eigenvalues()(0) > opt.min_condition * lmax)) {
    return Status::kDegenerate;
  }
  const Vector3<Scalar> p0 = A.ldlt().solve(b);
  if (!all_finite(p0)) return Status::kDegenerate;

  // --- anchored inverse depth in view 0
  const Matrix3<Scalar> R_aw = views[0].R_wc.transpose();
  const Vector3<Scalar> p_a = R_aw * (p0 - views[0].p_wc);
  if (!(p_a.z() > opt.min_depth_m)) return Status::kOutOfRange;
  Vector3<Scalar> x(p_a.x() / p_a.z(), p_a.y() / p_a.z(), Scalar(1) / p_a.z());

  auto cost_and_normal = [&](const Vector3<Scalar>& xi, Matrix3<Scalar>* H, Vector3<Scalar>* g,
                             Scalar* cost) -> bool {
    Scalar c = Scalar(0);
    if (H) H->setZero();
    if (g) g->setZero();
    const Vector3<Scalar> m(xi.x(), xi.y(), Scalar(1));
    for (int j = 0; j < n; ++j) {
      const Matrix3<Scalar> R_ja = views[j].R_wc.transpose() * views[0].R_wc;
      const Vector3<Scalar> t_ja = views[j].R_wc.transpose() * (views[0].p_wc - views[j].p_wc);
      const Vector3<Scalar> h = R_ja * m + xi.z() * t_ja;
      if (!(h.z() > Scalar(0))) return false;
      const Vector2<Scalar> z(h.x() / h.z(), h.y() / h.z());
      const Vector2<Scalar> e = z - views[j].xn;
      c += e.squaredNorm();
      if (H) {
        Eigen::Matrix<Scalar, 2, 3> dz_dh;
        dz_dh << Scalar(1) / h.z(), Scalar(0), -z.x() / h.z(),  //
            Scalar(0), Scalar(1) / h.z(), -z.y() / h.z();
        Matrix3<Scalar> dh_dx;
        dh_dx.col(0) = R_ja.col(0);
        dh_dx.col(1) = R_ja.col(1);
        dh_dx.col(2) = t_ja;
        const Eigen::Matrix<Scalar, 2, 3> J = dz_dh * dh_dx;
        H->noalias() += J.transpose() * J;
        g->noalias() += J.transpose() * e;
      }
    }
    *cost = c;
    return true;
  };

  Scalar lambda = Scalar(1e-3);
  Scalar cost = Scalar(0);
  Matrix3<Scalar> H;
  Vector3<Scalar> g;
  if (!cost_and_normal(x, &H, &g, &cost)) return Status::kOutOfRange;
  const Scalar tol = std::is_same<Scalar, float>::value ? Scalar(1e-6) : Scalar(1e-10);
  for (int it = 0; it < opt.max_iterations; ++it) {
    Matrix3<Scalar> Hd = H;
    Hd.diagonal() *= (Scalar(1) + lambda);
    const Vector3<Scalar> dx = -Hd.ldlt().solve(g);
    if (!all_finite(dx)) return Status::kNotConverged;
    Scalar cost_new = Scalar(0);
    const Vector3<Scalar> x_new = x + dx;
    if (x_new.z() > Scalar(0) && cost_and_normal(x_new, nullptr, nullptr, &cost_new) &&
        cost_new <= cost) {
      x = x_new;
      lambda = std::fmax(lambda * Scalar(0.1), Scalar(1e-8));
      if (!cost_and_normal(x, &H, &g, &cost)) return Status::kOutOfRange;
      if (dx.norm() < tol * (Scalar(1) + x.norm())) break;
    } else {
      lambda *= Scalar(10);
      if (lambda > Scalar(1e6)) break;
    }
  }
  es.computeDirect(H);
  if (!(es.eigenvalues()(2) > Scalar(0)) ||
      !(es.eigenvalues()(0) > opt.min_condition * es.eigenvalues()(2))) {
    return Status::kDegenerate;
  }
  if (!(x.z() > Scalar(0))) return Status::kOutOfRange;
  const Scalar depth = Scalar(1) / x.z();
  if (!(depth > opt.min_depth_m) || !(depth < opt.max_depth_m)) return Status::kOutOfRange;
  const Vector3<Scalar> p_w =
      views[0].R_wc * (Vector3<Scalar>(x.x(), x.y(), Scalar(1)) * depth) + views[0].p_wc;
  if (!all_finite(p_w)) return Status::kNonFinite;
  for (int j = 0; j < n; ++j) {
    const Scalar zj = (views[j].R_wc.transpose() * (p_w - views[j].p_wc)).z();
    if (!(zj > opt.min_depth_m)) return Status::kOutOfRange;
  }
  if (!(max_sep > opt.min_baseline_ratio * depth)) return Status::kDegenerate;
  p_w_out = p_w;
  return Status::kOk;
}

}  // namespace pvcoat::estimation
