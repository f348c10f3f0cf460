// Tests of pvcoat/aero: Cheeseman–Bennett ratio (paper eq. (5)), the
// compensation of paper eq. (6) (plain function and ThrustCompensation policy),
// and the least-squares rho fit.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <limits>
#include <vector>

#include "pvcoat/aero.hpp"
#include "pvcoat/geometry.hpp"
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
using pvcoat::aero::GroundEffectCompensation;
using pvcoat::aero::GroundEffectCompensationParams;
using pvcoat::aero::HoverSample;
using pvcoat::aero::RhoFit;
using pvcoat::geometry::Panel;
using pvcoat::geometry::PanelArray;
using pvcoat::testing::hand_segment;
using pvcoat::testing::kPiD;
using pvcoat::testing::rect;
using pvcoat::testing::SplitMix;
using Corners = std::array<Vector3<double>, 4>;

// The paper's rho 5.71 and vehicle, stated here: the policy has no silent
// defaults (kNotInitialized until both are set).
template <typename Surface>
::testing::AssertionResult configure_paper(GroundEffectCompensation<Surface>& c) {
  using S = typename Surface::Scalar;
  const Status s = c.configure(GroundEffectCompensationParams<S>{}, pvcoat::model::paper_vehicle<S>());
  if (s == Status::kOk) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << pvcoat::to_string(s);
}

// ---------------------------------------------------------------------------
// Paper eq. (5)

TEST(CheesemanBennett, HandValuesAndStatuses) {
  pvcoat::aero::GroundEffectParams<double> p;  // rho 5.71, r 0.10
  double ratio = -1;
  // h = 0.25: (0.1 / 1.0)^2 = 0.01 -> 1 - 0.0571 = 0.9429.
  ASSERT_EQ(pvcoat::aero::cheeseman_bennett_ratio(0.25, p, ratio), Status::kOk);
  EXPECT_NEAR(ratio, 0.9429, 1e-15);
  // h = 0.5: (0.1 / 2.0)^2 = 0.0025 -> 1 - 0.014275 = 0.985725.
  ASSERT_EQ(pvcoat::aero::cheeseman_bennett_ratio(0.5, p, ratio), Status::kOk);
  EXPECT_NEAR(ratio, 0.985725, 1e-15);
  // Singular height r sqrt(rho) / 4 = 0.0597 m: rejected at and below it.
  ratio = 7;
  EXPECT_EQ(pvcoat::aero::cheeseman_bennett_ratio(0.05, p, ratio), Status::kOutOfRange);
  EXPECT_EQ(pvcoat::aero::cheeseman_bennett_ratio(-1.0, p, ratio), Status::kOutOfRange);
  EXPECT_EQ(pvcoat::aero::cheeseman_bennett_ratio(std::nan(""), p, ratio), Status::kNonFinite);
  p.rotor_radius_m = 0.0;
  EXPECT_EQ(pvcoat::aero::cheeseman_bennett_ratio(0.3, p, ratio), Status::kInvalidParameter);
  EXPECT_EQ(ratio, 7.0);
}

// ---------------------------------------------------------------------------
// Paper eq. (6), plain function

TEST(CompensationRatio, PaperFigureCurveAlphaOneHdes027) {
  const GroundEffectCompensationParams<double> p;
  const double h_des = 0.27;
  // Hand arithmetic, rho = 5.71, r = 0.1, ratio = 1 - 5.71 (0.1 / 4h)^2:
  //   h <= 0.27 (clipped): (0.1/1.08)^2 = 0.00857338820 -> 1 - 0.04895404664 = 0.95104595336
  //   h = 0.30: (0.1/1.2)^2 = 0.00694444444 -> 1 - 0.03965277778 = 0.96034722222
  //   h = 0.40: (0.1/1.6)^2 = 0.00390625    -> 1 - 0.0223046875  = 0.9776953125
  //   h = 0.60: (0.1/2.4)^2 = 0.00173611111 -> 1 - 0.00991319444 = 0.99008680556
  //   h = 1.00: (0.1/4.0)^2 = 0.000625      -> 1 - 0.00356875    = 0.99643125
  const double h[] = {0.05, 0.10, 0.20, 0.27, 0.30, 0.40, 0.60, 1.00};
  const double want[] = {0.95104595336, 0.95104595336, 0.95104595336, 0.95104595336,
                         0.96034722222, 0.9776953125,  0.99008680556, 0.99643125};
  for (int i = 0; i < 8; ++i) {
    EXPECT_NEAR(pvcoat::aero::ground_effect_compensation_ratio(1.0, h[i], h_des, p), want[i], 1e-10)
        << "h = " << h[i];
  }
}

TEST(CompensationRatio, ClippingHoldsBelowDesiredHeightAndCurveIsMonotone) {
  const GroundEffectCompensationParams<double> p;
  const double at_des = pvcoat::aero::ground_effect_compensation_ratio(0.8, 0.27, 0.27, p);
  double prev = 0;
  for (int i = 1; i <= 200; ++i) {
    const double h = 0.005 * i;
    const double r = pvcoat::aero::ground_effect_compensation_ratio(0.8, h, 0.27, p);
    if (h <= 0.27) {
      EXPECT_EQ(r, at_des) << h;  // constant below h_des: no extra thrust cut
    }
    EXPECT_GE(r, prev);  // never decreasing with height
    prev = r;
  }
}

