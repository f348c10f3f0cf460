// Mixer: exact inverse of eq. (1)-(2) when feasible; saturation priority
// (yaw, then thrust, then roll/pitch) checked against its definition.
#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "pvcoat/allocation.hpp"
#include "pvcoat/sim/random.hpp"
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
  sim::Random rng(42);
  const double fmax = static_cast<double>(p.max_rotor_thrust_n());
  // float: wrench entries ~30 N, relative eps 1.2e-7 through two 4x4 products
  const double tol = std::is_same<S, float>::value ? 2e-5 : 1e-12;
  for (int k = 0; k < 10000; ++k) {
    // draw feasible rotor forces, map forward, ask the mixer to recover them
    const Eigen::Vector4d F = rng.uniform_vector<4>(0.0, 1.0) * fmax;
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
  sim::Random rng(5);
  const Eigen::Matrix4d Ainv = model::allocation_matrix_inverse(p);
  for (int k = 0; k < 20000; ++k) {
    const double T = (rng.uniform(-1.0, 1.0) * 0.7 + 0.5) * 4 * fmax;  // also negative and > 4 fmax
    const Eigen::Vector3d tau = rng.uniform_vector<3>(-1.0, 1.0).cwiseProduct(Eigen::Vector3d(1.2, 1.2, 0.4));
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

// Issue 20, item 9: a finite demand far outside what the rotors can deliver is
// saturated like any other infeasible demand: finite forces, the right flags.
TYPED_TEST(MixerTyped, HugeFiniteRollTorqueSaturatesToFullRollAtTheRequestedSide) {
  using S = TypeParam;
  const model::QuadrotorParams<S> p;
  const Mixer<S> mixer;
  const S fmax = p.max_rotor_thrust_n();
  MixerOutput<S> out;
  // float: 2e38 N m overflows A^-1 tau; double: the same at 1e307 with a = 0.12.
  const S huge = std::is_same<S, float>::value ? S(2e38) : S(1e307);
  ASSERT_EQ(mixer.mix(S(15), Vector3<S>(huge, S(0), S(0)), out), Status::kOk);
  ASSERT_TRUE(out.force_n.allFinite());
  ASSERT_TRUE(out.omega_rad_s.allFinite());
  // +tau_x wants rotors 2, 3 (left, y > 0) up and 0, 1 down (eq. (2) roll row):
  // scaled to the full range and shifted into it, that is (0, 0, F_max, F_max).
  const double tol = std::is_same<S, float>::value ? 1e-5 : 1e-12;
  EXPECT_TRUE(near(out.force_n.template cast<double>(),
                   Eigen::Vector4d(0, 0, double(fmax), double(fmax)), tol * double(fmax), 0.0));
  EXPECT_TRUE((out.saturation & allocation::kSaturationRollPitch) != 0);
  EXPECT_TRUE((out.saturation & allocation::kSaturationThrust) != 0);
}

TYPED_TEST(MixerTyped, HugeFiniteYawTorqueGetsTheLargestFeasibleYaw) {
  using S = TypeParam;
  const model::QuadrotorParams<S> p;
  const Mixer<S> mixer;
  const S fmax = p.max_rotor_thrust_n();
  MixerOutput<S> out;
  const S huge = std::is_same<S, float>::value ? S(3e37) : S(1e307);
  ASSERT_EQ(mixer.mix(S(15), Vector3<S>(S(0), S(0), huge), out), Status::kOk);
  ASSERT_TRUE(out.force_n.allFinite());
  ASSERT_TRUE(out.omega_rad_s.allFinite());
  // T = 15 N is feasible (3.75 N a rotor); +yaw raises rotors 0, 2 until they
  // reach F_max, the others drop by the same amount (thrust kept).
  const double hi = double(fmax), lo = 7.5 - double(fmax);
  const double tol = std::is_same<S, float>::value ? 1e-5 : 1e-12;
  EXPECT_TRUE(near(out.force_n.template cast<double>(), Eigen::Vector4d(hi, lo, hi, lo),
                   tol * double(fmax), 0.0));
  EXPECT_EQ(out.saturation, allocation::kSaturationYaw);
}

TYPED_TEST(MixerTyped, HugeThrustDoesNotRoundRollAwayWithoutTheFlag) {
  using S = TypeParam;
  const model::QuadrotorParams<S> p;
  const Mixer<S> mixer;
  const S fmax = p.max_rotor_thrust_n();
  const S a = p.moment_arm_m();
  // A roll torque the rotors can deliver at full thrust: a force difference of
  // F_max / 2 between the left and right pairs, tau_x = 4 a (F_max / 4).
  const S tau_x = a * fmax;
  MixerOutput<S> out;
  ASSERT_EQ(mixer.mix(S(1e5) * fmax, Vector3<S>(tau_x, S(0), S(0)), out), Status::kOk);
  // Thrust saturates high; the roll torque is delivered in full (the left pair at
  // F_max, the right pair F_max / 2 below), so no roll/pitch flag and the
  // achieved roll torque equals the demand.
  EXPECT_EQ(out.saturation, allocation::kSaturationThrust);
  const double tol = std::is_same<S, float>::value ? 1e-5 : 1e-12;
  EXPECT_NEAR(double(out.achieved_wrench(1)), double(tau_x), tol * double(fmax));
  EXPECT_NEAR(double(out.force_n(2)), double(fmax), tol * double(fmax));
  EXPECT_NEAR(double(out.force_n(0)), double(fmax) / 2, tol * double(fmax));
}

TYPED_TEST(MixerTyped, SpeedsFromNonFiniteForcesAreRejectedAndTheOutputKept) {
  using S = TypeParam;
  const model::QuadrotorParams<S> p;
  const Mixer<S> mixer;
  Vector4<S> w = Vector4<S>::Constant(S(500));
  for (const S bad : {std::numeric_limits<S>::quiet_NaN(), std::numeric_limits<S>::infinity(),
                      -std::numeric_limits<S>::infinity()}) {
    Vector4<S> f = Vector4<S>::Constant(S(3));
    f(1) = bad;
    EXPECT_EQ(mixer.speeds_from_forces(f, w), Status::kNonFinite);
    EXPECT_EQ(w, Vector4<S>::Constant(S(500)));
  }
  // Finite forces: w = sqrt(F / k_f) (paper Sec. IV), clamped to the speed range.
  ASSERT_EQ(mixer.speeds_from_forces(Vector4<S>(S(3), S(-1), S(1e30), S(0)), w), Status::kOk);
  const double tol = std::is_same<S, float>::value ? 1e-6 : 1e-14;
  EXPECT_NEAR(double(w(0)), std::sqrt(3.0 / double(p.k_f)), tol * double(p.omega_max_rad_s));
  EXPECT_EQ(w(1), p.omega_min_rad_s);
  EXPECT_EQ(w(2), p.omega_max_rad_s);
  EXPECT_EQ(w(3), p.omega_min_rad_s);
}

TEST(MixerParameters, ValidateRejectsParametersOutsidePhysicalRanges) {
  // Each of these passed `> 0` and finite but made the mixer produce NaN or
  // infinite forces (F_max = k_f w_max^2 = inf, k_m / k_f overflowing 1/c^2).
  model::QuadrotorParams<double> p;
  p.omega_max_rad_s = 1e200;
  EXPECT_EQ(p.validate(), Status::kInvalidParameter);
  p = {};
  p.arm_length_m = 3.4e38;
  EXPECT_EQ(p.validate(), Status::kInvalidParameter);
  p = {};
  p.mass_kg = 1e-308;
  EXPECT_EQ(p.validate(), Status::kInvalidParameter);
  model::QuadrotorParams<float> q;
  q.k_m = 3.4e38f;
  EXPECT_EQ(q.validate(), Status::kInvalidParameter);
  Mixer<float> m;
  const float fmax = m.max_force_n();
  EXPECT_EQ(m.configure(q), Status::kInvalidParameter);
  EXPECT_EQ(m.max_force_n(), fmax);
  // The paper's vehicle lies well inside the ranges.
  EXPECT_EQ(model::QuadrotorParams<float>{}.validate(), Status::kOk);
  EXPECT_EQ(model::QuadrotorParams<double>{}.validate(), Status::kOk);
}

}  // namespace
}  // namespace pvcoat
