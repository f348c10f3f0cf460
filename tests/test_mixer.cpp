// Mixer: exact inverse of eq. (1)-(2) when feasible; saturation priority
// (yaw, then thrust, then roll/pitch) checked against its definition.
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "pvcoat/allocation.hpp"
#include "support/alloc_counter.hpp"
#include "support/eigen_compare.hpp"

namespace pvcoat {
namespace {

using allocation::Mixer;
using allocation::MixerOutput;
using testing::near;

template <typename S>
class MixerTyped : public ::testing::Test {};
using Scalars = ::testing::Types<float, double>;
TYPED_TEST_SUITE(MixerTyped, Scalars);

TYPED_TEST(MixerTyped, InverseOfAllocationWhenFeasible) {
  using S = TypeParam;
  const model::QuadrotorParams<S> p;
  const Mixer<S> mixer;
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double fmax = static_cast<double>(p.max_rotor_thrust_n());
  // float: wrench entries ~30 N, relative eps 1.2e-7 through two 4x4 products
  const double tol = std::is_same<S, float>::value ? 2e-5 : 1e-12;
  for (int k = 0; k < 10000; ++k) {
    // draw feasible rotor forces, map forward, ask the mixer to recover them
    const Eigen::Vector4d F(u(rng) * fmax, u(rng) * fmax, u(rng) * fmax, u(rng) * fmax);
    const Eigen::Vector4d w = model::allocation_matrix(p).template cast<double>() * F;
    MixerOutput<S> out;
    ASSERT_EQ(mixer.mix(S(w(0)), Vector3<S>(w.tail<3>().cast<S>()), out), Status::kOk);
    EXPECT_EQ(out.saturation, allocation::kSaturationNone);
    EXPECT_TRUE(near(out.force_n.template cast<double>(), F, tol * fmax, 0.0));
    EXPECT_TRUE(near(out.achieved_wrench.template cast<double>(), w, tol * 40, 0.0));
    // F = k_f w^2 (paper Sec. IV)
    EXPECT_TRUE(near((p.k_f * out.omega_rad_s.array().square()).matrix().template cast<double>(),
                     out.force_n.template cast<double>(), tol * fmax));
  }
}

struct Demand {
  double T;
  Eigen::Vector3d tau;
};

class MixerSaturation : public ::testing::Test {
 protected:
  model::QuadrotorParams<double> p;
  Mixer<double> mixer;
  double a = p.moment_arm_m();
  double c = p.k_m / p.k_f;
  double fmax = p.max_rotor_thrust_n();
  MixerOutput<double> mix(double T, const Eigen::Vector3d& tau) {
    MixerOutput<double> out;
    EXPECT_EQ(mixer.mix(T, tau, out), Status::kOk);
    return out;
  }
};

TEST_F(MixerSaturation, YawGivesWayFirst) {
  // Hover thrust with a yaw demand far beyond what 4 rotors can do.
  const double T = p.mass_kg * kGravity<double>;
  const Eigen::Vector3d tau(0.05, -0.03, 1.0);
  const auto out = mix(T, tau);
  EXPECT_EQ(out.saturation, allocation::kSaturationYaw);
  EXPECT_NEAR(out.achieved_wrench(0), T, 1e-9);
  EXPECT_NEAR(out.achieved_wrench(1), tau(0), 1e-12);
  EXPECT_NEAR(out.achieved_wrench(2), tau(1), 1e-12);
  EXPECT_GT(out.achieved_wrench(3), 0.0);  // same sign, reduced
  EXPECT_LT(out.achieved_wrench(3), tau(2));
  // and yaw is the largest possible: some rotor sits on a limit
  const double to_limit = std::fmin(out.force_n.minCoeff(), fmax - out.force_n.maxCoeff());
  EXPECT_LT(to_limit, 1e-9);
}

TEST_F(MixerSaturation, ThrustGivesWayBeforeRollPitch) {
  // Near-maximum thrust plus a roll torque: roll is kept, thrust drops.
  const double T = 3.9 * fmax;
  const Eigen::Vector3d tau(0.3, 0.0, 0.2);
  const auto out = mix(T, tau);
  EXPECT_TRUE(out.saturation & allocation::kSaturationThrust);
  EXPECT_FALSE(out.saturation & allocation::kSaturationRollPitch);
  EXPECT_NEAR(out.achieved_wrench(1), tau(0), 1e-12);
  EXPECT_NEAR(out.achieved_wrench(2), tau(1), 1e-12);
  // roll 0.3 N m needs a force spread 0.3 / (2 a) per side: the closest
  // thrust that fits is 4 fmax - 2 * (0.3 / (2 a)) ... derived from F <= fmax
  const double spread = tau(0) / (4 * a);  // +-spread on each rotor
  EXPECT_NEAR(out.achieved_wrench(0), 4 * (fmax - spread), 1e-9);
  // yaw had no room left once thrust was at the limit set by roll
  EXPECT_TRUE(out.saturation & allocation::kSaturationYaw);
  EXPECT_NEAR(out.achieved_wrench(3), 0.0, 1e-12);
}

TEST_F(MixerSaturation, RollPitchScaledKeepingDirection) {
  const double T = 2.0 * fmax;
  const Eigen::Vector3d tau(3.0, -2.0, 0.1);  // far beyond a * fmax ~ 0.85 N m
  const auto out = mix(T, tau);
  EXPECT_TRUE(out.saturation & allocation::kSaturationRollPitch);
  const Eigen::Vector2d got = out.achieved_wrench.segment<2>(1);
  EXPECT_NEAR(got.normalized().dot(tau.head<2>().normalized()), 1.0, 1e-12);
  EXPECT_LT(got.norm(), tau.head<2>().norm());
  EXPECT_GE(out.force_n.minCoeff(), 0.0);
  EXPECT_LE(out.force_n.maxCoeff(), fmax);
}

TEST_F(MixerSaturation, RandomDemandsRespectPriorityAndLimits) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Eigen::Matrix4d Ainv = model::allocation_matrix_inverse(p);
  for (int k = 0; k < 20000; ++k) {
    const double T = (u(rng) * 0.7 + 0.5) * 4 * fmax;  // also negative and > 4 fmax
    const Eigen::Vector3d tau(u(rng) * 1.2, u(rng) * 1.2, u(rng) * 0.4);
    const auto out = mix(T, tau);
    // limits always hold, speeds included
    ASSERT_GE(out.force_n.minCoeff(), 0.0);
    ASSERT_LE(out.force_n.maxCoeff(), fmax);
    ASSERT_LE(out.omega_rad_s.maxCoeff(), p.omega_max_rad_s);
    ASSERT_GE(out.omega_rad_s.minCoeff(), p.omega_min_rad_s);
    const Eigen::Vector4d& w = out.achieved_wrench;
    // an axis without its flag is delivered exactly
    if (!(out.saturation & allocation::kSaturationRollPitch)) {
      EXPECT_NEAR(w(1), tau(0), 1e-9);
      EXPECT_NEAR(w(2), tau(1), 1e-9);
    } else {  // scaled, not rotated
      EXPECT_NEAR(w(1) * tau(1) - w(2) * tau(0), 0.0, 1e-9);
    }
    if (!(out.saturation & allocation::kSaturationThrust)) {
      EXPECT_NEAR(w(0), T, 1e-9);
    }
    if (!(out.saturation & allocation::kSaturationYaw)) {
      EXPECT_NEAR(w(3), tau(2), 1e-9);
    }
    // priority: if yaw was kept (no yaw flag), neither thrust nor roll/pitch
    // had to give way for it; if yaw was cut, the result is maximal: a little
    // more yaw would leave the force box.
    if (out.saturation & allocation::kSaturationYaw) {
      const Eigen::Vector4d more = out.force_n + Ainv.col(3) * (tau(2) * 1e-6);
      EXPECT_TRUE(more.minCoeff() < -1e-12 || more.maxCoeff() > fmax + 1e-12 ||
                  std::abs(tau(2)) < 1e-9);
    }
    // yaw never costs thrust: the thrust error is at most that of the same
    // demand without yaw (yaw may help thrust, never the reverse)
    MixerOutput<double> no_yaw;
    ASSERT_EQ(mixer.mix(T, Eigen::Vector3d(tau(0), tau(1), 0.0), no_yaw), Status::kOk);
    EXPECT_LE(std::abs(w(0) - T), std::abs(no_yaw.achieved_wrench(0) - T) + 1e-9);
    // thrust is the closest feasible: delta was minimal over every yaw
    // fraction, so with the delivered yaw a nearer thrust leaves the box
    if (out.saturation & allocation::kSaturationThrust) {
      const double step = (T > w(0) ? 1e-6 : -1e-6);
      const Eigen::Vector4d nearer = out.force_n.array() + step / 4;
      const bool infeasible = nearer.minCoeff() < -1e-12 || nearer.maxCoeff() > fmax + 1e-12;
      EXPECT_TRUE(infeasible);
    }
  }
}

TEST_F(MixerSaturation, NonFiniteDemandRejectedOutputUntouched) {
  MixerOutput<double> out;
  out.force_n.setConstant(7.0);
  EXPECT_EQ(mixer.mix(std::nan(""), Eigen::Vector3d::Zero(), out), Status::kNonFinite);
  EXPECT_EQ(mixer.mix(10.0, Eigen::Vector3d(0, std::numeric_limits<double>::infinity(), 0), out),
            Status::kNonFinite);
  EXPECT_EQ(out.force_n, Eigen::Vector4d::Constant(7.0));
  model::QuadrotorParams<double> bad;
  bad.k_f = -1.0;
  EXPECT_EQ(mixer.configure(bad), Status::kInvalidParameter);
  EXPECT_EQ(mixer.max_force_n(), fmax);
}

TEST_F(MixerSaturation, MixDoesNotAllocate) {
  MixerOutput<double> out;
  const std::size_t n = testing::allocations_in([&] {
    for (int i = 0; i < 100; ++i) (void)mixer.mix(20.0 + i, Eigen::Vector3d(0.5, -0.2, 0.3), out);
  });
  EXPECT_EQ(n, 0u);
}

}  // namespace
}  // namespace pvcoat
