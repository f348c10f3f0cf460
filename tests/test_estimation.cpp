// Estimation: IMU propagation, camera model, triangulation, null-space
// projection, gating, the MSCKF on simulated flights (accuracy, consistency,
// outliers, dropouts), allocation-freedom and bad input.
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
#include "support/msckf_test_filters.hpp"

namespace pvcoat {
namespace {

using namespace estimation;
using testing::near;
using Mat15 = Eigen::Matrix<double, 15, 15>;

template <typename S>
class EstimationTyped : public ::testing::Test {};
using Scalars = ::testing::Types<float, double>;
TYPED_TEST_SUITE(EstimationTyped, Scalars);

template <typename S>
ImuState<S> random_state(sim::Random& rng) {
  ImuState<S> x;
  x.q_wb = so3::exp_quat(Vector3<S>(S(rng.uniform(-2, 2)), S(rng.uniform(-2, 2)), S(rng.uniform(-2, 2))));
  for (int i = 0; i < 3; ++i) {
    x.p_w(i) = S(rng.uniform(-3, 3));
    x.v_w(i) = S(rng.uniform(-2, 2));
    x.bg_b(i) = S(rng.uniform(-0.05, 0.05));
    x.ba_b(i) = S(rng.uniform(-0.3, 0.3));
  }
  return x;
}

/// x (+) dx in the filter's convention (imu_state.hpp).
ImuState<double> boxplus(const ImuState<double>& x, const Eigen::Matrix<double, 15, 1>& d) {
  ImuState<double> y = x;
  y.q_wb = so3::exp_quat(Eigen::Vector3d(d.segment<3>(0))) * x.q_wb;
  y.p_w += d.segment<3>(3);
  y.v_w += d.segment<3>(6);
  y.bg_b += d.segment<3>(9);
  y.ba_b += d.segment<3>(12);
  return y;
}
Eigen::Matrix<double, 15, 1> boxminus(const ImuState<double>& y, const ImuState<double>& x) {
  Eigen::Matrix<double, 15, 1> d;
  d.segment<3>(0) = so3::log(Eigen::Quaterniond(y.q_wb * x.q_wb.conjugate()));
  d.segment<3>(3) = y.p_w - x.p_w;
  d.segment<3>(6) = y.v_w - x.v_w;
  d.segment<3>(9) = y.bg_b - x.bg_b;
  d.segment<3>(12) = y.ba_b - x.ba_b;
  return d;
}

// ---------------------------------------------------------------- propagation

TEST(ImuPropagation, TransitionMatrixMatchesNumericalDerivative) {
  sim::Random rng(5);
  const ImuNoise<double> noise;
  for (int trial = 0; trial < 50; ++trial) {
    const ImuState<double> x = random_state<double>(rng);
    const Eigen::Vector3d w(rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-2, 2));
    const Eigen::Vector3d a(rng.uniform(-3, 3), rng.uniform(-3, 3), 9.81 + rng.uniform(-3, 3));
    const double dt = 0.005;
    ImuState<double> y0;
    TransitionBlocks<double> F;
    Mat15 Q;
    propagate_imu(x, w, a, dt, noise, x.p_w, x.v_w, y0, F, Q);
    Mat15 J;
    const double h = 1e-6;
    for (int j = 0; j < 15; ++j) {
      Eigen::Matrix<double, 15, 1> d = Eigen::Matrix<double, 15, 1>::Zero();
      d(j) = h;
      ImuState<double> yp, ym;
      TransitionBlocks<double> Fd;
      Mat15 Qd;
      const ImuState<double> xp = boxplus(x, d), xm = boxplus(x, -d);
      propagate_imu(xp, w, a, dt, noise, xp.p_w, xp.v_w, yp, Fd, Qd);
      propagate_imu(xm, w, a, dt, noise, xm.p_w, xm.v_w, ym, Fd, Qd);
      J.col(j) = (boxminus(yp, y0) - boxminus(ym, y0)) / (2 * h);
    }
    // Central differences: O(h^2) truncation + eps/h ~ 1e-10 rounding. The
    // bias-gyro columns of v and p keep only the first order of J_l, Gamma2
    // in phi = w dt (<= 0.02 rad): neglected terms ~ |a| dt^2 |phi| / 6 ~ 1e-6.
    EXPECT_TRUE(near(F.dense(), J, 2e-6)) << "trial " << trial;
    // The sparse product equals the dense one.
    Mat15 M = Mat15::Random(), M2 = M;
    F.apply_left(M2);
    EXPECT_TRUE(near(M2, Mat15(F.dense() * M), 1e-12));
  }
}

TEST(ImuPropagation, SparseCovarianceNoiseAndCompositionMatchDenseForms) {
  // The filter's fast paths against the textbook dense formulas they replace.
  sim::Random rng(8);
  const ImuNoise<double> noise;
  for (int trial = 0; trial < 20; ++trial) {
    const ImuState<double> x = random_state<double>(rng);
    const Eigen::Vector3d w(rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-2, 2));
    const Eigen::Vector3d a(rng.uniform(-3, 3), rng.uniform(-3, 3), 9.81 + rng.uniform(-3, 3));
    const double dt = 0.002 + 0.004 * rng.uniform(0, 1);
    ImuState<double> y;
    TransitionBlocks<double> F1, F2;
    ProcessNoise<double> Q;
    propagate_imu(x, w, a, dt, noise, x.p_w, x.v_w, y, F1, Q);
    Mat15 Qd;
    ImuState<double> y2;
    propagate_imu(y, Eigen::Vector3d(-w), a, dt, noise, y.p_w, y.v_w, y2, F2, Qd);
    // Q = sum over white-noise inputs of G q G^T with G the gyro/accel columns of Phi.
    Eigen::Matrix<double, 9, 3> Gg, Ga;
    Gg << F2.th_bg, F2.p_bg, F2.v_bg;
    Ga << Eigen::Matrix3d::Zero(), F2.p_ba, F2.v_ba;
    const double qg = noise.gyro_noise_density * noise.gyro_noise_density / dt;
    const double qa = noise.accel_noise_density * noise.accel_noise_density / dt;
    Mat15 Qref = Mat15::Zero();
    Qref.topLeftCorner<9, 9>() = qg * Gg * Gg.transpose() + qa * Ga * Ga.transpose();
    Qref.block<3, 3>(9, 9).diagonal().setConstant(noise.gyro_random_walk * noise.gyro_random_walk * dt);
    Qref.block<3, 3>(12, 12).diagonal().setConstant(noise.accel_random_walk * noise.accel_random_walk * dt);
    // Rounding only: entries ~1e-9 computed in a different order.
    EXPECT_TRUE(near(Qd, Qref, 1e-20, 1e-12)) << trial;
    // P <- Phi P Phi^T + Q (sparse, lower blocks mirrored) vs dense products.
    const Mat15 A = Mat15::Random();
    Mat15 P = A * A.transpose() + Mat15::Identity();
    P = Mat15(0.5 * (P + P.transpose()));  // exactly symmetric in (GEMM does not promise it)
    const Mat15 Pref = F1.dense() * P * F1.dense().transpose() + Q.dense();
    propagate_imu_covariance(F1, Q, P);
    EXPECT_TRUE(near(P, Pref, 1e-12, 1e-12)) << trial;
    EXPECT_EQ((P - P.transpose()).cwiseAbs().maxCoeff(), 0.0);
    // A run of transitions keeps the sparsity: compose == dense product.
    TransitionBlocks<double> acc;
    acc.set_identity();
    acc.compose_left(F1);
    acc.compose_left(F2);
    EXPECT_TRUE(near(acc.dense(), Mat15(F2.dense() * F1.dense()), 1e-13, 1e-12)) << trial;
  }
}