TEST(CompensationRatio, AlwaysFiniteAndWithinDocumentedBounds) {
  const GroundEffectCompensationParams<double> p;
  // Documented floor: max(0.5, 1 - 5.71 (0.1 / 0.4)^2) = max(0.5, 0.643125).
  EXPECT_NEAR(p.ratio_floor(), 0.643125, 1e-15);
  const double inf = std::numeric_limits<double>::infinity(), nan = std::nan("");
  const double vals[] = {nan, -inf, -1.0, 0.0, 1e-300, 0.01, 0.1, 0.27, 0.5, 1.0, 2.0, 1e300, inf};
  for (double a : vals) {
    for (double h : vals) {
      for (double hd : vals) {
        const double r = pvcoat::aero::ground_effect_compensation_ratio(a, h, hd, p);
        EXPECT_TRUE(std::isfinite(r));
        EXPECT_GE(r, p.ratio_floor());
        EXPECT_LE(r, 1.0);
      }
    }
  }
  // The floor is reached at the surface with h_des = 0.
  EXPECT_NEAR(pvcoat::aero::ground_effect_compensation_ratio(1.0, 0.0, 0.0, p), 0.643125, 1e-15);
  // alpha clamps to 1; NaN in any input means no compensation.
  EXPECT_EQ(pvcoat::aero::ground_effect_compensation_ratio(5.0, 0.3, 0.27, p),
            pvcoat::aero::ground_effect_compensation_ratio(1.0, 0.3, 0.27, p));
  EXPECT_EQ(pvcoat::aero::ground_effect_compensation_ratio(nan, 0.3, 0.27, p), 1.0);
  // A steeper model with a high floor height: min_ratio takes over.
  GroundEffectCompensationParams<double> q;
  q.model.rho = 40.0;
  EXPECT_NEAR(q.ratio_floor(), 0.5, 0.0);
  EXPECT_NEAR(pvcoat::aero::ground_effect_compensation_ratio(1.0, 0.0, 0.0, q), 0.5, 0.0);
}

// ---------------------------------------------------------------------------
// The policy

/// Hand rotor positions of the paper vehicle (arm 0.17 m at 45 deg): +-0.17/sqrt 2.
Vector3<double> rotor_b(int i) {
  const double a = 0.17 / std::sqrt(2.0);
  const double sx[4] = {1, -1, -1, 1}, sy[4] = {-1, -1, 1, 1};
  return Vector3<double>(sx[i] * a, sy[i] * a, 0);
}

double hand_ratio(double alpha, double h) { return 1.0 - alpha * 5.71 * std::pow(0.1 / (4 * h), 2); }

TEST(GroundEffectCompensationPolicy, LevelHoverOverFlatPanel) {
  Panel<double> panel;
  ASSERT_EQ(panel.from_corners(rect(-0.55, 0.55, -1.15, 1.15, 0.1)), Status::kOk);
  GroundEffectCompensation<Panel<double>> comp(panel);
  ASSERT_TRUE(configure_paper(comp));
  const Vector3<double> p(0.05, -0.1, 0.35);  // 25 cm above the panel
  Vector4<double> ratio;
  ASSERT_EQ(comp.rotor_force_ratio(p, Quaternion<double>::Identity(), p, ratio), Status::kOk);
  EXPECT_TRUE(pvcoat::testing::near(ratio, Vector4<double>::Constant(0.9429), 1e-12));
  // Setpoint 5 cm higher: the rotors are below their desired height, so eq. (6)
  // uses h_des = 0.30 (the clipping).
  ASSERT_EQ(comp.rotor_force_ratio(p, Quaternion<double>::Identity(),
                                   p + Vector3<double>(0, 0, 0.05), ratio),
            Status::kOk);
  EXPECT_TRUE(pvcoat::testing::near(ratio, Vector4<double>::Constant(hand_ratio(1, 0.30)), 1e-12));
  // Disabled: no compensation.
  comp.set_enabled(false);
  ASSERT_EQ(comp.rotor_force_ratio(p, Quaternion<double>::Identity(), p, ratio), Status::kOk);
  EXPECT_EQ(ratio, Vector4<double>::Ones());
}


