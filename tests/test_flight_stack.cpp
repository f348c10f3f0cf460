// Flight-stack integration (issue 19): one configuration path for the cascade
// and its policies, gain updates in flight, the loop counters, and the
// conventions at the boundary a flight stack crosses. Each test pins a defect
// found by integrating pvcoat into an autopilot; the expected values come from
// physics (m g), hand formulas (paper eq. (6)) or twin instances.
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <type_traits>

#include <gtest/gtest.h>

#include "pvcoat/aero.hpp"
#include "pvcoat/control.hpp"
#include "pvcoat/geometry.hpp"
#include "pvcoat/sim/random.hpp"
#include "pvcoat/interface.hpp"
#include "pvcoat/model.hpp"
#include "pvcoat/payload.hpp"
#include "pvcoat/sim/plant.hpp"
#include "support/cascade_compare.hpp"
#include "support/eigen_compare.hpp"

namespace pvcoat {
namespace {

using control::Cascade;
using control::CascadeConfig;
using control::CascadeOutput;
using control::PositionSetpoint;
using testing::near;

template <typename S>
class FlightStackTest : public ::testing::Test {};
using Scalars = ::testing::Types<float, double>;
TYPED_TEST_SUITE(FlightStackTest, Scalars, );

template <typename S>
constexpr bool kFloat = std::is_same<S, float>::value;

using testing::bit_equal;

/// A synthetic estimate sequence (no plant needed for twin comparisons): the
/// vehicle drifts 5 cm below and beside its setpoint and wobbles, so every
/// integrator moves.
template <typename S>
void state_at(int k, model::QuadrotorState<S>& x, PositionSetpoint<S>& sp) {
  const S t = S(k) * S(0.002);
  x = model::QuadrotorState<S>{};
  x.p_w = Vector3<S>(S(0.05) * std::sin(t), S(-0.03), S(0.25) - S(0.05));
  x.v_w = Vector3<S>(S(0.02) * std::cos(t), S(0), S(0.01));
  x.q_wb = Quaternion<S>(Eigen::AngleAxis<S>(S(0.04) * std::sin(S(5) * t),
                                             Vector3<S>(S(1), S(0.5), S(0.2)).normalized()));
  x.omega_b = Vector3<S>(S(0.1) * std::cos(S(5) * t), S(-0.05), S(0.02));
  sp = PositionSetpoint<S>{};
  sp.p_w = Vector3<S>(S(0), S(0), S(0.25));
  sp.yaw_rad = S(0.1);
}

template <typename S>
model::QuadrotorParams<S> two_kg_vehicle() {
  model::QuadrotorParams<S> p;
  p.mass_kg = S(2.0);
  p.omega_max_rad_s = S(1400);  // 9.7 N per rotor: hover at 50 %
  return p;
}

// --- 1. the "none" mass policy takes the vehicle's mass ----------------------

TYPED_TEST(FlightStackTest, DefaultCascadeHoversOnTheConfiguredVehiclesMass) {
  using S = TypeParam;
  const auto p = two_kg_vehicle<S>();
  Cascade<S> c;  // NoCompensation, ConstantMass: mass compensation on by default
  ASSERT_EQ(c.configure(p, CascadeConfig<S>{}), Status::kOk);
  model::QuadrotorState<S> x;
  x.p_w = Vector3<S>(S(0), S(0), S(1));
  PositionSetpoint<S> sp;
  sp.p_w = x.p_w;
  CascadeOutput<S> o;
  ASSERT_EQ(c.step(x, sp, S(0.002), o), Status::kOk);
  // At rest on the setpoint, level: T = m g (paper eq. (3)); the integrator is
  // still 0 (zero error). The four rotor forces carry it in equal parts.
  // Tolerance: a few ulp of 20 N (float 2e-6 N per ulp).
  const double mg = 2.0 * double(kGravity<S>);
  const double tol = kFloat<S> ? 1e-4 : 1e-12;
  EXPECT_EQ(o.mass_kg, S(2.0));
  EXPECT_NEAR(double(o.thrust_n), mg, tol);
  EXPECT_NEAR(double(o.force_n.sum()), mg, tol);
  EXPECT_EQ(c.mass_policy().mass_kg(), S(2.0));
  // Same with mass compensation switched off (the nominal mass): no jump
  // when the switch moves.
  c.set_mass_compensation_enabled(false);
  ASSERT_EQ(c.step(x, sp, S(0.002), o), Status::kOk);
  EXPECT_EQ(o.mass_kg, S(2.0));
}

TYPED_TEST(FlightStackTest, APinnedConstantMassStaysAndAFailedConfigureChangesNothing) {
  using S = TypeParam;
  // Pinned (a known payload, or a perfect estimate in an experiment): kept.
  Cascade<S> pinned(aero::NoCompensation<S>{}, payload::ConstantMass<S>(S(1.8)));
  ASSERT_EQ(pinned.configure(two_kg_vehicle<S>(), CascadeConfig<S>{}), Status::kOk);
  EXPECT_EQ(pinned.mass_policy().mass_kg(), S(1.8));
  EXPECT_TRUE(pinned.mass_policy().pinned());
  // A rejected configuration leaves the adopted mass alone.
  Cascade<S> c;
  ASSERT_EQ(c.configure(two_kg_vehicle<S>(), CascadeConfig<S>{}), Status::kOk);
  auto bad = two_kg_vehicle<S>();
  bad.mass_kg = S(3);
  bad.k_f = S(-1);
  EXPECT_EQ(c.configure(bad, CascadeConfig<S>{}), Status::kInvalidParameter);
  EXPECT_EQ(c.mass_policy().mass_kg(), S(2.0));
  CascadeConfig<S> bad_cfg;
  bad_cfg.attitude_rate_hz = S(333);  // not a divisor of 500 Hz
  auto heavier = two_kg_vehicle<S>();
  heavier.mass_kg = S(2.5);
  EXPECT_EQ(c.configure(heavier, bad_cfg), Status::kInvalidParameter);
  EXPECT_EQ(c.mass_policy().mass_kg(), S(2.0));
  EXPECT_EQ(c.nominal_mass_kg(), S(2.0));
  // adopt_vehicle_mass checks its input like set_mass_kg.
  payload::ConstantMass<S> m;
  EXPECT_EQ(m.adopt_vehicle_mass(std::numeric_limits<S>::quiet_NaN()), Status::kNonFinite);
  EXPECT_EQ(m.adopt_vehicle_mass(S(0)), Status::kInvalidParameter);
  EXPECT_EQ(m.mass_kg(), S(1.56));
}

// --- 2. the ground-effect compensation gets the vehicle; no silent rho -------

/// A wide panel tilted by `tilt` about world x (rising towards +y), centred
/// at the origin.
template <typename S>
geometry::Panel<S> tilted_panel(double tilt) {
  const double c = std::cos(tilt), s = std::sin(tilt);
  geometry::Panel<S> panel;
  const std::array<Vector3<S>, 4> corners = {
      Vector3<double>(-2, -1.5 * c, -1.5 * s).cast<S>(), Vector3<double>(2, -1.5 * c, -1.5 * s).cast<S>(),
      Vector3<double>(2, 1.5 * c, 1.5 * s).cast<S>(), Vector3<double>(-2, 1.5 * c, 1.5 * s).cast<S>()};
  EXPECT_EQ(panel.from_corners(corners), Status::kOk);
  return panel;
}

TYPED_TEST(FlightStackTest, CascadeGivesTheCompensationTheVehiclesRotorPositions) {
  using S = TypeParam;
  using Ge = aero::GroundEffectCompensation<geometry::Panel<S>>;
  const double tilt = 12.4 * 3.141592653589793 / 180.0;  // paper E2
  Ge ge(tilted_panel<S>(tilt));
  aero::GroundEffectCompensationParams<S> gp;
  gp.model.rho = S(4.2);  // this vehicle's own fit, not the paper's 5.71
  ASSERT_EQ(ge.configure(gp), Status::kOk);
  auto p = two_kg_vehicle<S>();
  p.arm_length_m = S(0.30);  // a larger frame than the paper's 0.17 m
  Cascade<S, Ge> c(ge, payload::ConstantMass<S>{});
  ASSERT_EQ(c.configure(p, CascadeConfig<S>{}), Status::kOk);
  for (int i = 0; i < 4; ++i) {
    EXPECT_TRUE(near(c.compensation().rotors().position_b(std::size_t(i)), p.rotor_position_b(i),
                     0.0))
        << "rotor " << i;
  }
  // Level at 25 cm above the panel's centre line: rotor i is at height
  // h_i = 0.25 - y_i tan(tilt) (vertical distance to the plane), fully over
  // the panel, so eq. (6) gives 1 - rho (r / 4 h_i)^2 with h_des = h (setpoint
  // = estimate). Hand formula in double; float rounding of the plane and the
  // pose stays below 1e-5.
  model::QuadrotorState<S> x;
  x.p_w = Vector3<S>(S(0), S(0), S(0.25));
  PositionSetpoint<S> sp;
  sp.p_w = x.p_w;
  CascadeOutput<S> o;
  ASSERT_EQ(c.step(x, sp, S(0.002), o), Status::kOk);
  EXPECT_EQ(o.compensation_status, Status::kOk);
  const double arm = 0.30 / std::sqrt(2.0);
  const double y[4] = {-arm, -arm, arm, arm};  // paper numbering: 0 FR, 1 BR, 2 BL, 3 FL
  for (int i = 0; i < 4; ++i) {
    const double h = 0.25 - y[i] * std::tan(tilt);
    const double expected = 1.0 - 4.2 * std::pow(0.10 / (4.0 * h), 2);
    EXPECT_NEAR(double(o.force_ratio(i)), expected, kFloat<S> ? 1e-5 : 1e-12) << "rotor " << i;
  }
}

TYPED_TEST(FlightStackTest, AnUnconfiguredCompensationFliesUncompensatedAndSaysSo) {
  using S = TypeParam;
  using Ge = aero::GroundEffectCompensation<geometry::Panel<S>>;
  // No configure(params): the paper's rho must not be used behind the user's back.
  Cascade<S, Ge> c(Ge(tilted_panel<S>(0.0)), payload::ConstantMass<S>{});
  Cascade<S> none;
  ASSERT_EQ(c.configure(two_kg_vehicle<S>(), CascadeConfig<S>{}), Status::kOk);
  ASSERT_EQ(none.configure(two_kg_vehicle<S>(), CascadeConfig<S>{}), Status::kOk);
  EXPECT_FALSE(c.compensation().configured());
  for (int k = 0; k < 50; ++k) {
    model::QuadrotorState<S> x;
    PositionSetpoint<S> sp;
    state_at(k, x, sp);
    CascadeOutput<S> a, b;
    ASSERT_EQ(c.step(x, sp, S(0.002), a), Status::kOk);
    ASSERT_EQ(none.step(x, sp, S(0.002), b), Status::kOk);
    EXPECT_EQ(a.compensation_status, Status::kNotInitialized);
    EXPECT_EQ(a.force_ratio, Vector4<S>::Ones());
    // Apart from the status, exactly the uncompensated cascade.
    b.compensation_status = Status::kNotInitialized;
    EXPECT_TRUE(bit_equal(a, b)) << "step " << k;
  }
  // Standalone, the policy refuses until both halves are set.
  Ge ge(tilted_panel<S>(0.0));
  Vector4<S> ratio = Vector4<S>::Constant(S(0.3));
  const Vector3<S> p(S(0), S(0), S(0.25));
  const Quaternion<S> I = Quaternion<S>::Identity();
  EXPECT_EQ(ge.rotor_force_ratio(p, I, p, ratio), Status::kNotInitialized);
  ASSERT_EQ(ge.configure(aero::GroundEffectCompensationParams<S>{}), Status::kOk);
  EXPECT_EQ(ge.rotor_force_ratio(p, I, p, ratio), Status::kNotInitialized);
  EXPECT_EQ(ratio, Vector4<S>::Constant(S(0.3)));
  ASSERT_EQ(ge.set_vehicle(model::paper_vehicle<S>()), Status::kOk);
  EXPECT_EQ(ge.rotor_force_ratio(p, I, p, ratio), Status::kOk);
  // Rotors fully over a flat panel 25 cm below: 1 - 5.71 (0.1 / 1)^2 (eq. (6)).
  EXPECT_TRUE(near(ratio, Vector4<S>::Constant(S(1 - 5.71 * 0.01)), kFloat<S> ? 1e-6 : 1e-12));
}

TYPED_TEST(FlightStackTest, CompensationAndVehicleMustAgreeOnTheRotorRadius) {
  using S = TypeParam;
  using Ge = aero::GroundEffectCompensation<geometry::Panel<S>>;
  Ge ge(tilted_panel<S>(0.0));
  ASSERT_EQ(ge.configure(aero::GroundEffectCompensationParams<S>{}), Status::kOk);  // r = 0.10 m
  auto p = two_kg_vehicle<S>();
  p.rotor_radius_m = S(0.127);  // 10 in propellers
  Cascade<S, Ge> c(ge, payload::ConstantMass<S>{});
  const S nominal = c.nominal_mass_kg();
  EXPECT_EQ(c.configure(p, CascadeConfig<S>{}), Status::kInvalidParameter);
  EXPECT_EQ(c.nominal_mass_kg(), nominal);
  EXPECT_EQ(c.compensation().params().model.rotor_radius_m, S(0.10));
  // Either order: a vehicle first, then params with another radius.
  Ge g2(tilted_panel<S>(0.0));
  ASSERT_EQ(g2.set_vehicle(p), Status::kOk);
  EXPECT_EQ(g2.configure(aero::GroundEffectCompensationParams<S>{}), Status::kInvalidParameter);
  EXPECT_FALSE(g2.configured());
  aero::GroundEffectCompensationParams<S> gp;
  gp.model.rotor_radius_m = S(0.127);
  EXPECT_EQ(g2.configure(gp), Status::kOk);
  EXPECT_TRUE(g2.configured());
  // A compensation set up for the 10 in propellers first: the constructor's
  // paper vehicle (r = 0.10 m) is refused, the held command is still hover at
  // the nominal mass, and configure() with the right vehicle completes it.
  Ge g4(tilted_panel<S>(0.0));
  ASSERT_EQ(g4.configure(gp), Status::kOk);
  Cascade<S, Ge> c4(g4, payload::ConstantMass<S>{});
  EXPECT_FALSE(c4.compensation().configured());
  EXPECT_NEAR(double(c4.last_output().thrust_n), 1.56 * double(kGravity<S>), 1e-4);
  EXPECT_GT(c4.last_output().omega_rad_s.minCoeff(), S(500));
  ASSERT_EQ(c4.configure(p, CascadeConfig<S>{}), Status::kOk);
  EXPECT_TRUE(c4.compensation().configured());
  // The combined call changes nothing on failure.
  Ge g3(tilted_panel<S>(0.0));
  EXPECT_EQ(g3.configure(aero::GroundEffectCompensationParams<S>{}, p), Status::kInvalidParameter);
  EXPECT_FALSE(g3.configured());
}

// --- 5. gains in flight -------------------------------------------------------

template <typename S>
struct NewGains {
  control::PositionGains<S> position{};
  control::AttitudeGains<S> attitude{};
  control::RateGains<S> rate{};
  NewGains() {
    position.kp *= S(1.5);
    position.ki *= S(0.5);
    attitude.k_roll_pitch *= S(0.8);
    rate.kp *= S(1.2);
  }
};

TYPED_TEST(FlightStackTest, SetGainsKeepsIntegratorsAndTheScheduleAndUpdatesConfig) {
  using S = TypeParam;
  Cascade<S> a, b;  // a: set_gains; b: the same gains given stage by stage
  CascadeOutput<S> oa, ob;
  model::QuadrotorState<S> x;
  PositionSetpoint<S> sp;
  int k = 0;
  for (; k < 203; ++k) {  // 203: mid-way between two position updates
    state_at(k, x, sp);
    ASSERT_EQ(a.step(x, sp, S(0.002), oa), Status::kOk);
    ASSERT_EQ(b.step(x, sp, S(0.002), ob), Status::kOk);
  }
  const Vector3<S> i_pos = a.position().integral_m_s2();
  const Vector3<S> i_rate = a.rate().integral_rad_s2();
  ASSERT_GT(i_pos.norm(), S(1e-3));  // the integrators did move
  ASSERT_GT(i_rate.norm(), S(1e-6));
  const NewGains<S> g;
  ASSERT_EQ(a.set_gains(g.position, g.attitude, g.rate), Status::kOk);
  ASSERT_EQ(b.position().configure(g.position, b.position().limits()), Status::kOk);
  ASSERT_EQ(b.attitude().configure(g.attitude), Status::kOk);
  ASSERT_EQ(b.rate().configure(g.rate), Status::kOk);
  EXPECT_EQ(a.position().integral_m_s2(), i_pos);
  EXPECT_EQ(a.rate().integral_rad_s2(), i_rate);
  EXPECT_TRUE(bit_equal(a.last_output(), oa));  // the held command too
  EXPECT_EQ(a.config().position_gains.kp, g.position.kp);
  EXPECT_EQ(a.config().attitude_gains.k_roll_pitch, g.attitude.k_roll_pitch);
  EXPECT_EQ(a.config().rate_gains.kp, g.rate.kp);
  // From here on a and b fly bit-identically (and unlike a reset cascade).
  Cascade<S> reset_one = a;
  ASSERT_EQ(reset_one.configure(model::paper_vehicle<S>(), a.config()), Status::kOk);
  int differs_from_reset = 0;
  for (; k < 400; ++k) {
    state_at(k, x, sp);
    CascadeOutput<S> orr;
    ASSERT_EQ(a.step(x, sp, S(0.002), oa), Status::kOk);
    ASSERT_EQ(b.step(x, sp, S(0.002), ob), Status::kOk);
    ASSERT_EQ(reset_one.step(x, sp, S(0.002), orr), Status::kOk);
    EXPECT_TRUE(bit_equal(oa, ob)) << "step " << k;
    if (!bit_equal(oa, orr)) ++differs_from_reset;
  }
  EXPECT_GT(differs_from_reset, 0);
}

TYPED_TEST(FlightStackTest, BadGainsAreRefusedAndNothingChanges) {
  using S = TypeParam;
  Cascade<S> a, twin;
  CascadeOutput<S> oa, ot;
  model::QuadrotorState<S> x;
  PositionSetpoint<S> sp;
  int k = 0;
  for (; k < 101; ++k) {
    state_at(k, x, sp);
    ASSERT_EQ(a.step(x, sp, S(0.002), oa), Status::kOk);
    ASSERT_EQ(twin.step(x, sp, S(0.002), ot), Status::kOk);
  }
  const S nan = std::numeric_limits<S>::quiet_NaN();
  for (int kind = 0; kind < 6; ++kind) {
    NewGains<S> g;
    Status expected = Status::kInvalidParameter;
    switch (kind) {
      case 0: g.position.kp(0) = nan; expected = Status::kNonFinite; break;
      case 1: g.position.kd(2) = S(-1); break;
      case 2: g.attitude.k_yaw = S(-0.1); break;
      case 3: g.rate.kp(2) = nan; expected = Status::kNonFinite; break;
      case 4: g.rate.kp(0) = S(1e9); break;
      case 5: g.position.integral_limit_m_s2(1) = S(-1); break;
    }
    EXPECT_EQ(a.set_gains(g.position, g.attitude, g.rate), expected) << "kind " << kind;
    EXPECT_EQ(a.config().position_gains.kp, twin.config().position_gains.kp);
    EXPECT_EQ(a.config().rate_gains.kp, twin.config().rate_gains.kp);
    EXPECT_EQ(a.position().gains().kp, twin.position().gains().kp);
    EXPECT_EQ(a.attitude().gains().k_yaw, twin.attitude().gains().k_yaw);
    EXPECT_EQ(a.config().attitude_gains.k_yaw, twin.config().attitude_gains.k_yaw);
    EXPECT_EQ(a.rate().gains().kp, twin.rate().gains().kp);
  }
  for (; k < 300; ++k) {
    state_at(k, x, sp);
    ASSERT_EQ(a.step(x, sp, S(0.002), oa), Status::kOk);
    ASSERT_EQ(twin.step(x, sp, S(0.002), ot), Status::kOk);
    EXPECT_TRUE(bit_equal(oa, ot)) << "step " << k;
  }
}

// --- 6. loop cost on a Cortex-M ------------------------------------------------

TYPED_TEST(FlightStackTest, StagesRunEveryNthCommittedStepAndRejectedStepsDoNotCount) {
  using S = TypeParam;
  CascadeConfig<S> cfg;
  cfg.attitude_rate_hz = S(250);  // every 2nd step
  cfg.position_rate_hz = S(100);  // every 5th
  Cascade<S> c;
  ASSERT_EQ(c.configure(model::paper_vehicle<S>(), cfg), Status::kOk);
  int committed = 0;
  for (int k = 0; k < 1000; ++k) {
    model::QuadrotorState<S> x;
    PositionSetpoint<S> sp;
    state_at(k, x, sp);
    const bool reject = k % 7 == 3;  // a bad dt every 7th call
    CascadeOutput<S> o;
    const Status s = c.step(x, sp, reject ? S(-1) : S(0.002), o);
    if (reject) {
      EXPECT_EQ(s, Status::kNonPositiveStep);
      continue;
    }
    ASSERT_EQ(s, Status::kOk);
    const std::uint8_t expected =
        std::uint8_t(control::kStageRate | (committed % 2 == 0 ? control::kStageAttitude : 0) |
                     (committed % 5 == 0 ? control::kStagePosition : 0));
    EXPECT_EQ(o.stages, expected) << "committed step " << committed;
    ++committed;
  }
  // reset() starts the schedule again with every stage.
  c.reset();
  model::QuadrotorState<S> x;
  PositionSetpoint<S> sp;
  state_at(0, x, sp);
  CascadeOutput<S> o;
  ASSERT_EQ(c.step(x, sp, S(0.002), o), Status::kOk);
  EXPECT_EQ(o.stages, control::kStageRate | control::kStageAttitude | control::kStagePosition);
}

TEST(FlightStackFloat, PlaneFitThresholdIsInTheFitsScalar) {
  // A float fit must not carry a double (soft-double on a Cortex-M4F).
  static_assert(std::is_same<decltype(geometry::PlaneFitOptions<float>{}.min_normal_z), float>::value,
                "min_normal_z must be Scalar");
  // The threshold still decides: a plane at 80 deg (n_z = 0.174 < 0.259) is a wall.
  const double a = 80.0 * 3.141592653589793 / 180.0;
  const std::array<Vector3<float>, 4> wall = {
      Vector3<float>(0, 0, 0), Vector3<float>(1, 0, 0),
      Vector3<double>(1, std::cos(a), std::sin(a)).cast<float>(),
      Vector3<double>(0, std::cos(a), std::sin(a)).cast<float>()};
  geometry::Plane<float> plane;
  EXPECT_EQ(geometry::fit_plane(wall, plane), Status::kDegenerate);
  geometry::PlaneFitOptions<float> steep;
  steep.min_normal_z = 0.1f;
  float rms = 0;
  EXPECT_EQ(geometry::fit_plane(wall, plane, &rms, steep), Status::kOk);
  EXPECT_NEAR(plane.normal_w.z(), std::cos(a), 1e-6);
}

// --- 4. the boundary: NED/FRD, motor commands, IMU -> body --------------------

/// The same rotation (q or -q).
template <typename S>
::testing::AssertionResult same_rotation(const Quaternion<S>& a, const Quaternion<S>& b, double tol) {
  const double d = static_cast<double>(
      std::fmin((a.coeffs() - b.coeffs()).norm(), (a.coeffs() + b.coeffs()).norm()));
  if (d <= tol) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "quaternions differ by " << d << ": " << a.coeffs().transpose()
                                       << " vs " << b.coeffs().transpose();
}

TYPED_TEST(FlightStackTest, NedFrdConversionIsTheTwoFrameRotationsAndRoundTrips) {
  using S = TypeParam;
  // Independent statement of the two frames: the axes of one in the other.
  Matrix3<double> R_ne, R_fb;
  R_ne << 0, 1, 0, 1, 0, 0, 0, 0, -1;  // NED x = north = ENU y, NED z = down
  R_fb << 1, 0, 0, 0, -1, 0, 0, 0, -1;  // FRD y = right = -FLU y
  sim::Random rng(19);
  // Rounding: a few ulp of unit quantities and of 10 m positions.
  const double tq = kFloat<S> ? 1e-6 : 1e-15, tp = kFloat<S> ? 4e-6 : 1e-14;
  for (int k = 0; k < 500; ++k) {
    model::QuadrotorState<S> x;
    x.p_w = (10 * rng.normal_vector<3>()).cast<S>();
    x.v_w = rng.normal_vector<3>().cast<S>();
    const Eigen::Vector4d c = rng.normal_vector<4>();
    x.q_wb = Quaternion<S>(Eigen::Quaterniond(c(0), c(1), c(2), c(3)).normalized().cast<S>());
    x.omega_b = rng.normal_vector<3>().cast<S>();
    x.rotor_speed_rad_s = Vector4<S>(S(500), S(510), S(520), S(530));
    const interface::NedFrdState<S> y = interface::to_ned_frd(x);
    EXPECT_TRUE(near(y.p_ned.template cast<double>(), R_ne * x.p_w.template cast<double>(), tp));
    EXPECT_TRUE(near(y.v_ned.template cast<double>(), R_ne * x.v_w.template cast<double>(), tq));
    EXPECT_TRUE(near(y.omega_frd.template cast<double>(), R_fb * x.omega_b.template cast<double>(), tq));
    // R_ned_frd = R_ne R_enu_flu R_fb^T (R_fb = R_fb^T).
    const Matrix3<double> R = R_ne * x.q_wb.template cast<double>().toRotationMatrix() * R_fb;
    EXPECT_TRUE(near(y.q_ned_frd.template cast<double>().toRotationMatrix(), R, 4 * tq));
    EXPECT_EQ(y.rotor_speed_rad_s, x.rotor_speed_rad_s);
    const model::QuadrotorState<S> back = interface::from_ned_frd(y);
    EXPECT_EQ(back.p_w, x.p_w);  // a permutation and a sign: exact
    EXPECT_EQ(back.v_w, x.v_w);
    EXPECT_EQ(back.omega_b, x.omega_b);
    EXPECT_TRUE(same_rotation(back.q_wb, x.q_wb, 4 * tq));
  }
}

TYPED_TEST(FlightStackTest, SetpointYawConvertsAsTheAttitudeDoes) {
  using S = TypeParam;
  const double tq = kFloat<S> ? 2e-6 : 1e-14;
  for (double yaw = -3.1; yaw <= 3.1; yaw += 0.2) {
    control::PositionSetpoint<S> sp;
    sp.p_w = Vector3<S>(S(1), S(2), S(3));
    sp.a_w = Vector3<S>(S(0.1), S(-0.2), S(0.3));
    sp.yaw_rad = S(yaw);
    sp.yaw_rate_rad_s = S(0.4);
    const interface::NedPositionSetpoint<S> y = interface::to_ned(sp);
    EXPECT_GE(y.yaw_rad, -kPi<S>);
    EXPECT_LE(y.yaw_rad, kPi<S>);
    // A level vehicle with heading yaw in ENU is, in NED/FRD, level with
    // heading y.yaw_rad about NED z.
    const Quaternion<S> q_enu(Eigen::AngleAxis<S>(S(yaw), Vector3<S>::UnitZ()));
    const Quaternion<S> q_ned(Eigen::AngleAxis<S>(y.yaw_rad, Vector3<S>::UnitZ()));
    EXPECT_TRUE(same_rotation(interface::q_enu_flu_to_ned_frd(q_enu), q_ned, tq)) << yaw;
    EXPECT_EQ(y.yaw_rate_rad_s, S(-0.4));  // about up vs about down
    EXPECT_EQ(y.a_ned, Vector3<S>(S(-0.2), S(0.1), S(-0.3)));
    const control::PositionSetpoint<S> back = interface::from_ned(y);
    EXPECT_EQ(back.p_w, sp.p_w);
    EXPECT_NEAR(double(back.yaw_rad), yaw, kFloat<S> ? 1e-6 : 1e-14);
    EXPECT_EQ(back.yaw_rate_rad_s, sp.yaw_rate_rad_s);
  }
}

/// The textbook root of f u^2 + (1 - f) u = rel (PX4 THR_MDL_FAC model).
double px4_command(double rel, double f) {
  if (f == 0.0) return rel;
  return (-(1 - f) + std::sqrt((1 - f) * (1 - f) + 4 * f * rel)) / (2 * f);
}

TYPED_TEST(FlightStackTest, MotorCommandsRoundTripAndClampWithIdle) {
  using S = TypeParam;
  const double tol = kFloat<S> ? 2e-6 : 1e-13;
  for (double f : {0.0, 0.3, 1.0}) {
    interface::MotorCommandMap<S> map;
    interface::MotorCommandParams<S> p;
    p.omega_idle_rad_s = S(150);
    p.omega_max_rad_s = S(1195);
    p.thrust_model_factor = S(f);
    ASSERT_EQ(map.configure(p), Status::kOk);
    for (double u0 = 0.0; u0 <= 1.0; u0 += 0.05) {
      const Vector4<S> u(S(u0), S(u0 * 0.5), S(1 - u0), S(u0 * u0));
      Vector4<S> w, u_back;
      ASSERT_EQ(map.speed_from_command(u, w), Status::kOk);
      ASSERT_EQ(map.command_from_speed(w, u_back), Status::kOk);
      EXPECT_TRUE(near(u_back, u, tol)) << "f " << f;
      // The forward model by hand: thrust above idle is f u^2 + (1 - f) u of the span.
      const double rel = f * u0 * u0 + (1 - f) * u0;
      EXPECT_NEAR(double(w(0)), std::sqrt(150.0 * 150 + rel * (1195.0 * 1195 - 150.0 * 150)),
                  kFloat<S> ? 1e-3 : 1e-9);
    }
    Vector4<S> u;
    ASSERT_EQ(map.command_from_speed(Vector4<S>(S(0), S(100), S(1195), S(5000)), u), Status::kOk);
    EXPECT_EQ(u, Vector4<S>(S(0), S(0), S(1), S(1)));  // below idle: idle; above max: 1
  }
  interface::MotorCommandMap<S> map;
  Vector4<S> u = Vector4<S>::Constant(S(0.7));
  const S nan = std::numeric_limits<S>::quiet_NaN();
  EXPECT_EQ(map.command_from_speed(Vector4<S>(S(100), nan, S(0), S(0)), u), Status::kNonFinite);
  EXPECT_EQ(map.speed_from_command(Vector4<S>(S(0.1), S(0), nan, S(0)), u), Status::kNonFinite);
  EXPECT_EQ(u, Vector4<S>::Constant(S(0.7)));
  interface::MotorCommandParams<S> bad;
  bad.thrust_model_factor = S(1.5);
  EXPECT_EQ(map.configure(bad), Status::kInvalidParameter);
  bad = interface::MotorCommandParams<S>{};
  bad.omega_idle_rad_s = S(2000);  // above max
  EXPECT_EQ(map.configure(bad), Status::kInvalidParameter);
  EXPECT_EQ(map.params().omega_max_rad_s, S(1195));
}

TYPED_TEST(FlightStackTest, Px4ConventionHoverGivesTheHoverCommandOnEveryMotor) {
  using S = TypeParam;
  // The autopilot's side: NED/FRD, 1.5 m up, heading 30 deg east of north.
  const double yaw_ned = 30.0 * 3.141592653589793 / 180.0;
  interface::NedFrdState<S> est;
  est.p_ned = Vector3<S>(S(4), S(-2), S(-1.5));
  est.q_ned_frd = Quaternion<S>(Eigen::AngleAxis<S>(S(yaw_ned), Vector3<S>::UnitZ()));
  interface::NedPositionSetpoint<S> sp_ned;
  sp_ned.p_ned = est.p_ned;
  sp_ned.yaw_rad = S(yaw_ned);
  auto vehicle = model::paper_vehicle<S>();
  vehicle.omega_min_rad_s = S(200);  // armed idle
  Cascade<S> c;
  ASSERT_EQ(c.configure(vehicle, CascadeConfig<S>{}), Status::kOk);
  CascadeOutput<S> o;
  ASSERT_EQ(c.step(interface::from_ned_frd(est), interface::from_ned(sp_ned), S(0.002), o),
            Status::kOk);
  // Hover on the setpoint, heading kept: the desired attitude is the estimate's.
  EXPECT_TRUE(same_rotation(interface::q_enu_flu_to_ned_frd(o.q_des_wb), est.q_ned_frd,
                            kFloat<S> ? 2e-6 : 1e-14));
  const double thr_mdl_fac = 0.3;
  interface::MotorCommandMap<S> map;
  ASSERT_EQ(map.configure(interface::MotorCommandParams<S>::for_vehicle(vehicle, S(thr_mdl_fac))),
            Status::kOk);
  Vector4<S> u;
  ASSERT_EQ(map.command_from_speed(o.omega_rad_s, u), Status::kOk);
  // Each rotor carries m g / 4; relative to the idle..max thrust span.
  const double kf = double(vehicle.k_f), f_idle = kf * 200.0 * 200, f_max = kf * 1195.0 * 1195;
  const double rel = (1.56 * double(kGravity<S>) / 4 - f_idle) / (f_max - f_idle);
  const double expected = px4_command(rel, thr_mdl_fac);
  // Float: the hover thrust carries a few ulp of 15 N through sqrt and the model.
  EXPECT_TRUE(near(u.template cast<double>(), Eigen::Vector4d::Constant(expected),
                   kFloat<S> ? 2e-6 : 1e-12));
  std::printf("[figures] %s hover command %.4f (THR_MDL_FAC %.1f, idle 200 rad/s)\n",
              kFloat<S> ? "float " : "double", expected, thr_mdl_fac);
}

/// Rigid body with constant body rate: R(t) = R0 Exp(omega_b t), p(t) = p0 + v0 t.
struct RigidBody {
  Eigen::Quaterniond q0{Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.3, -0.5, 0.8).normalized())};
  Eigen::Vector3d p0{1.0, -2.0, 0.5}, v0{0.4, 0.1, -0.2}, omega_b{0.9, -1.3, 2.1};
  Eigen::Quaterniond q(double t) const {
    const double a = omega_b.norm() * t;
    return q0 * Eigen::Quaterniond(Eigen::AngleAxisd(a, omega_b.normalized()));
  }
  Eigen::Vector3d p(double t) const { return p0 + v0 * t; }
};

