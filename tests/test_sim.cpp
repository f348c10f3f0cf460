// Simulation core: multi-rate scheduling and effect composition.
#include <cmath>
#include <vector>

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

TEST(Random, DeterministicAndStatisticallySound) {
  sim::Random a(123), b(123), c(124);
  for (int i = 0; i < 10; ++i) EXPECT_EQ(a.next_u64(), b.next_u64());
  EXPECT_NE(a.next_u64(), c.next_u64());
  // N = 200k normals: the sample mean has std 1/sqrt(N) = 2.2e-3, the sample
  // variance std sqrt(2/N) = 3.2e-3; 5 sigma bounds.
  sim::Random r(9);
  const int n = 200000;
  double sum = 0, sum2 = 0, usum = 0;
  for (int i = 0; i < n; ++i) {
    const double x = r.normal();
    sum += x;
    sum2 += x * x;
    usum += r.uniform();
  }
  EXPECT_NEAR(sum / n, 0.0, 5 * 2.2e-3);
  EXPECT_NEAR(sum2 / n, 1.0, 5 * 3.2e-3);
  EXPECT_NEAR(usum / n, 0.5, 5 * std::sqrt(1.0 / 12 / n));  // uniform variance 1/12
}

TEST(Wind, GustsHaveTheirSigmaAndCorrelationTime) {
  sim::WindParams<double> wp;
  wp.sigma_gust_m_s = 0.5;
  wp.gust_tau_s = 1.0;
  sim::Wind<double> wind(wp);
  sim::Random rng(4);
  const double dt = 0.01;
  for (int i = 0; i < 1000; ++i) ASSERT_EQ(wind.advance(dt, rng), Status::kOk);  // reach stationarity
  // Stationary Gauss-Markov: var = sigma^2, corr(lag) = exp(-lag / tau).
  // 2000 s of data = 2000 correlation times per axis x 3 axes: the variance
  // estimate has relative std ~ sqrt(2 * 2 tau / T / 3) = 2.6 %; 4 sigma -> 10 %.
  const int n = 200000, lag = 100;
  std::vector<double> g(n);
  double var = 0, cov = 0;
  for (int axis = 0; axis < 3; ++axis) {
    for (int i = 0; i < n; ++i) {
      ASSERT_EQ(wind.advance(dt, rng), Status::kOk);
      g[static_cast<std::size_t>(i)] = wind.wind_w()(axis);
    }
    for (int i = 0; i + lag < n; ++i) {
      var += g[static_cast<std::size_t>(i)] * g[static_cast<std::size_t>(i)];
      cov += g[static_cast<std::size_t>(i)] * g[static_cast<std::size_t>(i + lag)];
    }
  }
  EXPECT_NEAR(std::sqrt(var / (3.0 * (n - lag))), 0.5, 0.05 * 0.5);
  EXPECT_NEAR(cov / var, std::exp(-1.0), 0.05);
  EXPECT_EQ(wind.advance(0.0, rng), Status::kNonPositiveStep);
}

TEST(Wind, DragForceMatchesIndependentComputationAndTerminalVelocity) {
  sim::WindParams<double> wp;
  wp.mean_w = Eigen::Vector3d(2.0, -1.0, 0.0);
  const sim::Wind<double> wind(wp);
  // Level attitude, at rest: v_rel = -wind. Rotor drag 0.45 * wind in xy,
  // body drag 1/2 rho CdA |w| w.
  const Eigen::Vector3d w = wp.mean_w;
  const Eigen::Vector3d expected = Eigen::Vector3d(0.45 * w.x(), 0.45 * w.y(), 0.0) +
                                   0.5 * 1.225 * 0.045 * w.norm() * w;
  EXPECT_TRUE(testing::near(wind.force_w(Eigen::Quaterniond::Identity(), Eigen::Vector3d::Zero()),
                            expected, 1e-12));
  // Moving with the air: no force.
  EXPECT_LT(wind.force_w(Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX())), w).norm(),
            1e-12);
  // A level hover in constant wind drifts to the wind speed: after 20 s
  // (time constant m / d = 3.5 s, e^-5.7) the vehicle moves with the air.
  sim::Plant<double, sim::Wind<double>> plant(wind);
  const auto& p = plant.model().params();
  model::QuadrotorState<double> x;
  x.rotor_speed_rad_s.setConstant(p.hover_omega_rad_s(p.mass_kg));
  ASSERT_EQ(plant.reset(x), Status::kOk);
  for (int i = 0; i < 20000; ++i) ASSERT_EQ(plant.step(1e-3, x.rotor_speed_rad_s, p.mass_kg), Status::kOk);
  EXPECT_TRUE(testing::near(plant.state().v_w.head<2>(), w.head<2>(), 0.01 * w.norm()));
}

TEST(Mocap, NoiseHasItsSigma) {
  const sim::Mocap<double> mocap;
  sim::Random rng(2);
  model::QuadrotorState<double> truth;
  truth.p_w = Eigen::Vector3d(1, 2, 0.25);
  double se = 0, sa = 0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    const auto m = mocap.measure(truth, rng);
    se += (m.p_w - truth.p_w).squaredNorm();
    sa += so3::log(Eigen::Quaterniond(truth.q_wb.conjugate() * m.q_wb)).squaredNorm();
  }
  // per-axis std 1 mm and 2 mrad; 3 axes; 20k samples -> 1 % relative std
  EXPECT_NEAR(std::sqrt(se / (3 * n)), 1e-3, 0.05e-3);
  EXPECT_NEAR(std::sqrt(sa / (3 * n)), 2e-3, 0.1e-3);
}