// Found by tests/fuzz/fuzz_ground_effect.cpp: rotor forces of mixed sign made
// the force-weighted T_out / T_in 4065 behind kOk. A rotor force is
// k_f w^2 >= 0, so a negative one is now kOutOfRange.
TEST(GroundEffectCompensationPolicy, BelievedThrustGainIsTheInverseRatioAndRefusesNegativeForces) {
  Panel<double> panel;
  ASSERT_EQ(panel.from_corners(rect(-0.55, 0.55, -1.15, 1.15, 0.1)), Status::kOk);
  GroundEffectCompensation<Panel<double>> comp(panel);
  ASSERT_TRUE(configure_paper(comp));
  const Vector3<double> p(0.05, -0.1, 0.35);  // every rotor at 25 cm: one ratio for all
  const Quaternion<double> q = Quaternion<double>::Identity();
  Vector4<double> ratio;
  ASSERT_EQ(comp.rotor_force_ratio(p, q, p, ratio), Status::kOk);
  double gain = -1;
  ASSERT_EQ(pvcoat::aero::believed_thrust_gain(comp, p, q, Vector4<double>(1, 2, 0, 4), gain), Status::kOk);
  EXPECT_NEAR(gain, 1.0 / ratio(0), 1e-12);  // eq. (5) is the inverse of eq. (6)
  gain = -1;
  EXPECT_EQ(pvcoat::aero::believed_thrust_gain(comp, p, q, Vector4<double>(1e-6, 1, -1, 0), gain),
            Status::kOutOfRange);
  EXPECT_EQ(pvcoat::aero::believed_thrust_gain(comp, p, q, Vector4<double>(1, std::nan(""), 1, 1), gain),
            Status::kNonFinite);
  EXPECT_EQ(pvcoat::aero::believed_thrust_gain(comp, p, q, Vector4<double>(0, 0, 0, 0), gain), Status::kDegenerate);
  EXPECT_EQ(gain, -1.0);
}
// Found by tests/fuzz/fuzz_ground_effect.cpp: four rotor forces of
// 4.9e-324 N (the smallest double) gave a gain of 2 with every ratio 0.66,
// outside [1, 1 / floor]: F / ratio was subnormal and rounded back to F.
template <typename S>
void expect_gain_of_tiny_forces_is_the_inverse_ratio() {
  Panel<S> panel;
  ASSERT_EQ(panel.from_centre(Vector3<S>(S(0), S(0), S(0.1)), S(1.1), S(2.3), S(0)), Status::kOk);
  GroundEffectCompensation<Panel<S>> comp(panel);
  ASSERT_EQ(comp.configure(pvcoat::aero::GroundEffectCompensationParams<S>{}, pvcoat::model::QuadrotorParams<S>{}),
            Status::kOk);
  const Vector3<S> p(S(0.05), S(-0.1), S(0.3));
  const Quaternion<S> q = Quaternion<S>::Identity();
  Vector4<S> ratio;
  ASSERT_EQ(comp.rotor_force_ratio(p, q, p, ratio), Status::kOk);
  ASSERT_LT(ratio.maxCoeff(), S(0.99));  // in ground effect: the check can fail
  const S tiny = std::numeric_limits<S>::denorm_min();
  const std::array<Vector4<S>, 3> forces = {Vector4<S>::Constant(tiny), Vector4<S>(tiny, S(3) * tiny, S(0), S(2) * tiny),
                                            Vector4<S>::Constant(std::numeric_limits<S>::min())};
  for (const Vector4<S>& f : forces) {
    S gain = S(-1);
    ASSERT_EQ(pvcoat::aero::believed_thrust_gain(comp, p, q, f, gain), Status::kOk);
    // The same weights at 1 N: the exact gain, independently of the scaling.
    const Vector4<S> w = f / f.maxCoeff();
    S ref_num = S(0);
    for (int i = 0; i < 4; ++i) ref_num += w(i) / ratio(i);
    EXPECT_NEAR(double(gain), double(ref_num / w.sum()), 8 * double(std::numeric_limits<S>::epsilon()));
  }
}
TEST(GroundEffectCompensationPolicy, BelievedThrustGainOfSubnormalForcesIsTheInverseRatio) {
  expect_gain_of_tiny_forces_is_the_inverse_ratio<float>();
  expect_gain_of_tiny_forces_is_the_inverse_ratio<double>();
}

TEST(GroundEffectCompensationPolicy, TiltedPanelAndRolledVehicleMatchHandGeometry) {
  // The paper's E2: surface tilted 12.4 deg, rising along +y.
  const double t = 12.4 * kPiD / 180.0;
  Corners c = {Vector3<double>(-1.15, -0.55 * std::cos(t), -0.55 * std::sin(t)),
               Vector3<double>(1.15, -0.55 * std::cos(t), -0.55 * std::sin(t)),
               Vector3<double>(1.15, 0.55 * std::cos(t), 0.55 * std::sin(t)),
               Vector3<double>(-1.15, 0.55 * std::cos(t), 0.55 * std::sin(t))};
  Panel<double> panel;
  ASSERT_EQ(panel.from_corners(c), Status::kOk);
  GroundEffectCompensation<Panel<double>> comp(panel);
  ASSERT_TRUE(configure_paper(comp));
  const Vector3<double> p(0, 0, 0.25);  // 25 cm above the panel centre (vertically)
  Vector4<double> ratio;
  ASSERT_EQ(comp.rotor_force_ratio(p, Quaternion<double>::Identity(), p, ratio), Status::kOk);
  for (int i = 0; i < 4; ++i) {
    // h_i = 0.25 - y_i tan(12.4 deg); all rotors fully over the panel.
    const double h = 0.25 - rotor_b(i).y() * std::tan(t);
    EXPECT_NEAR(ratio(i), hand_ratio(1.0, h), 1e-12) << i;
  }
  // Rolled 10 deg about x: rotor i moves to (x_i, y_i cos phi, y_i sin phi).
  const double phi = 10.0 * kPiD / 180.0;
  const Quaternion<double> q(Eigen::AngleAxisd(phi, Vector3<double>::UnitX()));
  ASSERT_EQ(comp.rotor_force_ratio(p, q, p, ratio), Status::kOk);
  for (int i = 0; i < 4; ++i) {
    const double y = rotor_b(i).y() * std::cos(phi), z = 0.25 + rotor_b(i).y() * std::sin(phi);
    EXPECT_NEAR(ratio(i), hand_ratio(1.0, z - y * std::tan(t)), 1e-12) << i;
  }
}

