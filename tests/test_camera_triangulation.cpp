// Camera model and point measurement Jacobians, triangulation, null-space
// projection, the chi-squared gate and the track table.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <map>
#include <memory>
#include <vector>

#include <gtest/gtest.h>

#include "pvcoat/estimation.hpp"
#include "pvcoat/sim.hpp"
#include "support/alloc_counter.hpp"
#include "support/eigen_compare.hpp"
#include "support/msckf_fixtures.hpp"
#include "support/msckf_test_filters.hpp"

namespace pvcoat {
namespace {

using namespace estimation;
using namespace testing::msckf;
using testing::near;
using Mat15 = Eigen::Matrix<double, 15, 15>;

template <typename S>
class CameraTyped : public ::testing::Test {};
using Scalars = ::testing::Types<float, double>;
TYPED_TEST_SUITE(CameraTyped, Scalars);

// ---------------------------------------------------------------- measurement

TYPED_TEST(CameraTyped, PointJacobiansMatchNumericalDerivative) {
  using S = TypeParam;
  sim::Random rng(11);
  const auto rig = StereoRig<double>::d455_like();
  for (int trial = 0; trial < 50; ++trial) {
    const Eigen::Matrix3d R = so3::exp_mat(Eigen::Vector3d(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-3, 3)));
    const Eigen::Vector3d p(rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(0, 2));
    const int c = trial % 2;
    // a point 1..5 m in front of the camera
    const Eigen::Matrix3d R_wc = R * rig.R_ci[c].transpose();
    const Eigen::Vector3d p_wc = p - R_wc * rig.t_ci[c];
    const Eigen::Vector3d pf = p_wc + R_wc * Eigen::Vector3d(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(1, 5));
    PointMeasurement<double> m;
    ASSERT_EQ(predict_point(R, p, rig.R_ci[c], rig.t_ci[c], pf, 0.01, m), Status::kOk);
    Eigen::Matrix<double, 2, 9> J;
    const double h = 1e-6;
    for (int j = 0; j < 9; ++j) {
      Eigen::Matrix<double, 9, 1> d = Eigen::Matrix<double, 9, 1>::Zero();
      d(j) = h;
      auto eval = [&](const Eigen::Matrix<double, 9, 1>& e) {
        PointMeasurement<double> mm;
        predict_point(Eigen::Matrix3d(so3::exp_mat(Eigen::Vector3d(e.head<3>())) * R),
                      Eigen::Vector3d(p + e.segment<3>(3)), rig.R_ci[c], rig.t_ci[c],
                      Eigen::Vector3d(pf + e.tail<3>()), 0.01, mm);
        return mm.z_hat;
      };
      J.col(j) = (eval(d) - eval(-d)) / (2 * h);
    }
    EXPECT_TRUE(near(m.H_clone, J.leftCols<6>(), 1e-7));
    EXPECT_TRUE(near(m.H_point, J.rightCols<3>(), 1e-7));
    // The same Jacobians in Scalar precision (float: ~1e-6 relative of |H| ~ 1).
    PointMeasurement<S> ms;
    ASSERT_EQ(predict_point(Matrix3<S>(R.cast<S>()), Vector3<S>(p.cast<S>()), Matrix3<S>(rig.R_ci[c].cast<S>()),
                            Vector3<S>(rig.t_ci[c].cast<S>()), Vector3<S>(pf.cast<S>()), S(0.01), ms),
              Status::kOk);
    const double tol = std::is_same<S, float>::value ? 1e-4 : 1e-12;
    EXPECT_TRUE(near(ms.H_clone.template cast<double>(), m.H_clone, tol, tol));
  }
}

TEST(PointMeasurement, ExtrinsicJacobianMatchesNumericalDerivative) {
  // Perturb the extrinsic in the measurement model: R_ci = Exp(d) R_ci, t_ci + d.
  sim::Random rng(12);
  const auto rig = StereoRig<double>::d455_like();
  for (int trial = 0; trial < 50; ++trial) {
    const Eigen::Matrix3d R = so3::exp_mat(Eigen::Vector3d(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-3, 3)));
    const Eigen::Vector3d p(rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(0, 2));
    const int c = trial % 2;
    const Eigen::Matrix3d R_ci = so3::exp_mat(Eigen::Vector3d(0.1 * rng.normal_vector<3>())) * rig.R_ci[c];
    const Eigen::Vector3d t_ci = rig.t_ci[c] + 0.05 * rng.normal_vector<3>();
    const Eigen::Matrix3d R_wc = R * R_ci.transpose();
    const Eigen::Vector3d p_wc = p - R_wc * t_ci;
    const Eigen::Vector3d pf = p_wc + R_wc * Eigen::Vector3d(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(1, 5));
    PointMeasurement<double> m, m0;
    ASSERT_EQ(predict_point_extrinsic(R, p, R_ci, t_ci, pf, 0.01, m), Status::kOk);
    ASSERT_EQ(predict_point(R, p, R_ci, t_ci, pf, 0.01, m0), Status::kOk);
    Eigen::Matrix<double, 2, 6> J;
    const double h = 1e-6;
    for (int j = 0; j < 6; ++j) {
      Eigen::Matrix<double, 6, 1> d = Eigen::Matrix<double, 6, 1>::Zero();
      d(j) = h;
      auto eval = [&](const Eigen::Matrix<double, 6, 1>& e) {
        PointMeasurement<double> mm;
        predict_point(R, p, Eigen::Matrix3d(so3::exp_mat(Eigen::Vector3d(e.head<3>())) * R_ci),
                      Eigen::Vector3d(t_ci + e.tail<3>()), pf, 0.01, mm);
        return mm.z_hat;
      };
      J.col(j) = (eval(d) - eval(-d)) / (2 * h);
    }
    // Central differences, |H| ~ 1: O(h^2) + eps/h ~ 1e-10.
    EXPECT_TRUE(near(m.H_extrinsic, J, 1e-7)) << trial;
    // The other outputs are predict_point()'s.
    EXPECT_TRUE(near(m.H_clone, m0.H_clone, 0.0));
    EXPECT_TRUE(near(m.z_hat, m0.z_hat, 0.0));
  }
}

