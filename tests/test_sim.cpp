// Simulation core: multi-rate scheduling and effect composition.
#include <cmath>

#include <gtest/gtest.h>

#include "pvcoat/sim.hpp"
#include "support/eigen_compare.hpp"

namespace pvcoat {
namespace {

TEST(RateDivider, RunsTasksAtIntegerFractions) {
  sim::RateDivider pos, att;
  ASSERT_EQ(pos.configure(1000.0, 100.0), Status::kOk);
  ASSERT_EQ(att.configure(1000.0, 500.0), Status::kOk);
  int n_pos = 0, n_att = 0;
  for (std::uint64_t k = 0; k < 10000; ++k) {
    n_pos += pos.due(k);
    n_att += att.due(k);
  }
  EXPECT_EQ(n_pos, 1000);  // 10 s at 100 Hz
  EXPECT_EQ(n_att, 5000);
  sim::RateDivider bad;
  EXPECT_EQ(bad.configure(1000.0, 300.0), Status::kInvalidParameter);  // 3.33 ticks
  EXPECT_EQ(bad.configure(1000.0, 0.0), Status::kInvalidParameter);
  EXPECT_EQ(bad.configure(1000.0, 2000.0), Status::kInvalidParameter);
  EXPECT_EQ(bad.configure(std::nan(""), 100.0), Status::kNonFinite);
  EXPECT_EQ(bad.divisor(), 1u);
}

TEST(Effects, SetMultipliesFactorsAndAddsForces) {
  model::ConstantWrench<double> a, b;
  a.wrench.rotor_thrust_factor = Eigen::Vector4d(1.1, 1.0, 0.9, 1.0);
  a.wrench.force_w = Eigen::Vector3d(1, 0, 0);
  b.wrench.rotor_thrust_factor = Eigen::Vector4d(1.0, 1.2, 1.0, 1.0);
  b.wrench.force_w = Eigen::Vector3d(0, 2, 0);
  b.wrench.torque_b = Eigen::Vector3d(0, 0, 0.1);
  const model::EffectSet<model::ConstantWrench<double>, model::ConstantWrench<double>> set(a, b);
  model::ExternalWrench<double> w;
  set.add_to(model::QuadrotorState<double>{}, Eigen::Vector4d(Eigen::Vector4d::Ones()), 0.0, w);
  EXPECT_TRUE(testing::near(w.rotor_thrust_factor, Eigen::Vector4d(1.1, 1.2, 0.9, 1.0), 1e-15));
  EXPECT_TRUE(testing::near(w.force_w, Eigen::Vector3d(1, 2, 0), 1e-15));
  EXPECT_TRUE(testing::near(w.torque_b, Eigen::Vector3d(0, 0, 0.1), 1e-15));
}

TEST(Effects, ConstantWorldForceGivesAnalyticDrift) {
  // Hover speeds plus a constant 0.3 N push along +x: x = F t^2 / (2 m), exact for RK4.
  model::ConstantWrench<double> push;
  push.wrench.force_w = Eigen::Vector3d(0.3, 0, 0);
  sim::Plant<double, model::ConstantWrench<double>> plant(push);
  const auto& p = plant.model().params();
  model::QuadrotorState<double> x;
  x.rotor_speed_rad_s.setConstant(p.hover_omega_rad_s(p.mass_kg));
  ASSERT_EQ(plant.reset(x), Status::kOk);
  for (int i = 0; i < 3000; ++i) ASSERT_EQ(plant.step(1e-3, x.rotor_speed_rad_s, p.mass_kg), Status::kOk);
  const double t = plant.time_s();
  EXPECT_NEAR(plant.state().p_w.x(), 0.3 * t * t / (2 * p.mass_kg), 1e-10);
  EXPECT_NEAR(plant.state().p_w.z(), 0.0, 1e-9);
}

}  // namespace
}  // namespace pvcoat