// The paper's Fig. 4 with the paper's vehicle: a 1.1 x 2.3 m panel yawed 15 deg,
// the vehicle (yaw 0) at the panel's edge with its front rotors over it. The
// offset is solved so that rotor 0 (front-right) sees alpha = 0.78; the other
// three must then be 1.0 (front-left), 0.0, 0.0 as in the figure.
TEST(GroundEffectCompensationPolicy, PaperFigure4WithThePaperVehicle) {
  const double yaw = 15.0 * kPiD / 180.0, r = 0.1;
  auto rot = [&](double x, double y) {
    return Vector3<double>(std::cos(yaw) * x - std::sin(yaw) * y, std::sin(yaw) * x + std::cos(yaw) * y, 0);
  };
  Panel<double> panel;
  ASSERT_EQ(panel.from_corners({rot(0, -1.15), rot(1.1, -1.15), rot(1.1, 1.15), rot(0, 1.15)}),
            Status::kOk);
  // Hand: 1 - segment(u r) / (pi r^2) = 0.78 solved for u by bisection (hand formula).
  double lo = 0, hi = 1;
  for (int k = 0; k < 100; ++k) {
    const double u = 0.5 * (lo + hi);
    (1.0 - hand_segment(r, u * r) / (kPiD * r * r) < 0.78 ? lo : hi) = u;
  }
  const double d = 0.5 * (lo + hi) * r;  // rotor 0's depth inside the panel's left edge
  // Rotor 0 at body (a, -a): place the vehicle so that its inward distance to the
  // edge line x' = 0 (rotated frame) is d: (p + rotor_b(0)) . (cos yaw, sin yaw) = d.
  const Vector3<double> n_in(std::cos(yaw), std::sin(yaw), 0);
  const double px = (d - rotor_b(0).dot(n_in)) / std::cos(yaw);
  const Vector3<double> p(px, 0, 0.25);
  GroundEffectCompensation<Panel<double>> comp(panel);
  ASSERT_TRUE(configure_paper(comp));
  Vector4<double> ratio;
  ASSERT_EQ(comp.rotor_force_ratio(p, Quaternion<double>::Identity(), p, ratio), Status::kOk);
  const double alpha[4] = {0.78, 0.0, 0.0, 1.0};
  for (int i = 0; i < 4; ++i) {
    pvcoat::geometry::RotorView<double> v;
    ASSERT_EQ(panel.rotor_view(p + rotor_b(i), r, v), Status::kOk);
    EXPECT_NEAR(v.alpha, alpha[i], 1e-9) << i;
    EXPECT_NEAR(ratio(i), hand_ratio(alpha[i], 0.25), 1e-9) << i;
  }
}

TEST(GroundEffectCompensationPolicy, NoPanelUnderThePlaneAndHalvesEqualWhole) {
  PanelArray<double, 4> whole, halves;
  ASSERT_EQ(whole.add_from_corners(rect(-1, 1, -0.5, 0.5)), Status::kOk);
  ASSERT_EQ(halves.add_from_corners(rect(-1, 0.02, -0.5, 0.5)), Status::kOk);
  ASSERT_EQ(halves.add_from_corners(rect(0.02, 1, -0.5, 0.5)), Status::kOk);
  GroundEffectCompensation<PanelArray<double, 4>> cw(whole), ch(halves);
  ASSERT_TRUE(configure_paper(cw));
  ASSERT_TRUE(configure_paper(ch));
  SplitMix rng(17);
  for (int k = 0; k < 200; ++k) {
    const Vector3<double> p(rng.uniform(-1.3, 1.3), rng.uniform(-0.8, 0.8), rng.uniform(0.12, 0.6));
    const Vector3<double> pd = p + Vector3<double>(0, 0, rng.uniform(-0.1, 0.1));
    const Quaternion<double> q(Eigen::AngleAxisd(rng.uniform(-0.3, 0.3), Vector3<double>(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)).normalized()));
    Vector4<double> a, b;
    ASSERT_EQ(cw.rotor_force_ratio(p, q, pd, a), Status::kOk);
    ASSERT_EQ(ch.rotor_force_ratio(p, q, pd, b), Status::kOk);
    EXPECT_TRUE(pvcoat::testing::near(a, b, 1e-12));
  }
  Vector4<double> ratio;
  // Far from every panel, and under the panel plane: no compensation.
  ASSERT_EQ(cw.rotor_force_ratio(Vector3<double>(5, 5, 0.3), Quaternion<double>::Identity(),
                                 Vector3<double>(5, 5, 0.3), ratio),
            Status::kOk);
  EXPECT_EQ(ratio, Vector4<double>::Ones());
  ASSERT_EQ(cw.rotor_force_ratio(Vector3<double>(0, 0, -0.3), Quaternion<double>::Identity(),
                                 Vector3<double>(0, 0, 0.3), ratio),
            Status::kOk);
  EXPECT_EQ(ratio, Vector4<double>::Ones());
  // The "none" surface.
  GroundEffectCompensation<pvcoat::geometry::NoSurface<double>> none;
  ASSERT_TRUE(configure_paper(none));
  ASSERT_EQ(none.rotor_force_ratio(Vector3<double>(0, 0, 0.3), Quaternion<double>::Identity(),
                                   Vector3<double>(0, 0, 0.3), ratio),
            Status::kOk);
  EXPECT_EQ(ratio, Vector4<double>::Ones());
}