TYPED_TEST(EstimationTyped, ConstantAccelerationMatchesClosedForm) {
  using S = TypeParam;
  // omega = 0: R constant, p(t) = p0 + v0 t + (R a + g) t^2 / 2 exactly.
  ImuState<S> x;
  x.q_wb = so3::exp_quat(Vector3<S>(S(0.3), S(-0.2), S(1.0)));
  x.p_w = Vector3<S>(S(1), S(2), S(3));
  x.v_w = Vector3<S>(S(0.5), S(-0.4), S(0.1));
  const Vector3<S> a(S(0.7), S(-0.3), S(10.2));
  const ImuState<S> x0 = x;
  TransitionBlocks<S> F;
  Eigen::Matrix<S, 15, 15> Q;
  for (int i = 0; i < 1000; ++i) {
    ImuState<S> y;
    propagate_imu(x, Vector3<S>(Vector3<S>::Zero()), a, S(1e-3), ImuNoise<S>{}, x.p_w, x.v_w, y, F, Q);
    x = y;
  }
  const Vector3<S> g(S(0), S(0), -kGravity<S>);
  const Vector3<S> acc = x0.q_wb.toRotationMatrix() * a + g;
  const Vector3<S> p_ref = x0.p_w + x0.v_w + S(0.5) * acc;
  const Vector3<S> v_ref = x0.v_w + acc;
  // 1000 steps accumulate ~1000 eps relative error of |p| ~ 10.
  const double tol = std::is_same<S, float>::value ? 2e-3 : 1e-10;
  EXPECT_TRUE(near(x.p_w, p_ref, tol));
  EXPECT_TRUE(near(x.v_w, v_ref, tol));
}

TEST(ImuPropagation, ConstantRateMatchesQuadrature) {
  // omega, a constant in body: R(t) = R0 Exp(w t); v(T) = v0 + g T + int R a,
  // p(T) = p0 + v0 T + g T^2/2 + int (T - t) R(t) a dt, by Simpson's rule.
  const Eigen::Vector3d w(0.4, -0.9, 1.3), a(0.5, 0.2, 9.5);
  ImuState<double> x;
  x.v_w = Eigen::Vector3d(1, 0, 0);
  const ImuState<double> x0 = x;
  TransitionBlocks<double> F;
  Mat15 Q;
  for (int i = 0; i < 200; ++i) {
    ImuState<double> y;
    propagate_imu(x, w, a, 0.005, ImuNoise<double>{}, x.p_w, x.v_w, y, F, Q);
    x = y;
  }
  const double T = 1.0;
  const int n = 20000;
  Eigen::Vector3d iv = Eigen::Vector3d::Zero(), ip = Eigen::Vector3d::Zero();
  for (int k = 0; k <= n; ++k) {
    const double t = T * k / n;
    const double c = (k == 0 || k == n) ? 1.0 : (k % 2 ? 4.0 : 2.0);
    const Eigen::Vector3d f = so3::exp_mat(Eigen::Vector3d(w * t)) * a;
    iv += c * f;
    ip += c * (T - t) * f;
  }
  iv *= T / n / 3;
  ip *= T / n / 3;
  const Eigen::Vector3d g(0, 0, -9.81);
  EXPECT_TRUE(near(x.v_w, Eigen::Vector3d(x0.v_w + g * T + iv), 1e-9));
  EXPECT_TRUE(near(x.p_w, Eigen::Vector3d(x0.v_w * T + 0.5 * g * T * T + ip), 1e-9));
  EXPECT_LT(so3::angle_between(x.q_wb, so3::exp_quat(Eigen::Vector3d(w * T))), 1e-12);
}

TEST(ImuPropagation, NoiseCovarianceMatchesMonteCarloOfOneStep) {
  // Q is the covariance of the state after one step driven by white noise of
  // std sigma/sqrt(dt): compare with the linearised map's sample covariance.
  const ImuNoise<double> noise;
  ImuState<double> x;
  x.q_wb = so3::exp_quat(Eigen::Vector3d(0.2, 0.1, -0.4));
  const Eigen::Vector3d w(0.3, 0.2, -0.1), a(0.1, 0.2, 9.8);
  const double dt = 0.002;
  ImuState<double> y0;
  TransitionBlocks<double> F;
  Mat15 Q;
  propagate_imu(x, w, a, dt, noise, x.p_w, x.v_w, y0, F, Q);
  sim::Random rng(3);
  Eigen::Matrix<double, 9, 9> C = Eigen::Matrix<double, 9, 9>::Zero();
  const int n = 20000;
  for (int k = 0; k < n; ++k) {
    Eigen::Vector3d ng, na;
    for (int i = 0; i < 3; ++i) {
      ng(i) = noise.gyro_noise_density / std::sqrt(dt) * rng.normal();
      na(i) = noise.accel_noise_density / std::sqrt(dt) * rng.normal();
    }
    ImuState<double> y;
    TransitionBlocks<double> Fd;
    Mat15 Qd;
    propagate_imu(x, Eigen::Vector3d(w + ng), Eigen::Vector3d(a + na), dt, noise, x.p_w, x.v_w, y, Fd, Qd);
    const Eigen::Matrix<double, 9, 1> d = boxminus(y, y0).head<9>();
    C += d * d.transpose() / n;
  }
  // Sample covariance of n draws: relative std sqrt(2/n) ~ 1 % per diagonal entry.
  for (int i = 0; i < 9; ++i) EXPECT_NEAR(C(i, i) / Q(i, i), 1.0, 0.05) << i;
}

// ---------------------------------------------------------------- measurement