TYPED_TEST(FlightStackTest, ImuToBodyMatchesARigidBodyWithALeverArm) {
  using S = TypeParam;
  const RigidBody body;
  // IMU 8 cm forward, 3 cm right, 5 cm above the CoM, rotated 90 deg about body z.
  const Eigen::Vector3d arm_b(0.08, -0.03, 0.05);
  const Eigen::Quaterniond q_bi(Eigen::AngleAxisd(1.5707963267948966, Eigen::Vector3d::UnitZ()));
  // The IMU's world position is p(t) + R(t) arm; its velocity by central
  // difference (h = 1e-5 s: truncation h^2 |omega|^3 |arm| / 6 ~ 2e-12 m/s,
  // rounding 1e-16 / h ~ 1e-11 m/s).
  const auto p_imu = [&](double t) { return Eigen::Vector3d(body.p(t) + body.q(t) * arm_b); };
  const double h = 1e-5;
  const Eigen::Vector3d v_imu = (p_imu(h) - p_imu(-h)) / (2 * h);
  estimation::ImuState<S> x;
  x.q_wb = Quaternion<S>((body.q(0) * q_bi).cast<S>());  // the filter's q_wi
  x.p_w = p_imu(0).template cast<S>();
  x.v_w = v_imu.cast<S>();
  x.bg_b = Vector3<S>(S(0.01), S(-0.02), S(0.005));
  const Vector3<S> omega_m_i = (q_bi.conjugate() * body.omega_b).cast<S>() + x.bg_b;
  interface::ImuMounting<S> m;
  m.q_bi = Quaternion<S>(q_bi.cast<S>());
  m.p_bi_b = arm_b.cast<S>();
  model::QuadrotorState<S> b;
  ASSERT_EQ(interface::body_state_from_imu(x, omega_m_i, m, b), Status::kOk);
  const double tol = kFloat<S> ? 5e-6 : 1e-10;
  EXPECT_TRUE(near(b.p_w.template cast<double>(), body.p(0), tol));
  EXPECT_TRUE(near(b.v_w.template cast<double>(), body.v0, tol));
  EXPECT_TRUE(near(b.omega_b.template cast<double>(), body.omega_b, tol));
  EXPECT_TRUE(same_rotation(Quaternion<S>(body.q(0).cast<S>()), b.q_wb, tol));
  // Without the lever arm the velocity would be off by |omega x arm| = 0.2 m/s.
  EXPECT_GT((v_imu - body.v0).norm(), 0.1);
  // And back.
  estimation::ImuState<S> x2 = x;
  Vector3<S> omega_i;
  ASSERT_EQ(interface::imu_state_from_body(b, m, x2, omega_i), Status::kOk);
  EXPECT_TRUE(near(x2.p_w, x.p_w, tol));
  EXPECT_TRUE(near(x2.v_w, x.v_w, tol));
  EXPECT_TRUE(near(omega_i, (omega_m_i - x.bg_b).eval(), tol));
  // Bad input: Status, output untouched.
  const model::QuadrotorState<S> before = b;
  estimation::ImuState<S> bad = x;
  bad.v_w(1) = std::numeric_limits<S>::quiet_NaN();
  EXPECT_EQ(interface::body_state_from_imu(bad, omega_m_i, m, b), Status::kNonFinite);
  bad = x;
  bad.q_wb.coeffs() *= S(1.1);
  EXPECT_EQ(interface::body_state_from_imu(bad, omega_m_i, m, b), Status::kInvalidParameter);
  interface::ImuMounting<S> far = m;
  far.p_bi_b.x() = S(11);
  EXPECT_EQ(interface::body_state_from_imu(x, omega_m_i, far, b), Status::kInvalidParameter);
  EXPECT_EQ(b.p_w, before.p_w);
  EXPECT_EQ(b.v_w, before.v_w);
}

