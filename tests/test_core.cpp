// Core: SO(3) maps checked against closed forms and numerical derivatives.
#include <cmath>

#include <gtest/gtest.h>

#include "pvcoat/core.hpp"
#include "pvcoat/sim/random.hpp"
#include "support/eigen_compare.hpp"

namespace pvcoat {
namespace {

using testing::near;

template <typename S>
class So3Test : public ::testing::Test {};
using Scalars = ::testing::Types<float, double>;
TYPED_TEST_SUITE(So3Test, Scalars, );

// Per-scalar tolerances: a few hundred ulp of the operations involved.
template <typename S>
double so3_tol() {
  return std::is_same<S, float>::value ? 2e-5 : 1e-12;
}

TYPED_TEST(So3Test, ExpMatchesAngleAxis) {
  using S = TypeParam;
  sim::Random rng(7);
  for (int k = 0; k < 1000; ++k) {
    // angles from 1e-8 to ~pi, covering both branches of the Taylor switch
    const double scale = std::pow(10.0, -8.0 + 8.5 * (k % 17) / 16.0);
    Eigen::Vector3d phi = rng.uniform_vector<3>(-1.0, 1.0);
    phi = phi.normalized() * std::fmin(scale, 3.1);
    const Eigen::Matrix3d R_ref = Eigen::AngleAxisd(phi.norm(), phi.normalized()).toRotationMatrix();
    const Matrix3<S> R = so3::exp_mat(Vector3<S>(phi.cast<S>()));
    EXPECT_TRUE(near(R.template cast<double>(), R_ref, 4 * so3_tol<S>()));
  }
}

TYPED_TEST(So3Test, LogInvertsExpAndTakesShortWay) {
  using S = TypeParam;
  sim::Random rng(11);
  for (int k = 0; k < 1000; ++k) {
    const double angle = (k % 2 == 0) ? 1e-7 * (k + 1) : 3.1 * std::fabs(rng.uniform(-1.0, 1.0));
    const Eigen::Vector3d phi = rng.uniform_vector<3>(-1.0, 1.0).normalized() * angle;
    const Quaternion<S> q = so3::exp_quat(Vector3<S>(phi.cast<S>()));
    EXPECT_TRUE(near(so3::log(q).template cast<double>(), phi, 20 * so3_tol<S>()));
    // -q is the same rotation: log must give the same vector.
    const Quaternion<S> nq(-q.w(), -q.x(), -q.y(), -q.z());
    EXPECT_TRUE(near(so3::log(nq).template cast<double>(), phi, 20 * so3_tol<S>()));
  }
}

TYPED_TEST(So3Test, SkewAndVeeAreInverse) {
  using S = TypeParam;
  const Vector3<S> w(S(0.3), S(-1.2), S(2.5));
  const Vector3<S> v(S(-0.7), S(0.1), S(0.4));
  EXPECT_TRUE(near(so3::skew(w) * v, w.cross(v), so3_tol<S>()));
  EXPECT_TRUE(near(so3::vee(so3::skew(w)), w, so3_tol<S>()));
}

// Right Jacobian against a central difference of Log(Exp(phi)^-1 Exp(phi + d)).
TEST(So3Jacobian, RightJacobianMatchesNumericalDerivative) {
  sim::Random rng(3);
  for (int k = 0; k < 200; ++k) {
    const double angle = (k < 20) ? 1e-6 * k : 3.0 * std::fabs(rng.uniform(-1.0, 1.0));
    const Eigen::Vector3d phi = rng.uniform_vector<3>(-1.0, 1.0).normalized() * angle;
    const Eigen::Quaterniond q0 = so3::exp_quat(phi);
    Eigen::Matrix3d J_num;
    const double h = 1e-6;
    for (int j = 0; j < 3; ++j) {
      const Eigen::Vector3d e = Eigen::Vector3d::Unit(j) * h;
      const Eigen::Vector3d dp = so3::log(Eigen::Quaterniond(q0.conjugate() * so3::exp_quat(Eigen::Vector3d(phi + e))));
      const Eigen::Vector3d dm = so3::log(Eigen::Quaterniond(q0.conjugate() * so3::exp_quat(Eigen::Vector3d(phi - e))));
      J_num.col(j) = (dp - dm) / (2 * h);
    }
    // central difference error O(h^2 |d3|) ~ 1e-12 plus rounding eps/h ~ 1e-10
    EXPECT_TRUE(near(so3::right_jacobian(phi), J_num, 1e-8));
    EXPECT_TRUE(near(so3::right_jacobian_inverse(phi) * so3::right_jacobian(phi),
                     Eigen::Matrix3d::Identity(), 1e-10));
    EXPECT_TRUE(near(so3::left_jacobian(phi), so3::exp_mat(phi) * so3::right_jacobian(phi),
                     1e-10));  // Sola eq. (146): J_l = R J_r
  }
}

TEST(So3Integration, ConstantRateMatchesClosedForm) {
  // omega constant: q(t) = q0 Exp(omega t) exactly.
  const Eigen::Vector3d omega(0.4, -0.9, 1.3);
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  for (int i = 0; i < 1000; ++i) q = so3::integrate_body_rate(q, omega, 1e-3);
  EXPECT_LT(so3::angle_between(q, so3::exp_quat(Eigen::Vector3d(omega * 1.0))), 1e-12);
}

TEST(StatusTest, NamesAreDistinct) {
  EXPECT_STREQ(to_string(Status::kOk), "ok");
  EXPECT_STRNE(to_string(Status::kNonFinite), to_string(Status::kOutOfRange));
  const Result<double> r = Result<double>::failure(Status::kDegenerate);
  EXPECT_FALSE(r.ok());
  EXPECT_EQ(r.value, 0.0);
}

TEST(Finite, DetectsNanAndInf) {
  Eigen::Vector3d v(1, 2, 3);
  EXPECT_TRUE(all_finite(v));
  v(1) = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(all_finite(v));
  v(1) = std::nan("");
  EXPECT_FALSE(all_finite(v));
  EXPECT_FALSE(all_finite(Eigen::Quaterniond(std::nan(""), 0, 0, 0)));
}

}  // namespace
}  // namespace pvcoat