TEST(GroundEffectCompensationPolicy, BadInputGivesStatusAndLeavesRatio) {
  Panel<double> panel;
  ASSERT_EQ(panel.from_corners(rect(-1, 1, -1, 1)), Status::kOk);
  GroundEffectCompensation<Panel<double>> comp(panel);
  ASSERT_TRUE(configure_paper(comp));
  const Vector4<double> sentinel(0.1, 0.2, 0.3, 0.4);
  Vector4<double> ratio = sentinel;
  const Vector3<double> p(0, 0, 0.25), bad(0, std::nan(""), 0.25);
  const Quaternion<double> I = Quaternion<double>::Identity();
  EXPECT_EQ(comp.rotor_force_ratio(bad, I, p, ratio), Status::kNonFinite);
  EXPECT_EQ(comp.rotor_force_ratio(p, I, bad, ratio), Status::kNonFinite);
  EXPECT_EQ(comp.rotor_force_ratio(p, Quaternion<double>(std::nan(""), 0, 0, 0), p, ratio),
            Status::kNonFinite);
  EXPECT_EQ(comp.rotor_force_ratio(p, Quaternion<double>(2, 0, 0, 0), p, ratio),
            Status::kInvalidParameter);
  EXPECT_EQ(ratio, sentinel);
  // Invalid parameters are refused and the old ones kept.
  GroundEffectCompensationParams<double> bp;
  bp.model.rotor_radius_m = 0.0;
  EXPECT_EQ(comp.configure(bp), Status::kInvalidParameter);
  bp = GroundEffectCompensationParams<double>{};
  bp.min_ratio = 0.0;
  EXPECT_EQ(comp.configure(bp), Status::kInvalidParameter);
  bp = GroundEffectCompensationParams<double>{};
  bp.model.rho = std::nan("");
  EXPECT_EQ(comp.configure(bp), Status::kNonFinite);
  EXPECT_EQ(comp.params().model.rotor_radius_m, 0.10);
  EXPECT_EQ(comp.params().model.rho, 5.71);
}

/// The entry for checked inputs (the cascade's) gives the checked entry's
/// ratios bit for bit, still refuses an unconfigured policy and still obeys
/// the runtime switch.
template <typename S>
void expect_checked_entry_is_the_same_function() {
  PanelArray<S, 4> a;
  for (int k = 0; k < 2; ++k) {
    const Corners c = rect(-1.2 + 1.2 * k, -0.05 + 1.2 * k, -0.5, 0.6, 0.03 * k);
    std::array<Vector3<S>, 4> cs;
    for (std::size_t i = 0; i < 4; ++i) cs[i] = c[i].template cast<S>();
    ASSERT_EQ(a.add_from_corners(cs), Status::kOk);
  }
  GroundEffectCompensation<PanelArray<S, 4>> comp(a);
  Vector4<S> r0 = Vector4<S>::Zero();
  EXPECT_EQ(comp.rotor_force_ratio_checked(Vector3<S>(S(0), S(0), S(0.3)), Quaternion<S>::Identity(),
                                           Vector3<S>(S(0), S(0), S(0.3)), r0),
            Status::kNotInitialized);
  EXPECT_EQ(r0, Vector4<S>::Zero());
  ASSERT_TRUE(configure_paper(comp));
  SplitMix rng(29);
  int compensated = 0;
  for (int k = 0; k < 500; ++k) {
    const Vector3<S> p(S(rng.uniform(-1.4, 1.4)), S(rng.uniform(-0.7, 0.8)), S(rng.uniform(0.05, 0.6)));
    const Vector3<S> pd = p + Vector3<S>(S(rng.uniform(-0.05, 0.05)), S(0), S(rng.uniform(-0.1, 0.1)));
    const Vector3<S> axis = Vector3<S>(S(rng.uniform(-1, 1)), S(rng.uniform(-1, 1)), S(1)).normalized();
    Quaternion<S> q(Eigen::AngleAxis<S>(S(rng.uniform(-0.4, 0.4)), axis));
    q.normalize();  // as control::Cascade::step passes it
    Vector4<S> checked, prechecked;
    ASSERT_EQ(comp.rotor_force_ratio(p, q, pd, checked), Status::kOk);
    ASSERT_EQ(comp.rotor_force_ratio_checked(p, q, pd, prechecked), Status::kOk);
    ASSERT_TRUE(checked == prechecked) << k;
    if (checked.minCoeff() < S(1)) ++compensated;
  }
  EXPECT_GT(compensated, 100);  // the draws do reach the panels
  comp.set_enabled(false);
  Vector4<S> off = Vector4<S>::Zero();
  const Vector3<S> p(S(0), S(0), S(0.2));
  ASSERT_EQ(comp.rotor_force_ratio_checked(p, Quaternion<S>::Identity(), p, off), Status::kOk);
  EXPECT_EQ(off, Vector4<S>::Ones());
}

TEST(GroundEffectCompensationPolicy, CheckedInputEntryMatchesTheCheckingOneBitForBit) {
  expect_checked_entry_is_the_same_function<double>();
  expect_checked_entry_is_the_same_function<float>();
}