TEST(PointMeasurement, BehindCameraIsRejected) {
  const auto rig = StereoRig<double>::d455_like();
  PointMeasurement<double> m;
  m.depth_m = 42.0;
  // camera 0 looks along body +x: a point at body -x is behind it
  EXPECT_EQ(predict_point(Eigen::Matrix3d(Eigen::Matrix3d::Identity()), Eigen::Vector3d(Eigen::Vector3d::Zero()), rig.R_ci[0], rig.t_ci[0],
                          Eigen::Vector3d(-2, 0, 0), 0.1, m),
            Status::kOutOfRange);
  EXPECT_EQ(m.depth_m, 42.0);
}

TYPED_TEST(CameraTyped, UndistortInvertsDistort) {
  using S = TypeParam;
  const auto cam = StereoRig<S>::d455_like().cam[0];
  sim::Random rng(2);
  for (int k = 0; k < 500; ++k) {
    const Vector2<S> xn(S(rng.uniform(-0.8, 0.8)), S(rng.uniform(-0.6, 0.6)));
    Vector2<S> back;
    ASSERT_EQ(cam.undistort(cam.to_pixel(xn), back), Status::kOk);
    // float: pixel rounding ~ 320 * 6e-8 px -> 1e-6 in normalised units
    EXPECT_TRUE(near(back, xn, std::is_same<S, float>::value ? 2e-5 : 1e-10));
  }
  Vector2<S> out(S(7), S(7));
  EXPECT_EQ(cam.undistort(Vector2<S>(std::numeric_limits<S>::quiet_NaN(), S(1)), out), Status::kNonFinite);
  EXPECT_EQ(out.x(), S(7));
}

TEST(Camera, PixelJacobianMatchesNumericalDerivativeOnAStronglyDistortedLens) {
  // The MSCKF whitens each view with it (msckf/feature_update.hpp); EuRoC's
  // lens (k1 = -0.28) makes it far from K. Central differences, h = 1e-6:
  // truncation ~h^2 |d3 pixel| ~ 1e-9 px per unit, rounding ~1e-16 * 500 / h.
  const auto cam = StereoRig<double>::euroc_lenses().cam[0];
  sim::Random rng(5);
  double stretch_max = 0.0;
  for (int k = 0; k < 200; ++k) {
    const Eigen::Vector2d xn(rng.uniform(-0.7, 0.7), rng.uniform(-0.5, 0.5));
    const Eigen::Matrix2d J = cam.pixel_jacobian(xn);
    Eigen::Matrix2d Jn;
    const double h = 1e-6;
    for (int i = 0; i < 2; ++i) {
      Eigen::Vector2d d = Eigen::Vector2d::Zero();
      d(i) = h;
      Jn.col(i) = (cam.to_pixel(xn + d) - cam.to_pixel(xn - d)) / (2 * h);
    }
    EXPECT_TRUE(near(J, Jn, 1e-4)) << xn.transpose();
    // How much undistortion stretches 1 px of noise there, against the centre's 1 / f.
    stretch_max = std::max(stretch_max, cam.fx / J.jacobiSvd().singularValues().minCoeff());
  }
  EXPECT_GT(stretch_max, 1.3);  // the lens matters: a constant 1 / f model is off by 30 % or more
}

// ---------------------------------------------------------------- triangulation