TEST(FlightStackTime, ControlStepIsTakenInDoubleBeforeTheCast) {
  // A filter clock 1e5 s after boot: float resolves 7.8 ms there.
  const double t_prev = 1e5, t = 1e5 + 0.002;
  float dt = -1.0f;
  ASSERT_EQ(interface::control_step_s(t, t_prev, dt), Status::kOk);
  EXPECT_NEAR(dt, 0.002f, 1e-9f);
  EXPECT_NE(static_cast<float>(t) - static_cast<float>(t_prev), 0.002f);  // the naive cast
  EXPECT_EQ(interface::control_step_s(t_prev, t, dt), Status::kOutOfOrder);
  EXPECT_EQ(interface::control_step_s(std::nan(""), t, dt), Status::kNonFinite);
  EXPECT_NEAR(dt, 0.002f, 1e-9f);
}

// --- 3. the airframe: rotor positions and spin directions ----------------------

template <typename S>
model::QuadrotorParams<S> px4_vehicle() {
  model::QuadrotorParams<S> p;
  p.airframe = model::px4_quad_x(p.arm_length_m);
  return p;
}

/// An H frame: long and narrow (x 12 cm, y 20 cm), balanced.
template <typename S>
model::QuadrotorParams<S> h_vehicle() {
  model::QuadrotorParams<S> p;
  p.airframe.explicit_positions = true;
  p.airframe.position_b = {Vector3<S>(S(0.12), S(-0.2), S(0)), Vector3<S>(S(-0.12), S(-0.2), S(0)),
                           Vector3<S>(S(-0.12), S(0.2), S(0)), Vector3<S>(S(0.12), S(0.2), S(0))};
  return p;
}

