// IMU propagation (closed-form mean, transition matrix, noise discretisation,
// composition) and the static initialiser.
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
class ImuPropagationTyped : public ::testing::Test {};
using Scalars = ::testing::Types<float, double>;
TYPED_TEST_SUITE(ImuPropagationTyped, Scalars);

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

TYPED_TEST(ImuPropagationTyped, ConstantAccelerationMatchesClosedForm) {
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

TYPED_TEST(ImuPropagationTyped, StaticInitializerRecoversTiltAndGyroBias) {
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