TEST(GroundEffectCompensationPolicy, FloatAgreesWithDoubleAndDoesNotAllocate) {
  PanelArray<double, 4> ad;
  PanelArray<float, 4> af;
  for (int k = 0; k < 4; ++k) {
    const Corners c = rect(-1.2 + 0.6 * k, -0.65 + 0.6 * k, -0.5, 0.6, 0.02 * k);
    std::array<Vector3<float>, 4> cf;
    for (std::size_t i = 0; i < 4; ++i) cf[i] = c[i].cast<float>();
    ASSERT_EQ(ad.add_from_corners(c), Status::kOk);
    ASSERT_EQ(af.add_from_corners(cf), Status::kOk);
  }
  GroundEffectCompensation<PanelArray<double, 4>> cd(ad);
  ASSERT_TRUE(configure_paper(cd));
  GroundEffectCompensation<PanelArray<float, 4>> cf(af);
  ASSERT_TRUE(configure_paper(cf));
  SplitMix rng(23);
  for (int k = 0; k < 300; ++k) {
    const Vector3<double> p(rng.uniform(-1.4, 1.4), rng.uniform(-0.7, 0.8), rng.uniform(0.1, 0.6));
    const Vector3<double> pd = p + Vector3<double>(0, 0, rng.uniform(-0.1, 0.1));
    const Quaternion<double> q(Eigen::AngleAxisd(rng.uniform(-0.3, 0.3), Vector3<double>::UnitY()));
    Vector4<double> rd;
    Vector4<float> rf;
    ASSERT_EQ(cd.rotor_force_ratio(p, q, pd, rd), Status::kOk);
    ASSERT_EQ(cf.rotor_force_ratio(p.cast<float>(), q.cast<float>(), pd.cast<float>(), rf), Status::kOk);
    // d ratio / d alpha <= rho (r/4h_min)^2 = 0.36; alpha agrees to 5e-5 (geometry
    // test), heights to ~1e-6: 2e-5 bounds the difference.
    EXPECT_TRUE(pvcoat::testing::near(rf, rd, 2e-5)) << k;
  }
  Vector4<double> ratio;
  double sum = 0;
  const std::size_t n = pvcoat::testing::allocations_in([&] {
    for (int i = 0; i < 100; ++i) {
      const Vector3<double> p(-1.3 + 0.026 * i, 0.1, 0.3);
      (void)cd.rotor_force_ratio(p, Quaternion<double>::Identity(), p, ratio);
      sum += ratio.sum();
    }
  });
  EXPECT_EQ(n, 0u);
  EXPECT_GT(sum, 0.0);
}

// ---------------------------------------------------------------------------
// rho fit

constexpr double kWeight = 1.56 * 9.81;

std::vector<HoverSample<double>> synthetic(double rho, const std::vector<double>& h, double noise_rel,
                                           SplitMix* rng) {
  std::vector<HoverSample<double>> s;
  for (double hj : h) {
    const double t_in = kWeight * (1.0 - rho * std::pow(0.1 / (4 * hj), 2));
    s.push_back({hj, t_in + (rng ? noise_rel * kWeight * rng->normal() : 0.0), kWeight});
  }
  return s;
}

TEST(RhoFit, NoiselessDataGiveRhoExactly) {
  std::vector<double> h;
  for (int j = 0; j < 10; ++j) h.push_back(0.15 + 0.05 * j);
  const auto s = synthetic(5.71, h, 0.0, nullptr);
  RhoFit<double> f;
  ASSERT_EQ(pvcoat::aero::fit_rho(s.data(), static_cast<int>(s.size()), 0.1, f), Status::kOk);
  EXPECT_NEAR(f.rho, 5.71, 1e-12);
  EXPECT_NEAR(f.residual_rms_n, 0.0, 1e-12);
  EXPECT_EQ(f.samples, 10);
  EXPECT_EQ(f.informative_samples, 8);  // h <= 0.5 m
}

// Realistic thrust data: 16 heights from 0.15 to 0.60 m (3 cm steps), three
// 10 s hovers at each (8 min of flight, one battery). Each hover's T_in is the
// mean of 500 logged thrust commands (50 Hz) with 2.5 % of m g instantaneous
// fluctuation (turbulence and control activity), correlated over 50 ms
// (AR(1), the position loop's bandwidth) — the noise the paper's procedure sees.
std::vector<HoverSample<double>> realistic(double rho, SplitMix& rng) {
  std::vector<HoverSample<double>> s;
  const double dt = 0.02, tau = 0.05, sigma = 0.025 * kWeight;
  const double phi = std::exp(-dt / tau), drive = sigma * std::sqrt(1 - phi * phi);
  for (int j = 0; j < 16; ++j) {
    const double h = 0.15 + 0.03 * j;
    for (int rep = 0; rep < 3; ++rep) {
      double e = sigma * rng.normal(), sum = 0;
      for (int k = 0; k < 500; ++k) {
        sum += kWeight * (1.0 - rho * std::pow(0.1 / (4 * h), 2)) + e;
        e = phi * e + drive * rng.normal();
      }
      s.push_back({h, sum / 500, kWeight});
    }
  }
  return s;
}

TEST(RhoFit, RecoversRhoWithinTwoPercentFromRealisticNoise) {
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    SplitMix rng(seed);
    const auto s = realistic(5.71, rng);
    RhoFit<double> f;
    ASSERT_EQ(pvcoat::aero::fit_rho(s.data(), static_cast<int>(s.size()), 0.1, f), Status::kOk);
    EXPECT_NEAR(f.rho, 5.71, 0.02 * 5.71) << "seed " << seed;
    // The reported standard error is a usable uncertainty: the truth lies
    // within 4 of them.
    EXPECT_LT(std::abs(f.rho - 5.71), 4 * f.sigma_rho) << "seed " << seed;
  }
}