/// The wrench of 1 N on rotor i, from first principles: thrust along z_b at
/// p_i gives torque p_i x (0, 0, 1); the rotor's reaction torque is k_m / k_f
/// about +z_b when it turns clockwise seen from above, about -z_b otherwise.
template <typename S>
Eigen::Matrix4d wrench_by_hand(const model::QuadrotorParams<S>& p) {
  Eigen::Matrix4d A;
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector3d r = p.airframe.position_b[std::size_t(i)].template cast<double>();
    const Eigen::Vector3d tau = r.cross(Eigen::Vector3d::UnitZ());
    const bool cw = p.airframe.spin[std::size_t(i)] == model::RotorSpin::kClockwise;
    A.col(i) << 1.0, tau.x(), tau.y(), (cw ? 1.0 : -1.0) * double(p.k_m) / double(p.k_f);
  }
  return A;
}

TYPED_TEST(FlightStackTest, AllocationMatrixAndDynamicsFollowTheStatedAirframe) {
  using S = TypeParam;
  const double tol = kFloat<S> ? 1e-7 : 1e-15;  // one rounding of O(0.2) values
  for (const auto& p : {px4_vehicle<S>(), h_vehicle<S>()}) {
    ASSERT_EQ(p.validate(), Status::kOk);
    const Eigen::Matrix4d A = model::allocation_matrix(p).template cast<double>();
    EXPECT_TRUE(near(A, wrench_by_hand(p), tol));
    EXPECT_TRUE(near((model::allocation_matrix_inverse(p) * model::allocation_matrix(p)).eval(),
                     Matrix4<S>::Identity(), kFloat<S> ? 1e-6 : 1e-14));
    // The plant's torque for one rotor at a time is the same column (times F).
    model::Quadrotor<S> quad;
    ASSERT_EQ(quad.configure(p), Status::kOk);
    for (int i = 0; i < 4; ++i) {
      model::QuadrotorState<S> x;
      x.rotor_speed_rad_s(i) = S(800);
      const auto d = quad.derivative(x.pack(), x.rotor_speed_rad_s, S(1), S(0), model::NoEffect{});
      const Eigen::Vector3d tau =
          p.inertia_kgm2.template cast<double>() * d.template segment<3>(10).template cast<double>();
      const double F = double(p.k_f) * 800.0 * 800.0;
      const Eigen::Vector3d expected = F * wrench_by_hand(p).col(i).template tail<3>();
      EXPECT_TRUE(near(tau, expected, kFloat<S> ? 1e-6 : 1e-13))
          << "rotor " << i;
    }
    // The mixer inverts it.
    allocation::Mixer<S> mixer;
    ASSERT_EQ(mixer.configure(p), Status::kOk);
    allocation::MixerOutput<S> m;
    ASSERT_EQ(mixer.mix(S(15), Vector3<S>(S(0.1), S(-0.05), S(0.02)), m), Status::kOk);
    EXPECT_EQ(m.saturation, allocation::kSaturationNone);
    EXPECT_TRUE(near(m.achieved_wrench, Vector4<S>(S(15), S(0.1), S(-0.05), S(0.02)),
                     kFloat<S> ? 1e-5 : 1e-12));
    // The ground-effect compensation places the same rotors.
    model::RotorLayout<S> layout;
    ASSERT_EQ(layout.set_vehicle(p), Status::kOk);
    for (int i = 0; i < 4; ++i) {
      EXPECT_EQ(layout.position_b(std::size_t(i)), p.airframe.position_b[std::size_t(i)]);
    }
  }
  // PX4 numbering: motor 1 front-right, 2 rear-left, 3 front-left, 4 rear-right
  // (quad_x.toml); 1, 2 counter-clockwise. A positive yaw torque (about up)
  // comes from the clockwise rotors 3 and 4.
  const auto p = px4_vehicle<S>();
  EXPECT_GT(p.rotor_position_b(0).x(), S(0));
  EXPECT_LT(p.rotor_position_b(0).y(), S(0));
  EXPECT_LT(p.rotor_position_b(1).x(), S(0));
  EXPECT_GT(p.rotor_position_b(1).y(), S(0));
  EXPECT_EQ(p.yaw_sign(0), S(-1));
  EXPECT_EQ(p.yaw_sign(2), S(1));
}

