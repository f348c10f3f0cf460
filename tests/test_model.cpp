// Dynamics: equilibrium, analytic motions, conservation laws, RK4 order,
// paper eq. (1)-(2) by hand, float/double agreement, bad input, no allocation.
#include <cmath>

#include <gtest/gtest.h>

#include "pvcoat/model.hpp"
#include "pvcoat/sim/plant.hpp"
#include "support/alloc_counter.hpp"
#include "support/eigen_compare.hpp"

namespace pvcoat {
namespace {

using testing::near;
using model::QuadrotorParams;
using model::QuadrotorState;

template <typename S>
QuadrotorState<S> hover_state(const QuadrotorParams<S>& p) {
  QuadrotorState<S> x;
  x.rotor_speed_rad_s.setConstant(p.hover_omega_rad_s(p.mass_kg));
  return x;
}

TEST(Dynamics, HoverEquilibriumHoldsTo1e9MetresOver10s) {
  sim::Plant<double> plant;
  const auto& p = plant.model().params();
  ASSERT_EQ(plant.reset(hover_state(p)), Status::kOk);
  const Eigen::Vector4d cmd = plant.state().rotor_speed_rad_s;
  for (int i = 0; i < 10000; ++i) ASSERT_EQ(plant.step(1e-3, cmd, p.mass_kg), Status::kOk);
  EXPECT_LT(plant.state().p_w.norm(), 1e-9);
  EXPECT_LT(so3::log(plant.state().q_wb).norm(), 1e-12);
}

TEST(Dynamics, FreeFallIsExactParabola) {
  // RK4 integrates a quadratic in t exactly: p = p0 + v0 t - g t^2 / 2.
  sim::Plant<double> plant;
  QuadrotorState<double> x;
  x.p_w = Eigen::Vector3d(1, -2, 30);
  x.v_w = Eigen::Vector3d(0.5, 0.2, 3.0);
  ASSERT_EQ(plant.reset(x), Status::kOk);
  for (int i = 0; i < 2000; ++i) ASSERT_EQ(plant.step(1e-3, Eigen::Vector4d::Zero(), 1.56), Status::kOk);
  const double t = plant.time_s();
  const Eigen::Vector3d expected = x.p_w + x.v_w * t + 0.5 * Eigen::Vector3d(0, 0, -kGravity<double>) * t * t;
  EXPECT_TRUE(near(plant.state().p_w, expected, 1e-10));  // rounding of 2000 steps
}

// A tumbling asymmetric body (no rotor speed, no torque).
struct SpinCase {
  QuadrotorParams<double> p;
  QuadrotorState<double> x0;
  SpinCase() {
    p.inertia_kgm2 = Eigen::Vector3d(6.6e-3, 8.0e-3, 1.14e-2).asDiagonal();
    x0.omega_b = Eigen::Vector3d(2.0, 0.3, -1.5);  // |omega| = 2.5 rad/s, near the unstable axis
  }
  QuadrotorState<double> run(double dt, double T) const {
    sim::Plant<double> plant;
    EXPECT_EQ(plant.configure(p), Status::kOk);
    EXPECT_EQ(plant.reset(x0), Status::kOk);
    const int n = static_cast<int>(std::lround(T / dt));
    for (int i = 0; i < n; ++i) EXPECT_EQ(plant.step(dt, Eigen::Vector4d::Zero(), 1.0), Status::kOk);
    return plant.state();
  }
};

TEST(Dynamics, TorqueFreeSpinConservesMomentumAndEnergy) {
  const SpinCase c;
  const double T = 10.0, dt = 1e-2;  // a coarse step, so the bound below is not vacuous
  const QuadrotorState<double> x = c.run(dt, T);
  const Eigen::Matrix3d& J = c.p.inertia_kgm2;
  const Eigen::Vector3d L0 = c.x0.q_wb * (J * c.x0.omega_b);
  const Eigen::Vector3d L = x.q_wb * (J * x.omega_b);
  const double E0 = 0.5 * c.x0.omega_b.dot(J * c.x0.omega_b);
  const double E = 0.5 * x.omega_b.dot(J * x.omega_b);
  // RK4 global error <= T * |omega|^5 * dt^4 / 120 relative: the h^5/5! Taylor
  // remainder per step of a flow whose rate scale is |omega| = 2.5 rad/s, summed
  // over T / dt steps: 10 * 2.5^5 * 1e-8 / 120 = 8.1e-8.
  const double bound = T * std::pow(2.5, 5) * std::pow(dt, 4) / 120.0;
  EXPECT_LT((L - L0).norm() / L0.norm(), bound);
  EXPECT_LT(std::abs(E - E0) / E0, bound);
}

TEST(Dynamics, Rk4ErrorShrinks16xWhenStepHalves) {
  const SpinCase c;
  const double T = 2.0;
  const QuadrotorState<double> ref = c.run(0.5e-3, T);
  const QuadrotorState<double> x1 = c.run(8e-3, T);
  const QuadrotorState<double> x2 = c.run(4e-3, T);
  const double e1 = (x1.omega_b - ref.omega_b).norm();
  const double e2 = (x2.omega_b - ref.omega_b).norm();
  // order 4: e(h)/e(h/2) = 2^4 = 16 up to higher-order terms
  EXPECT_GT(e1 / e2, 13.0);
  EXPECT_LT(e1 / e2, 19.0);
}

TEST(Dynamics, PaperEquations1And2ByHandForSingleRotors) {
  const QuadrotorParams<double> p;
  const model::Quadrotor<double> quad;
  const double w = 800.0, F = p.k_f * w * w, Q = p.k_m * w * w;
  const double a = 0.17 / std::sqrt(2.0);  // l / sqrt(2), l = 34 cm / 2
  // eq. (2) rows for rotor i alone: signs read off the paper.
  const double roll_sign[4] = {-1, -1, +1, +1};
  const double pitch_sign[4] = {-1, +1, +1, -1};
  const double yaw_sign[4] = {+1, -1, +1, -1};
  for (int i = 0; i < 4; ++i) {
    QuadrotorState<double> x;
    x.rotor_speed_rad_s(i) = w;
    const Eigen::Matrix<double, 17, 1> d =
        quad.derivative(x.pack(), x.rotor_speed_rad_s, 1.0, 0.0, model::NoEffect{});
    const Eigen::Vector3d tau = p.inertia_kgm2 * d.segment<3>(10);  // J w' = tau (w = 0)
    EXPECT_NEAR(d(5), F / 1.0 - kGravity<double>, 1e-12) << "eq. (1), rotor " << i;
    EXPECT_NEAR(tau(0), roll_sign[i] * a * F, 1e-12) << "roll, rotor " << i;
    EXPECT_NEAR(tau(1), pitch_sign[i] * a * F, 1e-12) << "pitch, rotor " << i;
    EXPECT_NEAR(tau(2), yaw_sign[i] * Q, 1e-15) << "yaw, rotor " << i;
    // the allocation matrix states the same equations
    const Eigen::Vector4d wr = model::allocation_matrix(p) * (Eigen::Vector4d::Unit(i) * F);
    EXPECT_TRUE(near(wr, Eigen::Vector4d(F, tau(0), tau(1), tau(2)), 1e-12));
  }
  EXPECT_TRUE(near(model::allocation_matrix_inverse(p) * model::allocation_matrix(p),
                   Eigen::Matrix4d::Identity(), 1e-12));
  // rotor positions agree with the torque signs: tau = r x (0, 0, F)
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector3d t = p.rotor_position_b(i).cross(Eigen::Vector3d(0, 0, 1));
    EXPECT_DOUBLE_EQ(t(0), roll_sign[i] * a);
    EXPECT_DOUBLE_EQ(t(1), pitch_sign[i] * a);
  }
}

TEST(Dynamics, MotorLagIsFirstOrder) {
  // w(t) = w_c + (w0 - w_c) exp(-t / tau) for a constant command.
  sim::Plant<double> plant;
  const auto& p = plant.model().params();
  QuadrotorState<double> x = hover_state(p);
  ASSERT_EQ(plant.reset(x), Status::kOk);
  const Eigen::Vector4d cmd = Eigen::Vector4d::Constant(1000.0);
  for (int i = 0; i < 50; ++i) ASSERT_EQ(plant.step(1e-3, cmd, p.mass_kg), Status::kOk);
  const double expected = 1000.0 + (x.rotor_speed_rad_s(0) - 1000.0) * std::exp(-0.05 / p.motor_time_constant_s);
  EXPECT_NEAR(plant.state().rotor_speed_rad_s(0), expected, 1e-6);  // RK4: (h/tau)^5 per step
}

TEST(Dynamics, ExternalPerRotorFactorActsThroughItsArm) {
  // Rotor 0 (front-right) scaled by 1.1: extra force 0.1 F0 gives roll and
  // pitch torque of -a * 0.1 F0 each (eq. (2) with F0 -> 1.1 F0).
  const QuadrotorParams<double> p;
  const model::Quadrotor<double> quad;
  model::ConstantWrench<double> effect;
  effect.wrench.rotor_thrust_factor = Eigen::Vector4d(1.1, 1, 1, 1);
  QuadrotorState<double> x = hover_state(p);
  const auto d = quad.derivative(x.pack(), x.rotor_speed_rad_s, p.mass_kg, 0.0, effect);
  const double F0 = p.mass_kg * kGravity<double> / 4;
  const Eigen::Vector3d tau = p.inertia_kgm2 * d.segment<3>(10);
  EXPECT_NEAR(tau(0), -p.moment_arm_m() * 0.1 * F0, 1e-12);
  EXPECT_NEAR(tau(1), -p.moment_arm_m() * 0.1 * F0, 1e-12);
  EXPECT_NEAR(d(5), 0.1 * F0 / p.mass_kg, 1e-12);
}

TEST(Dynamics, FloatAndDoubleTrajectoriesAgree) {
  // 2 s of a tilting, climbing manoeuvre. Float rounding (eps = 1.2e-7)
  // accumulates ~ sqrt(N) eps |p| per coordinate; 1e-4 m leaves a margin of ~50.
  sim::Plant<double> pd;
  sim::Plant<float> pf;
  ASSERT_EQ(pd.reset(hover_state(pd.model().params())), Status::kOk);
  ASSERT_EQ(pf.reset(hover_state(pf.model().params())), Status::kOk);
  const Eigen::Vector4d cmd(790, 780, 770, 790);
  for (int i = 0; i < 2000; ++i) {
    ASSERT_EQ(pd.step(1e-3, cmd, 1.56), Status::kOk);
    ASSERT_EQ(pf.step(1e-3f, cmd.cast<float>().eval(), 1.56f), Status::kOk);
  }
  EXPECT_GT(pd.state().p_w.norm(), 0.05);  // it did move
  EXPECT_TRUE(near(pf.state().p_w.cast<double>(), pd.state().p_w, 1e-4));
  EXPECT_LT(so3::angle_between(pf.state().q_wb.cast<double>(), pd.state().q_wb), 1e-4);
}

TEST(Dynamics, BadInputLeavesStateUnchanged) {
  sim::Plant<double> plant;
  const auto& p = plant.model().params();
  ASSERT_EQ(plant.reset(hover_state(p)), Status::kOk);
  const QuadrotorState<double> before = plant.state();
  const Eigen::Vector4d good = before.rotor_speed_rad_s;
  Eigen::Vector4d nan_cmd = good;
  nan_cmd(2) = std::nan("");
  Eigen::Vector4d inf_cmd = good;
  inf_cmd(0) = std::numeric_limits<double>::infinity();
  Eigen::Vector4d over = good;
  over(1) = p.omega_max_rad_s * 1.0001;
  Eigen::Vector4d negative = good;
  negative(3) = -1.0;
  EXPECT_EQ(plant.step(1e-3, nan_cmd, p.mass_kg), Status::kNonFinite);
  EXPECT_EQ(plant.step(1e-3, inf_cmd, p.mass_kg), Status::kNonFinite);
  EXPECT_EQ(plant.step(0.0, good, p.mass_kg), Status::kNonPositiveStep);
  EXPECT_EQ(plant.step(-1e-3, good, p.mass_kg), Status::kNonPositiveStep);
  EXPECT_EQ(plant.step(std::nan(""), good, p.mass_kg), Status::kNonPositiveStep);
  EXPECT_EQ(plant.step(1e-3, good, 0.0), Status::kInvalidParameter);
  EXPECT_EQ(plant.step(1e-3, good, -1.0), Status::kInvalidParameter);
  EXPECT_EQ(plant.step(1e-3, over, p.mass_kg), Status::kOutOfRange);
  EXPECT_EQ(plant.step(1e-3, negative, p.mass_kg), Status::kOutOfRange);
  EXPECT_EQ(plant.state().pack(), before.pack());
  EXPECT_EQ(plant.time_s(), 0.0);

  QuadrotorState<double> bad = before;
  bad.rotor_speed_rad_s(0) = p.omega_max_rad_s + 1;
  EXPECT_EQ(plant.reset(bad), Status::kOutOfRange);
  bad = before;
  bad.v_w(1) = std::nan("");
  EXPECT_EQ(plant.reset(bad), Status::kNonFinite);
  EXPECT_EQ(plant.state().pack(), before.pack());

  // parameters: non-positive mass or inertia, non-physical inertia
  QuadrotorParams<double> q;
  q.mass_kg = 0.0;
  EXPECT_EQ(plant.configure(q), Status::kInvalidParameter);
  q = QuadrotorParams<double>{};
  q.inertia_kgm2(2, 2) = -1e-3;
  EXPECT_EQ(plant.configure(q), Status::kInvalidParameter);
  q = QuadrotorParams<double>{};
  q.inertia_kgm2 = Eigen::Vector3d(1e-3, 1e-3, 5e-3).asDiagonal();  // violates Ixx + Iyy >= Izz
  EXPECT_EQ(plant.configure(q), Status::kInvalidParameter);
  q = QuadrotorParams<double>{};
  q.k_f = std::nan("");
  EXPECT_EQ(plant.configure(q), Status::kNonFinite);
  EXPECT_EQ(plant.model().params().mass_kg, 1.56);  // previous parameters kept
}

TEST(Dynamics, StepDoesNotAllocate) {
  sim::Plant<double, model::ConstantWrench<double>> plant;
  const auto& p = plant.model().params();
  ASSERT_EQ(plant.reset(hover_state(p)), Status::kOk);
  const Eigen::Vector4d cmd = plant.state().rotor_speed_rad_s;
  const std::size_t n = testing::allocations_in([&] {
    for (int i = 0; i < 100; ++i) (void)plant.step(1e-3, cmd, p.mass_kg);
  });
  EXPECT_EQ(n, 0u);
}

}  // namespace
}  // namespace pvcoat