/// RMS depth error of a stereo pair at depth z over Monte Carlo pixel noise.
double stereo_depth_rms(double z, double baseline, double sigma_px, double f, int n, sim::Random& rng,
                        int* failures) {
  const Eigen::Vector3d p_c0(0.2, -0.1, z);
  double se = 0.0;
  int ok = 0;
  for (int k = 0; k < n; ++k) {
    CameraView<double> v[2];
    for (int c = 0; c < 2; ++c) {
      v[c].R_wc = Eigen::Matrix3d::Identity();
      v[c].p_wc = Eigen::Vector3d(c * baseline, 0, 0);
      const Eigen::Vector3d pc = p_c0 - v[c].p_wc;
      v[c].xn = Eigen::Vector2d(pc.x() / pc.z(), pc.y() / pc.z()) +
                sigma_px / f * Eigen::Vector2d(rng.normal(), rng.normal());
    }
    Eigen::Vector3d p;
    TriangulationOptions<double> opt;
    opt.min_baseline_ratio = 1e-3;
    if (triangulate(v, 2, opt, p) != Status::kOk) {
      ++*failures;
      continue;
    }
    se += (p.z() - z) * (p.z() - z);
    ++ok;
  }
  return std::sqrt(se / ok);
}

TEST(Triangulation, ExactWithoutNoiseAndErrorScalesWithNoiseAndBaseline) {
  sim::Random rng(4);
  int fails = 0;
  EXPECT_LT(stereo_depth_rms(3.0, 0.095, 0.0, 382.0, 1, rng, &fails), 1e-9);
  // First-order stereo depth error: sigma_z = z^2 sigma_x sqrt(2) / (f b)
  // (disparity d = f b / z with two independent pixel errors). 400 draws
  // estimate an RMS to ~ +-5 %; allow 20 % for the second-order bias.
  // (sigma px, baseline m) pairs with disparity noise below ~10 % of the
  // disparity, where the first-order formula holds.
  const double pairs[5][2] = {{0.25, 0.095}, {0.5, 0.095}, {0.5, 0.2}, {1.0, 0.2}, {1.5, 0.4}};
  for (const auto& pr : pairs) {
    const double sigma = pr[0], b = pr[1], z = 3.0, f = 382.0;
    const double pred = z * z * sigma * std::sqrt(2.0) / (f * b);
    const double rms = stereo_depth_rms(z, b, sigma, f, 400, rng, &fails);
    EXPECT_NEAR(rms / pred, 1.0, 0.2) << "sigma " << sigma << " b " << b;
  }
  EXPECT_EQ(fails, 0);
}

TEST(Triangulation, RejectsDegenerateAndBehind) {
  CameraView<double> v[2];
  for (int c = 0; c < 2; ++c) {
    v[c].R_wc = Eigen::Matrix3d::Identity();
    v[c].p_wc = Eigen::Vector3d::Zero();
    v[c].xn = Eigen::Vector2d(0.1, 0.2);
  }
  Eigen::Vector3d p(9, 9, 9);
  EXPECT_NE(triangulate(v, 2, TriangulationOptions<double>{}, p), Status::kOk);  // no baseline
  EXPECT_EQ(triangulate(v, 1, TriangulationOptions<double>{}, p), Status::kDegenerate);
  // rays that meet behind the cameras (diverging bearings)
  v[1].p_wc = Eigen::Vector3d(0.1, 0, 0);
  v[0].xn = Eigen::Vector2d(-0.05, 0);
  v[1].xn = Eigen::Vector2d(0.05, 0);
  EXPECT_NE(triangulate(v, 2, TriangulationOptions<double>{}, p), Status::kOk);
  EXPECT_EQ(p, Eigen::Vector3d(9, 9, 9));
}

// ---------------------------------------------------------------- null space, gate