TYPED_TEST(FlightStackTest, UnbalancedOrWrongAirframesAreRefused) {
  using S = TypeParam;
  auto p = h_vehicle<S>();
  p.airframe.position_b[0].x() = S(0.15);  // centre of mass off the rotors' centroid
  EXPECT_EQ(p.validate(), Status::kInvalidParameter);
  p = h_vehicle<S>();
  p.airframe.spin[1] = model::RotorSpin::kClockwise;  // three clockwise rotors: no pure yaw
  EXPECT_EQ(p.validate(), Status::kInvalidParameter);
  p = h_vehicle<S>();
  p.airframe.spin = {model::RotorSpin::kClockwise, model::RotorSpin::kClockwise,
                     model::RotorSpin::kCounterClockwise, model::RotorSpin::kCounterClockwise};
  EXPECT_EQ(p.validate(), Status::kInvalidParameter);  // yaw pattern also rolls
  p = h_vehicle<S>();
  p.airframe.position_b[2].y() = std::numeric_limits<S>::quiet_NaN();
  EXPECT_EQ(p.validate(), Status::kNonFinite);
  p = h_vehicle<S>();
  p.airframe.position_b = {Vector3<S>::Zero(), Vector3<S>::Zero(), Vector3<S>::Zero(),
                           Vector3<S>::Zero()};
  EXPECT_EQ(p.validate(), Status::kInvalidParameter);
  // The mixer and the cascade keep their old configuration.
  allocation::Mixer<S> mixer;
  EXPECT_EQ(mixer.configure(p), Status::kInvalidParameter);
  Cascade<S> c;
  EXPECT_EQ(c.configure(p, CascadeConfig<S>{}), Status::kInvalidParameter);
  // The explicit paper layout is the default one.
  model::QuadrotorParams<S> d, e;
  e.airframe = model::paper_x_airframe(e.arm_length_m);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(d.rotor_position_b(i), e.rotor_position_b(i));
  EXPECT_EQ(model::allocation_matrix(d), model::allocation_matrix(e));
}