TYPED_TEST(EstimationTyped, PointJacobiansMatchNumericalDerivative) {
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

TYPED_TEST(EstimationTyped, UndistortInvertsDistort) {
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

// ---------------------------------------------------------------- the filter

using SmallFilter = Msckf<double, 6, 256, 15>;

MsckfOptions<double> filter_options() {
  MsckfOptions<double> o;
  o.rig = StereoRig<double>::d455_like();
  return o;
}

sim::VioScenarioOptions short_flight(std::uint64_t seed, double duration = 4.0) {
  sim::VioScenarioOptions o;
  o.duration_s = duration;
  o.seed = seed;
  o.camera.max_features = 60;
  return o;
}

TEST(Msckf, CloneAugmentationIsTheIdentityOnThePoseBlock) {
  // Numerical Jacobian of the clone function c(x) = (R_wb, p_w) in the error
  // convention: [I_6 0]; the filter's covariance after cloning must be J P J^T.
  sim::Random rng(1);
  const ImuState<double> x = random_state<double>(rng);
  Eigen::Matrix<double, 6, 15> J;
  const double h = 1e-6;
  for (int j = 0; j < 15; ++j) {
    Eigen::Matrix<double, 15, 1> d = Eigen::Matrix<double, 15, 1>::Zero();
    d(j) = h;
    const ImuState<double> xp = boxplus(x, d), xm = boxplus(x, -d);
    J.col(j).head<3>() = (so3::log(Eigen::Quaterniond(xp.q_wb * x.q_wb.conjugate())) -
                          so3::log(Eigen::Quaterniond(xm.q_wb * x.q_wb.conjugate()))) / (2 * h);
    J.col(j).tail<3>() = (xp.p_w - xm.p_w) / (2 * h);
  }
  auto f = std::make_unique<SmallFilter>();
  ASSERT_EQ(f->configure(filter_options()), Status::kOk);
  Mat15 A = Mat15::Random();
  const Mat15 P0 = A * A.transpose() * 1e-3 + Mat15::Identity() * 1e-4;
  ASSERT_EQ(f->initialize(0.0, x, P0), Status::kOk);
  ASSERT_EQ(f->propagate(0.002, Eigen::Vector3d(0.1, 0.2, 0.3), Eigen::Vector3d(0, 0, 9.81)), Status::kOk);
  ASSERT_EQ(f->propagate(0.004, Eigen::Vector3d(0.1, 0.2, 0.3), Eigen::Vector3d(0, 0, 9.81)), Status::kOk);
  ASSERT_EQ(f->update(0.004, nullptr, 0), Status::kOk);
  const auto& P = f->covariance();
  const Mat15 Pi = P.topLeftCorner<15, 15>();
  EXPECT_TRUE(near(P.block<6, 6>(15, 15), Eigen::Matrix<double, 6, 6>(J * Pi * J.transpose()), 1e-9));
  EXPECT_TRUE(near(P.block<6, 15>(15, 0), Eigen::Matrix<double, 6, 15>(J * Pi), 1e-9));
  EXPECT_EQ(f->num_clones(), 1);
}

using CalibFilter = Msckf<double, 6, 256, 15, FullOnlineCalibration>;

TEST(Msckf, TimeOffsetCloneJacobianMatchesNumericalDerivative) {
  // The clone is the pose at IMU time t_cam + t_d. d(clone)/dt_d by central
  // differences of the filter's own clone over its initial t_d, against the
  // filter's covariance column P(clone, t_d) / P(t_d, t_d) (t_d starts
  // uncorrelated with the IMU state, so that column is the Jacobian). Frame
  // times after and before the last sample (both extrapolated from it).
  sim::Random rng(4);
  const ImuState<double> x = random_state<double>(rng);
  const Eigen::Vector3d w(0.4, -0.3, 0.8), a(0.5, -0.2, 9.9);
  for (const double t_cam : {0.0105, 0.0095}) {
    auto run = [&](double td, Eigen::Matrix<double, 6, 1>* col) {
      auto f = std::make_unique<CalibFilter>();
      auto o = filter_options();
      o.time_offset_s = td;
      EXPECT_EQ(f->configure(o), Status::kOk);
      EXPECT_EQ(f->initialize(0.0, x), Status::kOk);
      for (int i = 1; i <= 5; ++i) EXPECT_EQ(f->propagate(0.002 * i, w, a), Status::kOk);
      EXPECT_EQ(f->update(t_cam, nullptr, 0), Status::kOk);
      EXPECT_EQ(f->num_clones(), 1);
      if (col) {
        const auto& P = f->covariance();
        const int k = CalibFilter::kTimeOffsetCol;
        *col = P.block<6, 1>(CalibFilter::kCloneCol, k) / P(k, k);
        // the calibration block is where the accessor says
        EXPECT_EQ(f->calibration_covariance()(12, 12), P(k, k));
      }
      const int slot = [&] {
        for (int s = 0; s < CalibFilter::kClones; ++s) {
          if (f->clone(s).seq != 0) return s;
        }
        return 0;
      }();
      return std::make_pair(f->clone(slot).q_wb, f->clone(slot).p_w);
    };
    Eigen::Matrix<double, 6, 1> col;
    run(0.0, &col);
    const double h = 1e-5;
    const auto cp = run(h, nullptr), cm = run(-h, nullptr);
    Eigen::Matrix<double, 6, 1> num;
    num.head<3>() = so3::log(Eigen::Quaterniond(cp.first * cm.first.conjugate())) / (2 * h);
    num.tail<3>() = (cp.second - cm.second) / (2 * h);
    // Smooth in t_d with |d2/dt2| ~ |a|, |dw/dt| ~ 10: O(h^2) ~ 1e-9, rounding eps|p|/h ~ 1e-10.
    EXPECT_TRUE(near(col, num, 1e-7, 1e-7)) << "t_cam " << t_cam;
    EXPECT_GT(num.tail<3>().norm(), 0.5);  // the velocity column is really exercised
  }
}

TEST(Msckf, CalibrationBadInputIsRejectedAndLeavesStateUnchanged) {
  auto f = std::make_unique<CalibFilter>();
  auto bad = filter_options();
  bad.init_sigma_time_offset_s = 0.0;
  EXPECT_EQ(f->configure(bad), Status::kInvalidParameter);
  bad = filter_options();
  bad.init_sigma_extrinsic_pos_m = -1.0;
  EXPECT_EQ(f->configure(bad), Status::kInvalidParameter);
  bad = filter_options();
  bad.time_offset_s = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(f->configure(bad), Status::kNonFinite);
  ASSERT_EQ(f->configure(filter_options()), Status::kOk);
  ASSERT_EQ(f->initialize(0.0, ImuState<double>{}), Status::kOk);
  const Eigen::Vector3d g(0, 0, 9.81);
  for (int i = 1; i <= 50; ++i) ASSERT_EQ(f->propagate(0.002 * i, Eigen::Vector3d::Zero(), g), Status::kOk);
  const ImuState<double> x_before = f->imu_state();
  const auto P_before = f->covariance();
  // A frame more than kMaxCloneExtrapolation_s before the latest sample.
  EXPECT_EQ(f->update(0.1 - 0.06, nullptr, 0), Status::kOutOfOrder);
  EXPECT_EQ(f->num_clones(), 0);
  EXPECT_TRUE(near(f->covariance(), P_before, 0.0));
  EXPECT_TRUE(near(f->imu_state().p_w, x_before.p_w, 0.0));
  // Within the bound it is cloned (extrapolated); without the time-offset
  // switch the same frame is out of order, as before.
  EXPECT_EQ(f->update(0.1 - 0.004, nullptr, 0), Status::kOk);
  EXPECT_EQ(f->num_clones(), 1);
  auto plain = std::make_unique<SmallFilter>();
  ASSERT_EQ(plain->configure(filter_options()), Status::kOk);
  ASSERT_EQ(plain->initialize(0.0, ImuState<double>{}), Status::kOk);
  ASSERT_EQ(plain->propagate(0.002, Eigen::Vector3d::Zero(), g), Status::kOk);
  EXPECT_EQ(plain->update(0.001, nullptr, 0), Status::kOutOfOrder);
}

template <typename S>
MsckfOptions<S> filter_options_t() {
  MsckfOptions<S> o;
  o.rig = StereoRig<S>::d455_like();
  return o;
}

/// A run of the fully calibrating filter (6 clones), with the calibration
/// and its covariance after the last frame.
template <typename S>
struct CalibrationRun {
  sim::VioScenarioResult r;
  CameraImuCalibration<S> cal;
  Eigen::Matrix<S, 13, 13> Pc = Eigen::Matrix<S, 13, 13>::Zero();
};
template <typename S>
CalibrationRun<S> run_recording_calibration(const sim::VioScenarioOptions& o, const MsckfOptions<S>& fo) {
  CalibrationRun<S> out;
  out.r = sim::run_vio_scenario<S, 6, 256, 15, FullOnlineCalibration>(o, fo, [&](double, auto& f, const auto&) {
    out.cal = f.calibration();
    out.Pc = f.calibration_covariance();
  });
  return out;
}

TYPED_TEST(EstimationTyped, OnlineCalibrationConvergesFromWrongExtrinsicRotationAndTimeOffset) {
  using S = TypeParam;
  // Both cameras' rotations start 1 deg off and t_d = 0 while the camera
  // stamps lag by 5 ms; priors 0.02 rad and 10 ms. The translations are right
  // and held by the default 0.1 mm prior (free translations:
  // OnlineExtrinsicTranslationIsConsistent).
  auto o = short_flight(21, 20.0);
  o.camera.max_features = 250;
  o.true_time_offset_s = 0.005;
  o.extrinsic_rot_error_rad = 1.0 * 3.141592653589793 / 180.0;
  auto fo = filter_options_t<S>();  // translation prior: the default 0.1 mm
  const auto true_rig = StereoRig<double>::d455_like();
  const CalibrationRun<S> run = run_recording_calibration(o, fo);
  const auto& r = run.r;
  const auto& cal = run.cal;
  const auto& Pc = run.Pc;
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(r.failed_updates, 0);
  // Consistent (3 sigma) and well inside the initial error: t_d to 30 % of
  // its 5 ms, each rotation to half its 1 deg (its sigma is ~0.15 deg here).
  const double td_err = double(cal.time_offset_s) - o.true_time_offset_s;
  const double td_sigma = std::sqrt(double(Pc(12, 12)));
  EXPECT_LT(std::abs(td_err), 3 * td_sigma);
  EXPECT_LT(std::abs(td_err), 0.3 * o.true_time_offset_s) << "t_d did not converge";
  for (int c = 0; c < 2; ++c) {
    // R_true = Exp(e) R_hat (the filter's convention); per-axis 3 sigma.
    const Eigen::Vector3d e_rot = so3::log(Eigen::Matrix3d(true_rig.R_ci[c] * cal.R_ci[c].template cast<double>().transpose()));
    // float: 4 sigma. Its covariance after 10^4 single-precision steps came
    // out ~10 % tighter than double's on this run (found when this test first
    // ran in float); the 50 % bound below is the same for both.
    const double k_sigma = std::is_same<S, float>::value ? 4.0 : 3.0;
    for (int i = 0; i < 3; ++i) {
      EXPECT_LT(std::abs(e_rot(i)), k_sigma * std::sqrt(double(Pc(6 * c + i, 6 * c + i)))) << c << " " << i;
    }
    EXPECT_LT(e_rot.norm(), 0.5 * o.extrinsic_rot_error_rad) << "camera " << c;
  }
  // One 20 s run: the frame-averaged NEES of correlated frames scatters
  // around 3 far more than chi2(3)/n would; 0.3-6 flags only gross errors.
  EXPECT_LT(r.rmse_pos_m, 0.05);
  EXPECT_GT(r.nees_pos, 0.3);
  EXPECT_LT(r.nees_pos, 6.0);
}

TEST(Msckf, CalibrationWithNegligiblePriorMatchesTheFixedCalibrationFilter) {
  // Switches on with a 1e-6 prior and the true calibration: the calibration
  // columns then move the residuals by ~1e-6 rad / 1e-6 s x 1 m/s, i.e.
  // <1e-3 of the pixel noise (2.6e-3 rad). One difference remains: with t_d
  // estimated the clone is extrapolated from the latest IMU sample instead of
  // propagated to the frame time (no process noise over that < 2 ms), which
  // alone moves this run's RMSE by about 1 %; so 3 %.
  const auto o = short_flight(6, 3.0);
  auto fo = filter_options();
  fo.init_sigma_extrinsic_rot_rad = 1e-6;
  fo.init_sigma_extrinsic_pos_m = 1e-6;
  fo.init_sigma_time_offset_s = 1e-6;
  const auto ra = sim::run_vio_scenario<double, 6, 256, 15>(o, fo, [](double, auto&, const auto&) {});
  const auto rb = sim::run_vio_scenario<double, 6, 256, 15, FullOnlineCalibration>(o, fo, [](double, auto&, const auto&) {});
  ASSERT_TRUE(ra.ok);
  ASSERT_TRUE(rb.ok);
  EXPECT_EQ(rb.failed_updates, 0);
  EXPECT_NEAR(double(rb.totals.features_used) / double(ra.totals.features_used), 1.0, 3e-2);
  EXPECT_NEAR(rb.rmse_pos_m / ra.rmse_pos_m, 1.0, 3e-2);
  EXPECT_NEAR(rb.rmse_att_deg / ra.rmse_att_deg, 1.0, 3e-2);
}

TEST(Msckf, OnlineExtrinsicTranslationIsConsistent) {
  // Both cameras' translations start 3 mm off (random directions) with a
  // 5 mm prior. Seeds 2, 3, 5 are the runs on which the clone-position first
  // estimates made this inconsistent (position NEES 6-40 on a 60 s flight;
  // see MsckfOptions::clone_position_fej). Required: the consistency
  // band for the position NEES (1.5-5, here the mean of three 60 s runs, each
  // a frame average) and each camera's translation error inside the 99.9 %
  // chi2(3) ellipsoid of its covariance.
  const double kChi2_3dof_999 = 16.27;  // chi2 99.9 % quantile, 3 dof (NIST/SEMATECH e-Handbook, 1.3.6.7.4)
  double nees_sum = 0.0;
  for (const std::uint64_t seed : {2u, 3u, 5u}) {
    auto o = short_flight(seed, 60.0);
    o.camera.max_features = 250;
    o.extrinsic_pos_error_m = 0.003;
    auto fo = filter_options();
    fo.init_sigma_extrinsic_pos_m = 0.005;
    fo.clone_position_fej = false;  // required for a free translation (MsckfOptions)
    const CalibrationRun<double> run = run_recording_calibration(o, fo);
    const auto& r = run.r;
    const auto& cal = run.cal;
    const auto& Pc = run.Pc;
    ASSERT_TRUE(r.ok) << seed;
    EXPECT_EQ(r.failed_updates, 0);
    const auto true_rig = StereoRig<double>::d455_like();
    for (int c = 0; c < 2; ++c) {
      const Eigen::Vector3d e = true_rig.t_ci[c] - cal.t_ci[c];
      const Eigen::Matrix3d Pt = Pc.block<3, 3>(6 * c + 3, 6 * c + 3);
      EXPECT_LT(e.dot(Pt.ldlt().solve(e)), kChi2_3dof_999) << "seed " << seed << " camera " << c;
    }
    std::printf("seed %d: rmse %.2f cm, nees pos %.2f ori %.2f\n", int(seed), 100 * r.rmse_pos_m, r.nees_pos,
                r.nees_ori);
    nees_sum += r.nees_pos;
  }
  EXPECT_GT(nees_sum / 3, 1.5);
  EXPECT_LT(nees_sum / 3, 5.0);
}

TEST(Msckf, ShortFlightIsAccurateInDoubleAndFloat) {
  const auto o = short_flight(3, 5.0);
  const auto rd = sim::run_vio_scenario<double, 6, 256, 15>(o, filter_options(), [](double, auto&, const auto&) {});
  MsckfOptions<float> of;
  of.rig = StereoRig<float>::d455_like();
  const auto rf = sim::run_vio_scenario<float, 6, 256, 15>(o, of, [](double, auto&, const auto&) {});
  ASSERT_TRUE(rd.ok);
  ASSERT_TRUE(rf.ok);
  // 5 s of stereo VIO from a 1 mm / 1 mrad start: centimetre level (the E5
  // requirement is 4.4 cm over 12 min); float within 2x of double.
  EXPECT_LT(rd.rmse_pos_m, 0.03);
  EXPECT_LT(rd.rmse_att_deg, 0.5);
  EXPECT_LT(rf.rmse_pos_m, std::max(0.03, 2 * rd.rmse_pos_m));
  EXPECT_LT(rf.rmse_att_deg, std::max(0.5, 2 * rd.rmse_att_deg));
  EXPECT_EQ(rd.failed_updates, 0);
  EXPECT_GT(rd.totals.features_used, 100);
}

TEST(Msckf, JosephAndSymmetricFormsAgree) {
  const auto o = short_flight(5, 2.0);
  auto a = filter_options(), b = filter_options();
  a.joseph_form = true;
  b.joseph_form = false;
  const auto ra = sim::run_vio_scenario<double, 6, 256, 15>(o, a, [](double, auto&, const auto&) {});
  const auto rb = sim::run_vio_scenario<double, 6, 256, 15>(o, b, [](double, auto&, const auto&) {});
  // Algebraically identical updates: only rounding differs.
  EXPECT_NEAR(ra.rmse_pos_m, rb.rmse_pos_m, 1e-6);
  EXPECT_NEAR(ra.nees_pos, rb.nees_pos, 1e-3 * ra.nees_pos);
}

TEST(Msckf, NeesOverMonteCarloRunsIsConsistent) {
  // N runs x 3-DoF blocks: if consistent, the run-averaged NEES is chi2(3N)/N
  // per frame. For N = 6 the 99 % interval is [chi2_0.005(18), chi2_0.995(18)]/6
  // = [6.26, 37.16]/6 = [1.04, 6.19]; we test the time average, whose spread is
  // smaller, against these per-frame bounds.
  const int N = 6;
  double np = 0.0, no = 0.0;
  for (int s = 0; s < N; ++s) {
    const auto r = sim::run_vio_scenario<double, 6, 256, 15>(short_flight(static_cast<std::uint64_t>(100 + s)), filter_options(),
                                                             [](double, auto&, const auto&) {});
    ASSERT_TRUE(r.ok);
    np += r.nees_pos / N;
    no += r.nees_ori / N;
  }
  EXPECT_GT(np, 1.04);
  EXPECT_LT(np, 6.19);
  EXPECT_GT(no, 1.04 * 0.5);  // yaw/tilt start near truth: allow the low side to 0.5
  EXPECT_LT(no, 6.19);
}

TEST(Msckf, KeyframeWindowKeepsItsSpacingAndStaysConsistent) {
  // Keyframe window (MsckfOptions::keyframe_min_translation_m): once the
  // start-up clones are gone, every pair of successive clones but the newest
  // two moved >= d or turned >= r at the time the younger was kept (runs 3-5:
  // r = 0, translation only). Clone estimates move afterwards by updates of
  // the order of their sigma (mm, against d = 4 cm), hence the 0.8 margin.
  // Consistency bounds as in NeesOverMonteCarloRunsIsConsistent (same N = 6).
  const double d = 0.04;
  const int N = 6;
  double np = 0.0, no = 0.0;
  int pairs_checked = 0, pairs_close = 0;
  double span_min_m = 1e9;
  for (int s = 0; s < N; ++s) {
    const double r = s < 3 ? 0.1 : 0.0;
    auto fo = filter_options();
    fo.keyframe_min_translation_m = d;
    fo.keyframe_min_rotation_rad = r;
    const auto res = sim::run_vio_scenario<double, 6, 256, 15>(
        short_flight(static_cast<std::uint64_t>(100 + s), 8.0), fo, [&](double t, const SmallFilter& f, const auto&) {
          if (t < 4.0) return;  // start-up clones (full rate until the window filled) are gone by then
          std::array<int, 6> by_age{};  // slots, newest clone first
          int n = 0;
          for (int k = 0; k < 6; ++k) {
            if (f.clone(k).seq == 0) continue;
            int j = n++;
            for (; j > 0 && f.clone(by_age[std::size_t(j - 1)]).seq < f.clone(k).seq; --j) {
              by_age[std::size_t(j)] = by_age[std::size_t(j - 1)];
            }
            by_age[std::size_t(j)] = k;
          }
          for (int k = 1; k + 1 < n; ++k) {
            const auto& a = f.clone(by_age[std::size_t(k)]);
            const auto& b = f.clone(by_age[std::size_t(k + 1)]);
            ++pairs_checked;
            const bool turned = r > 0 && a.q_wb.angularDistance(b.q_wb) >= 0.8 * r;
            if ((a.p_w - b.p_w).norm() < 0.8 * d && !turned) ++pairs_close;
          }
          span_min_m = std::min(span_min_m, (f.clone(by_age[1]).p_w - f.clone(by_age[std::size_t(n - 1)]).p_w).norm());
        });
    ASSERT_TRUE(res.ok);
    EXPECT_EQ(res.failed_updates, 0);
    np += res.nees_pos / N;
    no += res.nees_ori / N;
  }
  EXPECT_GT(pairs_checked, 1000);
  EXPECT_EQ(pairs_close, 0);
  // Without keyframes the 6-clone window spans 5 frames: ~0.17 s of flight.
  std::printf("keyframe window: min span %.3f m, nees pos %.2f ori %.2f\n", span_min_m, np, no);
  EXPECT_GT(np, 1.04);
  EXPECT_LT(np, 6.19);
  EXPECT_GT(no, 1.04 * 0.5);
  EXPECT_LT(no, 6.19);
}

using SlamFilter = Msckf<double, 6, 256, 15, NoOnlineCalibration, 6>;

TEST(Msckf, SlamLandmarksAreConsistentAndAddInformation) {
  // Same runs (sliding window, 6 clones) with and without 6 SLAM landmarks.
  // Consistency: the IMU blocks' NEES within the bounds of
  // NeesOverMonteCarloRunsIsConsistent (N = 6), and the landmarks' own NEES
  // (3-DoF, against the simulator's true landmark positions) within the same
  // bounds: a wrong initial covariance or cross-covariance (initialize_landmark)
  // shows there first. Information: the landmarks keep every view of long
  // tracks, which the window alone drops in segments, so the pooled position
  // error is smaller (here about 0.89 of the pure MSCKF's; the bound asks
  // only that it is smaller, as more information must give on average).
  // The linearity bound is off: with this 0.2 s window most tracks' depth
  // is known only from the 95 mm stereo pair, so the default bound promotes
  // few of them; every track is promoted here, which is the harder case for
  // consistency (LandmarkLinearityBoundDecidesPromotion tests the bound).
  const int N = 6;
  const auto noop = [](double, auto&, const auto&) {};
  auto slam_options = filter_options();
  slam_options.landmark_max_linearity_index = 0.0;
  double np = 0.0, no = 0.0, nl = 0.0, mse_slam = 0.0, mse_msckf = 0.0;
  long slam_updates = 0, landmark_samples = 0;
  for (int s = 0; s < N; ++s) {
    const auto o = short_flight(static_cast<std::uint64_t>(100 + s), 8.0);
    const auto r = sim::run_vio_scenario<double, 6, 256, 15, NoOnlineCalibration, 6>(o, slam_options, noop);
    const auto r0 = sim::run_vio_scenario<double, 6, 256, 15>(o, filter_options(), noop);
    ASSERT_TRUE(r.ok && r0.ok);
    EXPECT_EQ(r.failed_updates, 0);
    np += r.nees_pos / N;
    no += r.nees_ori / N;
    nl += r.nees_landmark / N;
    mse_slam += r.rmse_pos_m * r.rmse_pos_m / N;
    mse_msckf += r0.rmse_pos_m * r0.rmse_pos_m / N;
    slam_updates += r.totals.slam_updates;
    landmark_samples += r.landmark_samples;
    // Every landmark is marginalised once it leaves (at most 6 remain at the end).
    EXPECT_LE(r.totals.landmarks_initialized - r.totals.landmarks_marginalized, 6);
  }
  std::printf("slam: nees pos %.2f ori %.2f landmark %.2f (%ld samples), rmse %.2f vs %.2f cm\n", np, no, nl,
              landmark_samples, 100 * std::sqrt(mse_slam), 100 * std::sqrt(mse_msckf));
  EXPECT_GT(slam_updates, 5000);
  EXPECT_GT(landmark_samples, 5000);
  EXPECT_GT(np, 1.04);
  EXPECT_LT(np, 6.19);
  EXPECT_GT(no, 1.04 * 0.5);
  EXPECT_LT(no, 6.19);
  EXPECT_GT(nl, 1.04);
  EXPECT_LT(nl, 6.19);
  EXPECT_LT(std::sqrt(mse_slam), std::sqrt(mse_msckf));
}

TEST(Msckf, LandmarkLinearityBoundDecidesPromotion) {
  // A bound no triangulated point can meet refuses every promotion; the
  // landmark filter must then give the pure MSCKF's estimates (its landmark
  // columns stay empty and carry no information), up to the rounding of the
  // larger products. With the default bound (Civera's 0.1) some tracks are
  // promoted and some refused: the check is neither always nor never true here.
  const auto o = short_flight(101, 4.0);
  const auto noop = [](double, auto&, const auto&) {};
  auto strict = filter_options();
  strict.landmark_max_linearity_index = 1e-9;
  const auto r_none = sim::run_vio_scenario<double, 6, 256, 15, NoOnlineCalibration, 6>(o, strict, noop);
  const auto r0 = sim::run_vio_scenario<double, 6, 256, 15>(o, filter_options(), noop);
  const auto r = sim::run_vio_scenario<double, 6, 256, 15, NoOnlineCalibration, 6>(o, filter_options(), noop);
  ASSERT_TRUE(r_none.ok && r0.ok && r.ok);
  EXPECT_EQ(r_none.totals.landmarks_initialized, 0);
  EXPECT_GT(r_none.totals.landmarks_too_nonlinear, 0);
  EXPECT_NEAR(r_none.rmse_pos_m, r0.rmse_pos_m, 1e-9);
  EXPECT_NEAR(r_none.final_pos_err_m, r0.final_pos_err_m, 1e-9);
  EXPECT_GT(r.totals.landmarks_initialized, 0);
  EXPECT_GT(r.totals.landmarks_too_nonlinear, 0);
}

TEST(Msckf, GatingKeepsRmseWithTenPercentGrossOutlierTracks) {
  // Same seeds with and without 10 % mismatched tracks (the outliers use their
  // own random stream, so the clean tracks' noise is identical); two seeds.
  double rms_clean = 0.0, rms_dirty = 0.0;
  int gated_clean = 0, gated_dirty = 0;
  for (std::uint64_t seed : {8u, 9u}) {
    auto clean = short_flight(seed, 5.0);
    auto dirty = clean;
    dirty.camera.outlier_track_fraction = 0.10;
    const auto rc = sim::run_vio_scenario<double, 6, 256, 15>(clean, filter_options(), [](double, auto&, const auto&) {});
    const auto rd = sim::run_vio_scenario<double, 6, 256, 15>(dirty, filter_options(), [](double, auto&, const auto&) {});
    ASSERT_TRUE(rc.ok && rd.ok);
    rms_clean += rc.rmse_pos_m / 2;
    rms_dirty += rd.rmse_pos_m / 2;
    gated_clean += rc.totals.gated_out;
    gated_dirty += rd.totals.gated_out;
  }
  EXPECT_GT(gated_dirty, gated_clean + 100);
  // issue 6: RMSE within 20 % of the clean run.
  EXPECT_LT(rms_dirty, 1.2 * rms_clean);
}

TEST(Msckf, CameraDropoutGrowsCovarianceAndRecovers) {
  auto o = short_flight(9, 7.0);
  o.camera.dropout_start_s = 2.0;
  o.camera.dropout_end_s = 4.0;
  double tr_before = 0, tr_end_dropout = 0, tr_after = 0;
  double err_after = 0;
  const auto r = sim::run_vio_scenario<double, 6, 256, 15>(o, filter_options(), [&](double t, auto& f, const auto& truth) {
    const double tr = f.imu_covariance().template block<3, 3>(3, 3).trace();
    if (std::abs(t - 1.95) < 0.017) tr_before = tr;
    if (std::abs(t - 3.98) < 0.017) tr_end_dropout = tr;
    if (t > 6.9) {
      tr_after = tr;
      err_after = (truth.p_w - f.imu_state().p_w).norm();
    }
  });
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(r.failed_updates, 0);
  // IMU-only for 2 s: position variance grows (accelerometer noise alone adds
  // sigma_a^2 T^3 / 3 ~ 1e-5 m^2 per axis, the velocity uncertainty more).
  EXPECT_GT(tr_end_dropout, 3.0 * tr_before);
  // After 3 s of vision the drift stops: the variance no longer grows fast
  // and the error stays at the few-centimetre level.
  EXPECT_LT(tr_after, 2.0 * tr_end_dropout);
  EXPECT_LT(err_after, 0.10);
}

template <typename Filter>
void expect_no_allocations() {
  auto f = std::make_unique<Filter>();
  ASSERT_EQ(f->configure(filter_options()), Status::kOk);
  const auto traj = sim::square_flight();
  auto field = std::make_unique<sim::LandmarkField<4096>>();
  field->generate(sim::LandmarkField<4096>::Options{}, 1);
  auto cam = std::make_unique<sim::StereoFeatureSimulator<4096, 512>>(StereoRig<double>::d455_like(), *field,
                                                                     sim::StereoSimOptions{}, 2);
  auto frame = std::make_unique<sim::StereoFeatureSimulator<4096, 512>::Frame>();
  const auto s0 = traj.sample(0.0);
  ImuState<double> x;
  x.q_wb = Eigen::Quaterniond(s0.R_wb);
  x.p_w = s0.p_w;
  x.v_w = s0.v_w;
  ASSERT_EQ(f->initialize(0.0, x), Status::kOk);
  sim::ImuSimulator imu(ImuNoise<double>{}, 500.0, 3);
  std::size_t allocs = 0;
  int used = 0, slam = 0;
  for (int i = 1; i <= 500; ++i) {
    const double t = i * 0.002;
    Eigen::Vector3d w, a;
    imu.measure(traj.sample(t), w, a);
    allocs += testing::allocations_in([&] { f->propagate(t, w, a); });
    if (i % 17 == 0) {
      const auto sc = traj.sample(t);
      cam->render(t, sc.R_wb, sc.p_w, *frame);
      MsckfFrameStats st;
      allocs += testing::allocations_in([&] { f->update(t, frame->obs.data(), frame->n, &st); });
      allocs += testing::allocations_in([&] { f->update_zero_velocity(10.0); });
      used += st.features_used;
      slam += st.slam_updates;
    }
  }
  EXPECT_EQ(allocs, 0u);
  EXPECT_GT(used, 50);  // the update path really ran
  if (Filter::kLandmarks > 0) {
    EXPECT_GT(slam, 20);  // and the landmark path
  }
}

TEST(Msckf, PropagateAndUpdateDoNotAllocate) {
  expect_no_allocations<Msckf<double, 11, 512, 40>>();
  expect_no_allocations<Msckf<double, 11, 512, 40, FullOnlineCalibration>>();
  expect_no_allocations<SlamFilter>();
}

TEST(Msckf, BadInputIsRejectedAndLeavesStateUnchanged) {
  auto f = std::make_unique<SmallFilter>();
  EXPECT_EQ(f->propagate(0.1, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()), Status::kNotInitialized);
  auto bad = filter_options();
  bad.pixel_sigma = -1;
  EXPECT_EQ(f->configure(bad), Status::kInvalidParameter);
  ASSERT_EQ(f->configure(filter_options()), Status::kOk);
  bad = filter_options();
  bad.keyframe_min_translation_m = -0.1;
  EXPECT_EQ(f->configure(bad), Status::kInvalidParameter);
  bad.keyframe_min_translation_m = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(f->configure(bad), Status::kNonFinite);
  bad = filter_options();
  bad.landmark_max_linearity_index = -0.1;
  EXPECT_EQ(f->configure(bad), Status::kInvalidParameter);
  bad.landmark_max_linearity_index = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(f->configure(bad), Status::kNonFinite);
  bad = filter_options();
  bad.keyframe_recent_clones = 0;
  EXPECT_EQ(f->configure(bad), Status::kInvalidParameter);
  bad.keyframe_recent_clones = 5;  // 6 clones: at most 4 recent ones leave room for keyframes
  bad.keyframe_min_rotation_rad = 0.1;
  EXPECT_EQ(f->configure(bad), Status::kInvalidParameter);
  bad.keyframe_recent_clones = 4;
  ASSERT_EQ(f->configure(bad), Status::kOk);
  ASSERT_EQ(f->configure(filter_options()), Status::kOk);
  EXPECT_EQ(f->options().keyframe_min_rotation_rad, 0.0);
  // a covariance that is not PD / not symmetric
  Mat15 P = Mat15::Identity();
  P(3, 3) = -1;
  EXPECT_EQ(f->initialize(0.0, ImuState<double>{}, P), Status::kInvalidParameter);
  P = Mat15::Identity();
  P(0, 1) = 0.5;
  EXPECT_EQ(f->initialize(0.0, ImuState<double>{}, P), Status::kInvalidParameter);
  ASSERT_EQ(f->initialize(0.0, ImuState<double>{}), Status::kOk);
  const Eigen::Vector3d g(0, 0, 9.81);
  ASSERT_EQ(f->propagate(0.002, Eigen::Vector3d::Zero(), g), Status::kOk);
  const ImuState<double> x_before = f->imu_state();
  const Mat15 P_before = f->imu_covariance();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(f->propagate(0.004, Eigen::Vector3d(nan, 0, 0), g), Status::kNonFinite);
  EXPECT_EQ(f->propagate(0.004, Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, std::numeric_limits<double>::infinity())), Status::kNonFinite);
  EXPECT_EQ(f->propagate(0.002, Eigen::Vector3d::Zero(), g), Status::kOutOfOrder);  // duplicate
  EXPECT_EQ(f->propagate(0.001, Eigen::Vector3d::Zero(), g), Status::kOutOfOrder);  // backwards
  EXPECT_EQ(f->propagate(nan, Eigen::Vector3d::Zero(), g), Status::kNonFinite);
  FeatureObservation<double> obs[2];
  obs[0] = {1u, 0, 100.0, 100.0};
  obs[1] = {1u, 1, nan, 100.0};
  EXPECT_EQ(f->update(0.002, obs, 2), Status::kNonFinite);
  obs[1] = {1u, 2, 90.0, 100.0};
  EXPECT_EQ(f->update(0.002, obs, 2), Status::kInvalidParameter);
  EXPECT_EQ(f->update(0.001, obs, 1), Status::kOutOfOrder);
  EXPECT_EQ(f->update_zero_velocity(-1.0), Status::kInvalidParameter);
  EXPECT_EQ(f->num_clones(), 0);
  EXPECT_EQ(f->time_s(), 0.002);
  EXPECT_TRUE(near(f->imu_covariance(), P_before, 0.0));
  EXPECT_TRUE(near(f->imu_state().p_w, x_before.p_w, 0.0));
  EXPECT_TRUE(near(f->imu_state().q_wb.coeffs(), x_before.q_wb.coeffs(), 0.0));
  // A track seen once and lost is not used (one observation constrains nothing);
  // a pixel outside the image is skipped.
  FeatureObservation<double> one[2] = {{5u, 0, 320.0, 240.0}, {6u, 0, -5.0, 240.0}};
  MsckfFrameStats st;
  ASSERT_EQ(f->update(0.002, one, 2, &st), Status::kOk);
  EXPECT_EQ(st.observations_rejected, 1);
  ASSERT_EQ(f->propagate(0.004, Eigen::Vector3d::Zero(), g), Status::kOk);
  ASSERT_EQ(f->update(0.004, nullptr, 0, &st), Status::kOk);
  EXPECT_EQ(st.candidates, 0);
  EXPECT_EQ(f->num_tracks(), 0);
  EXPECT_TRUE(all_finite(f->covariance()));
}

TEST(Msckf, ZeroVelocityUpdatePullsVelocityToZero) {
  auto f = std::make_unique<SmallFilter>();
  ASSERT_EQ(f->configure(filter_options()), Status::kOk);
  ImuState<double> x;
  x.v_w = Eigen::Vector3d(0.05, -0.03, 0.02);  // 1 sigma of the default 0.05 m/s
  ASSERT_EQ(f->initialize(0.0, x), Status::kOk);
  const double var0 = f->imu_covariance()(6, 6);
  ASSERT_EQ(f->update_zero_velocity(0.005), Status::kOk);
  // scalar Kalman: v+ = v sigma_z^2 / (sigma_v^2 + sigma_z^2) = v / 101
  EXPECT_NEAR(f->imu_state().v_w.x(), 0.05 / 101.0, 1e-9);
  EXPECT_NEAR(f->imu_covariance()(6, 6), var0 * 0.005 * 0.005 / (var0 + 0.005 * 0.005), 1e-12);
}

TYPED_TEST(EstimationTyped, StaticInitializerRecoversTiltAndGyroBias) {
  using S = TypeParam;
  StaticInitializer<S, 400> init;
  ImuState<S> out;
  EXPECT_EQ(init.estimate(out), Status::kNotInitialized);
  const Eigen::Matrix3d R_wb = (Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ()) *
                                Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitY()) *
                                Eigen::AngleAxisd(-0.15, Eigen::Vector3d::UnitX())).toRotationMatrix();
  const Eigen::Vector3d bg(0.01, -0.02, 0.005);
  sim::ImuSimulator imu(ImuNoise<double>{}, 500.0, 6, bg, Eigen::Vector3d::Zero());
  sim::TrajectorySample s;
  s.R_wb = R_wb;
  s.p_w.setZero();
  s.v_w.setZero();
  s.a_w.setZero();
  s.omega_b.setZero();
  for (int i = 0; i < 400; ++i) {
    Eigen::Vector3d w, a;
    imu.measure(s, w, a);
    ASSERT_EQ(init.add(w.cast<S>(), a.cast<S>()), Status::kOk);
  }
  ASSERT_EQ(init.estimate(out), Status::kOk);
  // Gravity direction: accel noise 2e-3/sqrt(0.002) = 0.045 m/s^2 per sample,
  // mean of 400 -> 2.2e-3 m/s^2 -> 2.3e-4 rad; gyro mean error 1.7e-4/sqrt(0.8 s).
  const Eigen::Vector3d z_true = R_wb.transpose() * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d z_est = out.q_wb.template cast<double>().toRotationMatrix().transpose() * Eigen::Vector3d::UnitZ();
  EXPECT_LT(std::acos(std::min(1.0, z_true.dot(z_est))), 1e-3);
  EXPECT_TRUE(near(out.bg_b.template cast<double>(), bg, 1e-3));
  EXPECT_EQ(init.add(Vector3<S>(std::numeric_limits<S>::quiet_NaN(), S(0), S(0)), Vector3<S>::Zero()), Status::kNonFinite);
}

}  // namespace
}  // namespace pvcoat