TEST(Rangefinder, BeamMeetsTheTiltedPanelOrTheGroundWhereTheGeometrySays) {
  geometry::Panel<double> panel;
  ASSERT_EQ(panel.from_centre(Eigen::Vector3d(1.0, 0.0, 0.6), 1.0, 2.0, 0.3), Status::kOk);
  const Eigen::Vector3d o(1.1, 0.2, 0.95);
  // Level body: a vertical beam reads the mount's vertical height above the
  // plane (geometry/plane.hpp), and the ground's height beside the panel.
  const Eigen::Vector3d down(0, 0, -1);
  EXPECT_NEAR(sim::true_range_m(panel, 0.0, o, down), panel.height_above_m(o), 1e-12);
  const Eigen::Vector3d beside(3.0, 0.0, 0.95);
  EXPECT_NEAR(sim::true_range_m(panel, 0.0, beside, down), 0.95, 1e-12);
  // Rolled body: the hit lies on the plane, and a march along the beam in
  // 1 mm steps finds nothing of the panel before it.
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.25, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Eigen::Vector3d u = -R.col(2);
  const double r = sim::true_range_m(panel, 0.0, o, u);
  ASSERT_TRUE(std::isfinite(r));
  EXPECT_NEAR(panel.plane().signed_distance_m(o + r * u), 0.0, 1e-12);
  for (double s = 0.0; s < r - 1e-3; s += 1e-3) EXPECT_GT(panel.plane().signed_distance_m(o + s * u), 0.0);
  // Looking up: nothing.
  EXPECT_FALSE(std::isfinite(sim::true_range_m(panel, 0.0, o, -down)));
}


TEST(SceneRay, HitScalesWithTheRayAndAgreesForAFloatPanel) {
  geometry::Panel<double> panel;
  ASSERT_EQ(panel.from_centre(Eigen::Vector3d(1.0, 0.0, 0.6), 1.0, 2.0, 0.3), Status::kOk);
  geometry::Panel<float> panel_f;
  ASSERT_EQ(panel_f.from_centre(Eigen::Vector3f(1.0f, 0.0f, 0.6f), 1.0f, 2.0f, 0.3f), Status::kOk);
  const Eigen::Vector3d o(1.1, 0.2, 0.95);
  const Eigen::Vector3d u = Eigen::Vector3d(0.2, -0.1, -1.0).normalized();
  const double lam = sim::first_scene_hit(panel, 0.0, o, u);
  ASSERT_TRUE(std::isfinite(lam));
  // o + lambda d is the same point for any length of d: a depth pixel's ray
  // (z_c = 1) gets its depth, a unit beam its range.
  EXPECT_NEAR(sim::first_scene_hit(panel, 0.0, o, 2.5 * u), lam / 2.5, 1e-12);
  // The float panel's plane is the double one's to float rounding: the hit
  // moves by about 1e-7 of the distance.
  EXPECT_NEAR(sim::first_scene_hit(panel_f, 0.0, o, u), lam, 1e-5);
  // A ray parallel to the ground and to the plane meets neither.
  const Eigen::Vector3d along_edge = panel.plane().normal_w.cross(Eigen::Vector3d::UnitZ()).normalized();
  EXPECT_FALSE(std::isfinite(sim::first_scene_hit(panel, 0.0, o, along_edge)));
}
TEST(Rangefinder, ReadingsHaveTheirSigmaDropoutsAndRange) {
  geometry::Panel<double> panel;
  ASSERT_EQ(panel.from_centre(Eigen::Vector3d(0.0, 0.0, 0.5), 1.0, 2.0, 0.0), Status::kOk);
  sim::RangefinderParams rf;
  rf.fitted = true;
  ASSERT_EQ(rf.validate(), Status::kOk);
  const Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  const Eigen::Vector3d p(0.0, 0.0, 0.8);
  const double truth = 0.8 + rf.p_b.z() - 0.5;  // mount above the flat panel
  const double sigma = rf.sigma_floor_m + rf.sigma_per_m * truth;
  sim::Random rng(5);
  const int n = 40000;
  int dropped = 0;
  double sum = 0, sq = 0;
  for (int i = 0; i < n; ++i) {
    const double z = sim::measure_range_m(rf, panel, 0.0, R, p, rng);
    if (!std::isfinite(z)) {
      ++dropped;
      continue;
    }
    sum += z - truth;
    sq += (z - truth) * (z - truth);
  }
  const double k = n - dropped;
  // Mean within 4 standard errors, sigma within 2 % (its standard error at
  // 40k samples is 0.35 %), dropouts within 4 binomial standard deviations.
  EXPECT_NEAR(sum / k, 0.0, 4.0 * sigma / std::sqrt(k));
  EXPECT_NEAR(std::sqrt(sq / k), sigma, 0.02 * sigma);
  EXPECT_NEAR(dropped, n * rf.dropout_fraction, 4.0 * std::sqrt(n * rf.dropout_fraction));
  // Beyond max_range_m: no return.
  EXPECT_FALSE(std::isfinite(sim::measure_range_m(rf, panel, 0.0, R, Eigen::Vector3d(0, 0, 9.0), rng)));
  rf.max_range_m = rf.min_range_m;
  EXPECT_EQ(rf.validate(), Status::kInvalidParameter);
}

}  // namespace
}  // namespace pvcoat