TYPED_TEST(FlightStackTest, MixerSaturationPriorityHoldsOnNonDefaultAirframes) {
  using S = TypeParam;
  // The checks of test_mixer's RandomDemandsRespectPriorityAndLimits, on PX4's
  // X and on the H frame. Tolerances: 1e-9 of O(1-30) quantities in double;
  // float keeps ~1e-5 of them.
  const double tol = kFloat<S> ? 2e-4 : 1e-9, eps = kFloat<S> ? 1e-4 : 1e-6;
  for (const auto& p : {px4_vehicle<S>(), h_vehicle<S>()}) {
    allocation::Mixer<S> mixer;
    ASSERT_EQ(mixer.configure(p), Status::kOk);
    const double fmax = double(p.max_rotor_thrust_n());
    const Eigen::Matrix4d Ainv = model::allocation_matrix_inverse(p).template cast<double>();
    sim::Random rng(7);
    int yaw_cut = 0, thrust_cut = 0, rp_cut = 0;
    for (int k = 0; k < 5000; ++k) {
      const double T = (rng.uniform(-1.0, 1.0) * 0.7 + 0.5) * 4 * fmax;
      const Eigen::Vector3d tau = rng.uniform_vector<3>(-1.0, 1.0).cwiseProduct(Eigen::Vector3d(1.2, 1.2, 0.4));
      allocation::MixerOutput<S> out;
      ASSERT_EQ(mixer.mix(S(T), tau.cast<S>(), out), Status::kOk);
      const Eigen::Vector4d f = out.force_n.template cast<double>();
      ASSERT_GE(f.minCoeff(), 0.0);
      ASSERT_LE(f.maxCoeff(), fmax * (1 + 1e-6));
      const Eigen::Vector4d w = out.achieved_wrench.template cast<double>();
      if (!(out.saturation & allocation::kSaturationRollPitch)) {
        EXPECT_NEAR(w(1), tau(0), tol);
        EXPECT_NEAR(w(2), tau(1), tol);
      } else {
        ++rp_cut;
        EXPECT_NEAR(w(1) * tau(1) - w(2) * tau(0), 0.0, tol);  // scaled, not rotated
      }
      if (!(out.saturation & allocation::kSaturationThrust)) {
        EXPECT_NEAR(w(0), T, tol * 30);
      }
      if (!(out.saturation & allocation::kSaturationYaw)) {
        EXPECT_NEAR(w(3), tau(2), tol);
      } else {
        ++yaw_cut;
        // Maximal: a little more yaw leaves the force box.
        const Eigen::Vector4d more = f + Ainv.col(3) * (tau(2) * eps);
        EXPECT_TRUE(more.minCoeff() < 0.0 || more.maxCoeff() > fmax || std::abs(tau(2)) < 1e-9);
      }
      // Yaw never costs thrust.
      allocation::MixerOutput<S> no_yaw;
      ASSERT_EQ(mixer.mix(S(T), Vector3<S>(S(tau(0)), S(tau(1)), S(0)), no_yaw), Status::kOk);
      EXPECT_LE(std::abs(w(0) - T), std::abs(double(no_yaw.achieved_wrench(0)) - T) + tol * 30);
      if (out.saturation & allocation::kSaturationThrust) {
        ++thrust_cut;
        const double step = (T > w(0) ? eps : -eps);
        const Eigen::Vector4d nearer = f.array() + step / 4;
        EXPECT_TRUE(nearer.minCoeff() < 0.0 || nearer.maxCoeff() > fmax);
      }
    }
    // Every branch was exercised.
    EXPECT_GT(yaw_cut, 100);
    EXPECT_GT(thrust_cut, 100);
    EXPECT_GT(rp_cut, 100);
  }
}

