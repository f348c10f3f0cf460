// Tests of the simulated world's ground effect (sim/multirotor_ground_effect.hpp)
// and of the rho calibration run against it (sim/ground_effect_calibration.hpp).
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <string>

#include "pvcoat/aero.hpp"
#include "pvcoat/geometry.hpp"
#include "pvcoat/sim.hpp"
#include "support/alloc_counter.hpp"
#include "support/eigen_compare.hpp"
#include "support/ge_reference.hpp"
#include "support/panel_fixtures.hpp"

namespace {

using pvcoat::Quaternion;
using pvcoat::Status;
using pvcoat::Vector2;
using pvcoat::Vector3;
using pvcoat::Vector4;
using pvcoat::geometry::Panel;
using pvcoat::testing::kPiD;
using pvcoat::testing::rect;
using pvcoat::testing::SplitMix;
using World = pvcoat::sim::MultirotorGroundEffect<Panel<double>>;
using Corners = std::array<Vector3<double>, 4>;

/// Sanchez-Cuevas et al. 2017, level quadrotor over infinite ground, written
/// out by hand: T_out / T_in = 1 / (1 - (R/4z)^2 - R^2 z/(d^2+4z^2)^1.5
///   - (R^2/2) z/(2d^2+4z^2)^1.5 - 2 R^2 K_b z/(b^2+4z^2)^1.5).
double sanchez_cuevas(double z, double R, double d, double b, double kb) {
  const double g = std::pow(R / (4 * z), 2) + R * R * z / std::pow(d * d + 4 * z * z, 1.5) +
                   0.5 * R * R * z / std::pow(2 * d * d + 4 * z * z, 1.5) +
                   2 * R * R * kb * z / std::pow(b * b + 4 * z * z, 1.5);
  return 1.0 / (1.0 - g);
}

World flat_world(double size = 3.0) {
  Panel<double> p;
  EXPECT_EQ(p.from_corners(rect(-size, size, -size, size)), Status::kOk);
  return World(p);
}

TEST(MultirotorGroundEffect, LevelOverLargePanelIsSanchezCuevas) {
  const World w = flat_world();
  const double d = 0.34 / std::sqrt(2.0);  // adjacent rotors of the 34 cm diagonal
  for (double z : {0.1, 0.15, 0.25, 0.4, 0.8}) {
    const Vector4<double> f = w.thrust_factor(Vector3<double>(0.1, -0.2, z), Quaternion<double>::Identity());
    EXPECT_TRUE(pvcoat::testing::near(f, Vector4<double>::Constant(sanchez_cuevas(z, 0.1, d, 0.34, 0.5)),
                                      1e-12))
        << z;
  }
}

TEST(MultirotorGroundEffect, IsNotTheCompensatorsModel) {
  // The world at 25 cm against the paper's model with rho = 5.71: T_in / T_out differs by
  // more than 1 % of thrust, so a compensator that trusted 5.71 would be wrong.
  const World w = flat_world();
  const double f = w.thrust_factor(Vector3<double>(0, 0, 0.25), Quaternion<double>::Identity())(0);
  const double paper = 1.0 - 5.71 * std::pow(0.1 / 1.0, 2);
  EXPECT_GT(std::abs(1.0 / f - paper), 0.01);
  // And its height dependence is not (r/4h)^2: the effective rho (1 - T_in/T_out) / x
  // changes by more than 30 % between 0.15 and 0.6 m.
  auto rho_eff = [&](double h) {
    const double fh = w.thrust_factor(Vector3<double>(0, 0, h), Quaternion<double>::Identity())(0);
    return (1.0 - 1.0 / fh) / std::pow(0.1 / (4 * h), 2);
  };
  EXPECT_GT(rho_eff(0.6) / rho_eff(0.15), 1.3);
}

/// A vehicle with 5 m arms: a panel under one rotor leaves the others beside
/// it, so that rotor's own image can be checked alone.
pvcoat::model::QuadrotorParams<double> far_apart() {
  auto v = pvcoat::model::paper_vehicle<double>();
  v.arm_length_m = 5.0;
  return v;
}

TEST(MultirotorGroundEffect, TiltUsesTheNormalDistanceAndEdgeLossIsNonlinear) {
  // Only rotor 0 is over the (small) panel, so no other image has any strength:
  // its factor is its own image alone, which we can write by hand.
  const double t = 12.4 * kPiD / 180.0, R = 0.1;
  const Vector3<double> r0 = far_apart().rotor_position_b(0);
  const double ct = std::cos(t), st = std::sin(t);
  // 2 x 2 m panel centred below rotor 0, rising along +y through z = 0 there.
  Panel<double> tilted;
  ASSERT_EQ(tilted.from_corners({Vector3<double>(r0.x() - 1, r0.y() - ct, -st),
                                 Vector3<double>(r0.x() + 1, r0.y() - ct, -st),
                                 Vector3<double>(r0.x() + 1, r0.y() + ct, st),
                                 Vector3<double>(r0.x() - 1, r0.y() + ct, st)}),
            Status::kOk);
  World w(tilted);
  auto params = w.params();
  params.body_coefficient = 0.0;  // own image only
  ASSERT_EQ(w.configure(params), Status::kOk);
  ASSERT_EQ(w.set_vehicle(far_apart()), Status::kOk);
  const double h = 0.25;  // vertical height of rotor 0 (level vehicle) above the plane
  const Vector4<double> f = w.thrust_factor(Vector3<double>(0, 0, h), Quaternion<double>::Identity());
  const double delta = h * ct;                        // normal distance (method of images)
  const double g = std::pow(R / (4 * delta), 2) * ct;  // rotor axis at 12.4 deg to the normal
  EXPECT_NEAR(f(0), 1.0 / (1.0 - g), 1e-12);
  // The compensator's vertical-height model would say (R / 4h)^2: 2.3 % less.
  EXPECT_GT(g / std::pow(R / (4 * h), 2), 1.02);
  // Rotors 1-3 hover beside the panel; they feel rotor 0's image (7 m away)
  // only: (R^2/4) 2h / d^3 < 1e-5.
  for (int i = 1; i < 4; ++i) EXPECT_LT(f(i) - 1.0, 1e-5) << i;
  // Edge loss: rotor 0 centred on the edge of a flat panel (alpha = 1/2) gets
  // (1/2)^1.5 of the full own term, not 1/2.
  Panel<double> half;
  ASSERT_EQ(half.from_corners(rect(r0.x() - 1, r0.x(), r0.y() - 1, r0.y() + 1)), Status::kOk);
  World we(half);
  ASSERT_EQ(we.configure(params), Status::kOk);
  ASSERT_EQ(we.set_vehicle(far_apart()), Status::kOk);
  const Vector4<double> fe = we.thrust_factor(Vector3<double>(0, 0, h), Quaternion<double>::Identity());
  const double g_full = std::pow(R / (4 * h), 2);
  EXPECT_NEAR(1.0 - 1.0 / fe(0), std::pow(0.5, 1.5) * g_full, 1e-12);
}

TEST(MultirotorGroundEffect, NoSurfaceUnderThePlaneAndContactStayFinite) {
  const World w = flat_world();
  const Quaternion<double> I = Quaternion<double>::Identity();
  EXPECT_EQ(w.thrust_factor(Vector3<double>(0, 0, -0.2), I), Vector4<double>::Ones());
  EXPECT_EQ(w.thrust_factor(Vector3<double>(10, 0, 0.2), I), Vector4<double>::Ones());
  const Vector4<double> touch = w.thrust_factor(Vector3<double>(0, 0, 1e-4), I);
  EXPECT_TRUE(touch.allFinite());
  EXPECT_LE(touch.maxCoeff(), 2.0 + 1e-12);  // max_gain 0.5
  pvcoat::sim::MultirotorGroundEffect<pvcoat::geometry::NoSurface<double>> none;
  EXPECT_EQ(none.thrust_factor(Vector3<double>(0, 0, 0.2), I), Vector4<double>::Ones());
  // Bad parameters are refused.
  World w2 = flat_world();
  auto p = w2.params();
  p.max_gain = 1.0;
  EXPECT_EQ(w2.configure(p), Status::kInvalidParameter);
  p = w2.params();
  p.rotor_radius_m = std::nan("");
  EXPECT_EQ(w2.configure(p), Status::kNonFinite);
  EXPECT_EQ(w2.params().max_gain, 0.5);
}

TEST(MultirotorGroundEffect, FloatAgreesWithDoubleAndDoesNotAllocate) {
  const World wd = flat_world(1.0);
  Panel<float> pf;
  std::array<Vector3<float>, 4> cf;
  const Corners c = rect(-1, 1, -1, 1);
  for (std::size_t i = 0; i < 4; ++i) cf[i] = c[i].cast<float>();
  ASSERT_EQ(pf.from_corners(cf), Status::kOk);
  const pvcoat::sim::MultirotorGroundEffect<Panel<float>> wf(pf);
  SplitMix rng(2);
  for (int k = 0; k < 200; ++k) {
    const Vector3<double> p(rng.uniform(-1.2, 1.2), rng.uniform(-1.2, 1.2), rng.uniform(0.1, 0.6));
    const Quaternion<double> q(Eigen::AngleAxisd(rng.uniform(-0.3, 0.3), Vector3<double>::UnitX()));
    // Factors <= 1.3 here; float rounding of a few dozen terms: 1e-5.
    EXPECT_TRUE(pvcoat::testing::near(wf.thrust_factor(p.cast<float>(), q.cast<float>()),
                                      wd.thrust_factor(p, q), 1e-5));
  }
  pvcoat::model::QuadrotorState<double> x;
  x.p_w = Vector3<double>(0.2, 0.1, 0.3);
  double sum = 0;
  const std::size_t n = pvcoat::testing::allocations_in([&] {
    for (int i = 0; i < 50; ++i) {
      pvcoat::model::ExternalWrench<double> ext;
      wd.add_to(x, Vector4<double>::Constant(3.8), 0.0, ext);
      sum += ext.rotor_thrust_factor.sum();
    }
  });
  EXPECT_EQ(n, 0u);
  EXPECT_GT(sum, 0.0);
}

// The calibration's analytic steady state is a steady state of sim::Plant.
TEST(GroundEffectCalibration, AnalyticHoverIsAPlantSteadyState) {
  const World w = flat_world();
  const auto v = pvcoat::model::paper_vehicle<double>();
  Panel<double> floor = w.surface();
  for (double h : {0.15, 0.25, 0.4}) {
    pvcoat::model::QuadrotorState<double> x;
    x.p_w = Vector3<double>(0, 0, h);
    const Vector4<double> f = w.thrust_factor(x.p_w, Quaternion<double>::Identity());
    Vector4<double> omega;
    for (int i = 0; i < 4; ++i) omega(i) = std::sqrt(v.mass_kg * 9.81 / 4 / f(i) / v.k_f);
    x.rotor_speed_rad_s = omega;
    pvcoat::sim::Plant<double, World> plant(w);
    ASSERT_EQ(plant.reset(x), Status::kOk);
    for (int k = 0; k < 500; ++k) ASSERT_EQ(plant.step(1e-3, omega, v.mass_kg), Status::kOk);
    // Exact equilibrium: only RK4 rounding moves it (observed < 1e-12 m).
    EXPECT_NEAR(plant.state().p_w.z(), h, 1e-9) << h;
    // Negative control: the nominal hover speed (ground effect ignored) climbs:
    // a = g (1 - 1/f) ~ 0.4 m/s^2 at 25 cm -> > 1 cm in 0.5 s.
    pvcoat::sim::Plant<double, World> naive(w);
    x.rotor_speed_rad_s.setConstant(v.hover_omega_rad_s(v.mass_kg));
    ASSERT_EQ(naive.reset(x), Status::kOk);
    for (int k = 0; k < 500; ++k) ASSERT_EQ(naive.step(1e-3, x.rotor_speed_rad_s, v.mass_kg), Status::kOk);
    EXPECT_GT(naive.state().p_w.z() - h, 0.01) << h;
  }
  (void)floor;
}

// The user's calibration against the world, and what it buys at 25 cm.
TEST(GroundEffectCalibration, IdentifiedRhoDiffersFromNaiveGuessAndCompensatesAt25cm) {
  const World w = flat_world();
  const auto v = pvcoat::model::paper_vehicle<double>();
  // Hovers bracketing the working height (0.18 .. 0.40 m, 2 cm steps), 0.25 %
  // thrust noise per hover-averaged sample (as in test_aero's realistic data).
  std::array<double, 12> heights;
  for (std::size_t j = 0; j < 12; ++j) heights[j] = 0.18 + 0.02 * static_cast<double>(j);
  SplitMix rng(77);
  pvcoat::aero::RhoFit<double> fit;
  ASSERT_EQ(pvcoat::sim::calibrate_rho(w, v, w.surface(), Vector2<double>(0, 0), heights, 0.0025,
                                       [&] { return rng.normal(); }, fit),
            Status::kOk);
  // Not the paper's 5.71: this world's vehicle is a different vehicle.
  EXPECT_GT(std::abs(fit.rho - 5.71) / 5.71, 0.15);
  // Compensation at 25 cm: T_out / (m g) = ratio * f; with the fitted rho within
  // 0.6 %, with the naive 5.71 off by more than 1.2 %.
  const double f = w.thrust_factor(Vector3<double>(0, 0, 0.25), Quaternion<double>::Identity())(0);
  pvcoat::aero::GroundEffectCompensationParams<double> p;
  p.model.rho = fit.rho;
  const double fitted = pvcoat::aero::ground_effect_compensation_ratio(1.0, 0.25, 0.25, p) * f;
  p.model.rho = 5.71;
  const double naive = pvcoat::aero::ground_effect_compensation_ratio(1.0, 0.25, 0.25, p) * f;
  EXPECT_LT(std::abs(fitted - 1.0), 0.006);
  EXPECT_GT(std::abs(naive - 1.0), 0.012);
  RecordProperty("rho_identified", std::to_string(fit.rho));
  RecordProperty("sigma_rho", std::to_string(fit.sigma_rho));
  RecordProperty("residual_rms_n", std::to_string(fit.residual_rms_n));
  RecordProperty("thrust_error_at_25cm_fitted", std::to_string(fitted - 1.0));
  RecordProperty("thrust_error_at_25cm_naive_5_71", std::to_string(naive - 1.0));
  // Bad input to the helper.
  std::array<pvcoat::aero::HoverSample<double>, 12> s;
  EXPECT_EQ(pvcoat::sim::simulate_hover_samples(w, v, Panel<double>{}, Vector2<double>(0, 0), heights,
                                                0.0, [] { return 0.0; }, s),
            Status::kNotInitialized);
  std::array<double, 12> bad = heights;
  bad[3] = -0.1;
  EXPECT_EQ(pvcoat::sim::simulate_hover_samples(w, v, w.surface(), Vector2<double>(0, 0), bad, 0.0,
                                                [] { return 0.0; }, s),
            Status::kInvalidParameter);
}

}  // namespace