TEST(RhoFit, StandardErrorMatchesTheSpreadOverSeeds) {
  std::vector<double> h;
  for (int j = 0; j < 16; ++j) h.push_back(0.15 + 0.03 * j);
  double sum = 0, sum2 = 0, se = 0;
  const int n = 400;
  for (int k = 0; k < n; ++k) {
    SplitMix rng(1000 + static_cast<std::uint64_t>(k));
    const auto s = synthetic(5.71, h, 0.004, &rng);
    RhoFit<double> f;
    ASSERT_EQ(pvcoat::aero::fit_rho(s.data(), static_cast<int>(s.size()), 0.1, f), Status::kOk);
    sum += f.rho;
    sum2 += f.rho * f.rho;
    se += f.sigma_rho;
  }
  const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
  // Unbiased (the model is linear in rho): the mean is within 4 sd/sqrt(n).
  EXPECT_NEAR(mean, 5.71, 4 * sd / std::sqrt(double(n)));
  // The mean standard error matches the observed spread to within the
  // sampling error of a 400-sample sd (~3.5 %) plus the bias of sqrt(s^2) (~2 %).
  EXPECT_NEAR(se / n / sd, 1.0, 0.12);
}

TEST(RhoFit, DegenerateDataGiveStatusesAndLeaveOutput) {
  RhoFit<double> f;
  f.rho = -7;
  std::vector<double> high = {1.0, 1.2, 1.5, 2.0};  // all far from the surface (h > 5 r)
  auto s = synthetic(5.71, high, 0.0, nullptr);
  EXPECT_EQ(pvcoat::aero::fit_rho(s.data(), 4, 0.1, f), Status::kDegenerate);
  s = synthetic(5.71, {0.2, 0.3}, 0.0, nullptr);
  EXPECT_EQ(pvcoat::aero::fit_rho(s.data(), 2, 0.1, f), Status::kDegenerate);  // too few
  s = synthetic(5.71, {0.2, 0.3, 0.4}, 0.0, nullptr);
  EXPECT_EQ(pvcoat::aero::fit_rho(s.data(), 3, 0.0, f), Status::kInvalidParameter);
  EXPECT_EQ(pvcoat::aero::fit_rho(s.data(), 3, std::nan(""), f), Status::kNonFinite);
  auto bad = s;
  bad[1].thrust_in_n = std::nan("");
  EXPECT_EQ(pvcoat::aero::fit_rho(bad.data(), 3, 0.1, f), Status::kNonFinite);
  bad = s;
  bad[0].h_m = 0.0;
  EXPECT_EQ(pvcoat::aero::fit_rho(bad.data(), 3, 0.1, f), Status::kInvalidParameter);
  bad = s;
  bad[2].weight_n = -1.0;
  EXPECT_EQ(pvcoat::aero::fit_rho(bad.data(), 3, 0.1, f), Status::kInvalidParameter);
  const auto flat = synthetic(0.0, {0.2, 0.3, 0.4}, 0.0, nullptr);  // no ground effect at all
  EXPECT_EQ(pvcoat::aero::fit_rho(flat.data(), 3, 0.1, f), Status::kDegenerate);
  EXPECT_EQ(pvcoat::aero::fit_rho(static_cast<const HoverSample<double>*>(nullptr), 3, 0.1, f),
            Status::kDegenerate);
  EXPECT_EQ(f.rho, -7.0);
}

// Found by tests/fuzz/fuzz_ground_effect.cpp: a sample at h = 1e308 m with
// m g = 1e308 N has x = 0, so rho stayed finite while its residual (1e306 N)
// squared to inf, and the fit returned kOk with an infinite RMS and sigma.
TEST(RhoFit, SampleOutsideThePhysicalRangeIsRejectedNotAnInfiniteResidual) {
  std::vector<double> h;
  for (int j = 0; j < 8; ++j) h.push_back(0.15 + 0.05 * j);
  auto s = synthetic(5.71, h, 0.0, nullptr);
  // Far from the surface the model has no ground effect (x = (r / 4h)^2 ~ 0):
  // a 1 km sample (inside the range) leaves the noiseless fit exact.
  s.push_back(synthetic(5.71, {1e3}, 0.0, nullptr)[0]);
  RhoFit<double> f;
  ASSERT_EQ(pvcoat::aero::fit_rho(s.data(), static_cast<int>(s.size()), 0.1, f), Status::kOk);
  EXPECT_NEAR(f.rho, 5.71, 1e-9);
  EXPECT_NEAR(f.residual_rms_n, 0.0, 1e-9);
  RhoFit<double> g;
  g.rho = -7;
  auto far = s;
  far.back() = {std::numeric_limits<double>::max(), std::numeric_limits<double>::max(),
                0.965 * std::numeric_limits<double>::max()};
  EXPECT_EQ(pvcoat::aero::fit_rho(far.data(), static_cast<int>(far.size()), 0.1, g), Status::kOutOfRange);
  far.back() = {0.3, 2e7, 2e7};  // beyond the 1e7 N thrust bound
  EXPECT_EQ(pvcoat::aero::fit_rho(far.data(), static_cast<int>(far.size()), 0.1, g), Status::kOutOfRange);
  far.back() = {1e-4, kWeight, kWeight};  // below 1 mm
  EXPECT_EQ(pvcoat::aero::fit_rho(far.data(), static_cast<int>(far.size()), 0.1, g), Status::kOutOfRange);
  EXPECT_EQ(pvcoat::aero::fit_rho(s.data(), static_cast<int>(s.size()), 1e308, g), Status::kInvalidParameter);
  EXPECT_EQ(g.rho, -7.0);
}