TYPED_TEST(FlightStackTest, Px4QuadXHoversAndTurnsInClosedLoop) {
  using S = TypeParam;
  // Plant and cascade both on PX4's X: from 20 cm off, at rest, to a hover with
  // a 0.8 rad heading change. A cascade that believed the paper's spins would
  // turn the wrong way (checked below).
  const auto p = px4_vehicle<S>();
  const auto run = [&](const model::QuadrotorParams<S>& controller_vehicle, double& yaw_err,
                       double& pos_err, Vector4<S>& omega) {
    sim::Plant<S> plant;
    EXPECT_EQ(plant.configure(p), Status::kOk);
    model::QuadrotorState<S> x0;
    x0.p_w = Vector3<S>(S(0.2), S(-0.1), S(1.0));
    x0.rotor_speed_rad_s.setConstant(p.hover_omega_rad_s(p.mass_kg));
    EXPECT_EQ(plant.reset(x0), Status::kOk);
    Cascade<S> c;
    CascadeConfig<S> cfg;
    cfg.position_gains.integrator_enabled = false;  // the PD design (figures below)
    EXPECT_EQ(c.configure(controller_vehicle, cfg), Status::kOk);
    PositionSetpoint<S> sp;
    sp.p_w = Vector3<S>(S(0), S(0), S(1));
    sp.yaw_rad = S(0.8);
    Vector4<S> cmd = x0.rotor_speed_rad_s;
    for (int k = 0; k < 5000; ++k) {  // 5 s at 1 kHz, controller at 500 Hz
      if (k % 2 == 0) {
        CascadeOutput<S> o;
        if (c.step(plant.state(), sp, S(0.002), o) == Status::kOk) cmd = o.omega_rad_s;
      }
      if (plant.step(S(0.001), cmd, p.mass_kg) != Status::kOk) break;
    }
    const auto& x = plant.state();
    const Vector3<S> fwd = x.q_wb * Vector3<S>::UnitX();
    yaw_err = std::abs(std::atan2(double(fwd.y()), double(fwd.x())) - 0.8);
    pos_err = double((x.p_w - sp.p_w).norm());
    omega = x.rotor_speed_rad_s;
  };
  double yaw_err = 0, pos_err = 0;
  Vector4<S> omega;
  run(p, yaw_err, pos_err, omega);
  // Settled: the PD position loop's poles (x, y: s^2 + 2.4 s + 2.25, -1.2 +- 0.9i;
  // z: double pole at -2) leave e^-6 of the 0.22 m offset, 0.5 mm, after 5 s;
  // the heading well below a degree.
  EXPECT_LT(pos_err, 1e-3);
  EXPECT_LT(yaw_err, 1e-2);
  // In hover every rotor carries m g / 4.
  const double w_hover = double(p.hover_omega_rad_s(p.mass_kg));
  EXPECT_TRUE(near(omega.template cast<double>(), Eigen::Vector4d::Constant(w_hover), 2.0));
  double bad_yaw = 0, bad_pos = 0;
  run(model::paper_vehicle<S>(), bad_yaw, bad_pos, omega);
  EXPECT_GT(bad_yaw + bad_pos, 0.1) << "the paper's mixing on PX4's motors must not fly";
}

}  // namespace
}  // namespace pvcoat