TEST(NullspaceProjection, ResidualIndependentOfFeaturePositionToFirstOrder) {
  // A feature seen by 5 poses along a line; r(p_f) = z - h(p_f).
  const auto rig = StereoRig<double>::d455_like();
  const Eigen::Vector3d pf_true(4.0, 0.3, 0.5);
  const int n = 5;
  Eigen::Matrix3d R[n];
  Eigen::Vector3d p[n];
  Eigen::Vector2d z[n];
  for (int k = 0; k < n; ++k) {
    R[k] = so3::exp_mat(Eigen::Vector3d(0, 0, 0.02 * k));
    p[k] = Eigen::Vector3d(0.1 * k, 0.05 * k, 0);
    PointMeasurement<double> m;
    predict_point(R[k], p[k], rig.R_ci[0], rig.t_ci[0], pf_true, 0.1, m);
    z[k] = m.z_hat + Eigen::Vector2d(1e-3 * std::sin(k), 1e-3 * std::cos(k));
  }
  auto system = [&](const Eigen::Vector3d& pf, Eigen::MatrixXd& Hf, Eigen::MatrixXd& Hx, Eigen::VectorXd& r) {
    Hf.setZero(2 * n, 3);
    Hx.setZero(2 * n, 6 * n);
    r.setZero(2 * n);
    for (int k = 0; k < n; ++k) {
      PointMeasurement<double> m;
      predict_point(R[k], p[k], rig.R_ci[0], rig.t_ci[0], pf, 0.1, m);
      Hf.middleRows<2>(2 * k) = m.H_point;
      Hx.block<2, 6>(2 * k, 6 * k) = m.H_clone;
      r.segment<2>(2 * k) = z[k] - m.z_hat;
    }
  };
  Eigen::MatrixXd Hf, Hx, Hf2, Hx2;
  Eigen::VectorXd r, r2;
  system(pf_true, Hf, Hx, r);
  const Eigen::MatrixXd Hf0 = Hf;
  const int rows = nullspace_project_in_place(Hf, Hx, r);
  ASSERT_EQ(rows, 2 * n - 3);
  // The rotated H_f is upper triangular: its last rows vanish.
  EXPECT_LT(Hf.bottomRows(2 * n - 3).norm(), 1e-12 * Hf0.norm());
  for (double eps : {1e-3, 1e-4}) {
    const Eigen::Vector3d d = eps * Eigen::Vector3d(1, -2, 0.5).normalized();
    system(pf_true + d, Hf2, Hx2, r2);
    Eigen::VectorXd r_before = r2;
    Eigen::MatrixXd Hx_copy = Hx2, Hf_copy = Hf2;
    // Apply the rotations of the unperturbed system by re-projecting from the
    // same H_f (rotations depend only on H_f): rebuild with the original H_f.
    Eigen::MatrixXd Hf_orig = Hf0;
    Eigen::VectorXd rr = r2;
    Eigen::MatrixXd dummy = Eigen::MatrixXd::Zero(2 * n, 1);
    nullspace_project_in_place(Hf_orig, dummy, rr);
    const Eigen::VectorXd dr_raw = r_before - [&] {
      Eigen::MatrixXd a, b;
      Eigen::VectorXd c;
      system(pf_true, a, b, c);
      return c;
    }();
    const Eigen::VectorXd dr_proj = rr.head(rows) - r.head(rows);
    // Unprojected: |dr| = O(|H_f| eps); projected: O(eps^2) (second order).
    EXPECT_GT(dr_raw.norm(), 0.5 * eps * 0.1);
    EXPECT_LT(dr_proj.norm(), 1e-2 * dr_raw.norm()) << eps;
    (void)Hx_copy;
    (void)Hf_copy;
  }
}

TEST(ChiSquared, TableAndWilsonHilfertyAgreeWithReferenceQuantiles) {
  EXPECT_NEAR(chi2_95<double>(1), 3.841, 1e-3);
  EXPECT_NEAR(chi2_95<double>(10), 18.307, 1e-3);
  // reference values (A&S Table 26.8): 11 -> 19.675, 20 -> 31.410, 30 -> 43.773, 40 -> 55.758
  EXPECT_NEAR(chi2_95<double>(11) / 19.675, 1.0, 1e-3);
  EXPECT_NEAR(chi2_95<double>(20) / 31.410, 1.0, 1e-3);
  EXPECT_NEAR(chi2_95<double>(30) / 43.773, 1.0, 1e-3);
  EXPECT_NEAR(chi2_95<double>(40) / 55.758, 1.0, 1e-3);
  EXPECT_EQ(chi2_95<double>(0), 0.0);
  // Float computes in float (a Cortex-M4F has a single-precision FPU only):
  // a few float roundings of a value near 1, i.e. within 1e-6 relative.
  for (int k = 1; k <= 400; ++k) {
    EXPECT_NEAR(double(chi2_95<float>(k)) / chi2_95<double>(k), 1.0, 1e-6) << k;
  }
}

TEST(TrackTable, MatchesStdMapUnderRandomInsertEraseFind) {
  auto t = std::make_unique<TrackTable<double, 4, 64>>();
  std::map<std::uint64_t, int> ref;
  sim::Random rng(8);
  for (int k = 0; k < 20000; ++k) {
    const std::uint64_t id = rng.next_u64() % 200;
    const int found = t->find(id);
    ASSERT_EQ(found >= 0, ref.count(id) == 1);
    if (found >= 0) {
      ASSERT_EQ(found, ref[id]);
      if (rng.uniform() < 0.5) {
        t->erase(found);
        ref.erase(id);
      }
    } else {
      const int i = t->insert(id);
      if (ref.size() == 64) {
        ASSERT_EQ(i, -1);
      } else {
        ASSERT_GE(i, 0);
        ref[id] = i;
      }
    }
    ASSERT_EQ(t->size(), static_cast<int>(ref.size()));
  }
}

}  // namespace
}  // namespace pvcoat