TEST(RhoFit, FloatAgreesWithDoubleAndDoesNotAllocate) {
  SplitMix rng(5);
  const auto s = realistic(5.71, rng);
  std::array<HoverSample<double>, 48> sd;
  std::array<HoverSample<float>, 48> sf;
  for (std::size_t j = 0; j < 48; ++j) {
    sd[j] = s[j];
    sf[j] = {float(s[j].h_m), float(s[j].thrust_in_n), float(s[j].weight_n)};
  }
  RhoFit<double> fd;
  RhoFit<float> ff;
  std::size_t n = pvcoat::testing::allocations_in([&] {
    (void)pvcoat::aero::fit_rho(sd, 0.1, fd);
    (void)pvcoat::aero::fit_rho(sf, 0.1f, ff);
  });
  EXPECT_EQ(n, 0u);
  ASSERT_GT(fd.rho, 0.0);
  // m g - T_in is a difference of ~15 N numbers known to 1e-6 N in float:
  // relative error of the rho estimate ~1e-6 / (m g rho x) ~ 1e-5; 1e-3 is safe.
  EXPECT_NEAR(ff.rho, fd.rho, 1e-3 * fd.rho);
}

// ---------------------------------------------------------------------------
// Issue 20, item 13: accepted-but-absurd parameters and positions.

TEST(CheesemanBennett, ParametersAndHeightsOutsidePhysicalRangesAreRefused) {
  double ratio = 7;
  pvcoat::aero::GroundEffectParams<double> p;
  // rho = 0 with r = 1e308: (r / 4h)^2 = inf and 0 * inf = NaN behind kOk.
  p.rho = 0.0;
  p.rotor_radius_m = 1e308;
  EXPECT_EQ(p.validate(), Status::kInvalidParameter);
  EXPECT_EQ(pvcoat::aero::cheeseman_bennett_ratio(0.3, p, ratio), Status::kInvalidParameter);
  p = {};
  p.rho = 1e6;
  EXPECT_EQ(p.validate(), Status::kInvalidParameter);
  // rho = 0 puts the singular height at 0: a height of 1e-300 m squared is inf.
  p = {};
  p.rho = 0.0;
  EXPECT_EQ(pvcoat::aero::cheeseman_bennett_ratio(1e-300, p, ratio), Status::kOutOfRange);
  EXPECT_EQ(ratio, 7.0);
  // Without ground effect (rho = 0) eq. (5) is exactly 1 at any accepted height.
  ASSERT_EQ(pvcoat::aero::cheeseman_bennett_ratio(1e-3, p, ratio), Status::kOk);
  EXPECT_EQ(ratio, 1.0);
}

TEST(CompensationRatio, MinimumHeightWhoseSquareUnderflowsIsRefused) {
  GroundEffectCompensationParams<double> p;
  p.model.rho = 0.0;
  p.min_height_m = 1e-200;  // h_min^2 = 0: w = alpha / 0 = inf, 0 * inf = NaN
  EXPECT_EQ(p.validate(), Status::kInvalidParameter);
  // The plain function treats invalid parameters as no compensation (1), never NaN.
  EXPECT_EQ(pvcoat::aero::ground_effect_compensation_ratio(1.0, 1e-200, 1e-200, p), 1.0);
  p.min_height_m = 1e3;
  EXPECT_EQ(p.validate(), Status::kInvalidParameter);
  // rho = 0 inside the ranges: no ground effect, ratio 1 everywhere.
  p.min_height_m = 1e-3;
  ASSERT_EQ(p.validate(), Status::kOk);
  EXPECT_EQ(pvcoat::aero::ground_effect_compensation_ratio(1.0, 0.0, 0.0, p), 1.0);
}

TEST(GroundEffectCompensationPolicy, PositionsBeyondTheRangeAreRefusedAndTheRatioKept) {
  Panel<double> panel;
  ASSERT_EQ(panel.from_corners(rect(-1, 1, -1, 1)), Status::kOk);
  GroundEffectCompensation<Panel<double>> comp(panel);
  ASSERT_TRUE(configure_paper(comp));
  const Vector4<double> sentinel(0.1, 0.2, 0.3, 0.4);
  Vector4<double> ratio = sentinel;
  const Quaternion<double> I = Quaternion<double>::Identity();
  const double big = std::numeric_limits<double>::max() / 2;  // heights were +-inf
  const Vector3<double> p(0, 0, 0.25);
  EXPECT_EQ(comp.rotor_force_ratio(Vector3<double>(big, -big, 0.25), I, p, ratio), Status::kOutOfRange);
  EXPECT_EQ(comp.rotor_force_ratio(p, I, Vector3<double>(0, 0, big), ratio), Status::kOutOfRange);
  EXPECT_EQ(ratio, sentinel);
  // Inside: level over the middle of the panel at 0.25 m, alpha 1 and h = h_des,
  // eq. (6) is 1 - rho (r / 4h)^2 for every rotor.
  ASSERT_EQ(comp.rotor_force_ratio(p, I, p, ratio), Status::kOk);
  EXPECT_TRUE(pvcoat::testing::near(ratio, Vector4<double>::Constant(hand_ratio(1.0, 0.25)), 1e-12));
}

}  // namespace
