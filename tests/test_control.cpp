// Control: position, attitude and rate loops and the cascade, checked against
// the linear closed-loop design figures, force balances, geometry of the
// attitude error, and against twin instances (bit-identity, state unchanged).
#include <cmath>
#include <cstdio>
#include <limits>
#include <vector>

#include <gtest/gtest.h>

#include "pvcoat/control.hpp"
#include "pvcoat/estimation/external_force_observer.hpp"
#include "pvcoat/sim/plant.hpp"
#include "pvcoat/sim/random.hpp"
#include "support/cascade_compare.hpp"
#include "support/alloc_counter.hpp"
#include "support/eigen_compare.hpp"

namespace pvcoat {
namespace {

using control::AttitudeController;
using control::Cascade;
using control::PositionController;
using control::PositionSetpoint;
using control::RateController;
using testing::near;

template <typename S>
class ControlTest : public ::testing::Test {};
using Scalars = ::testing::Types<float, double>;
TYPED_TEST_SUITE(ControlTest, Scalars, );

// Rounding tolerance for algebraic checks: a few hundred ulp of O(10) values.
template <typename S>
double tol() {
  return std::is_same<S, float>::value ? 2e-4 : 1e-10;
}

constexpr double kPhysicsDt = 1e-3;  // 1 kHz plant
constexpr int kControlDivider = 2;   // 500 Hz controller

template <typename S>
model::QuadrotorParams<S> vehicle(double mass_kg) {
  model::QuadrotorParams<S> p;
  p.mass_kg = S(mass_kg);
  return p;
}

template <typename S>
model::QuadrotorState<S> hover_state(const model::QuadrotorParams<S>& p, const Vector3<S>& p_w) {
  model::QuadrotorState<S> x;
  x.p_w = p_w;
  x.rotor_speed_rad_s.setConstant(p.hover_omega_rad_s(p.mass_kg));
  return x;
}

/// Runs `plant` for `t_end` s at 1 kHz; `ctrl(state) -> omega_cmd` is called
/// at 500 Hz and its command held; `log(t, state)` after every physics step.
template <typename S, typename Plant, typename Ctrl, typename Log>
void run_closed_loop(Plant& plant, S mass_kg, double t_end, Ctrl&& ctrl, Log&& log) {
  Vector4<S> cmd = plant.state().rotor_speed_rad_s;
  const int n = static_cast<int>(std::lround(t_end / kPhysicsDt));
  for (int k = 0; k < n; ++k) {
    if (k % kControlDivider == 0) cmd = ctrl(plant.state());
    ASSERT_EQ(plant.step(S(kPhysicsDt), cmd, mass_kg), Status::kOk) << "at tick " << k;
    log((k + 1) * kPhysicsDt, plant.state());
  }
}

/// 10-90 % rise time and overshoot (fraction of the step) of a step y0 -> y1.
struct StepFigures {
  double rise_s = -1.0;
  double overshoot = 0.0;
  double final_error = 0.0;
};
StepFigures step_figures(const std::vector<double>& t, const std::vector<double>& y, double y0,
                         double y1) {
  StepFigures f;
  const double d = y1 - y0;
  double t10 = -1.0, t90 = -1.0, peak = 0.0;
  for (std::size_t i = 0; i < y.size(); ++i) {
    const double u = (y[i] - y0) / d;
    if (t10 < 0 && u >= 0.1) t10 = t[i];
    if (t90 < 0 && u >= 0.9) t90 = t[i];
    peak = std::fmax(peak, u);
  }
  if (t10 >= 0 && t90 >= 0) f.rise_s = t90 - t10;
  f.overshoot = std::fmax(peak - 1.0, 0.0);
  f.final_error = (y.back() - y1) / d;
  return f;
}

// -----------------------------------------------------------------------------
// Attitude law: geometry of the tilt/yaw split and the short way at 179 deg.

template <typename S>
Quaternion<S> axis_angle(double angle, Eigen::Vector3d axis) {
  return Quaternion<S>(Eigen::AngleAxisd(angle, axis.normalized()).cast<S>());
}

TYPED_TEST(ControlTest, TiltYawSplitRecomposesAndHasTheRightAxes) {
  using S = TypeParam;
  sim::Random rng(3);
  for (int k = 0; k < 2000; ++k) {
    const Eigen::Vector4d c = rng.normal_vector<4>();
    Quaternion<S> q(S(c(0)), S(c(1)), S(c(2)), S(c(3)));
    q.normalize();
    const auto s = control::split_tilt_yaw(q);
    EXPECT_TRUE(near((s.q_red * s.q_yaw).coeffs(), q.coeffs(), 10 * tol<S>()));
    EXPECT_EQ(s.q_red.z(), S(0));
    EXPECT_EQ(s.q_yaw.x(), S(0));
    EXPECT_EQ(s.q_yaw.y(), S(0));
    EXPECT_GE(s.q_red.w(), S(0));  // the tilt part is always the short arc
    // q_red maps body z onto the desired z exactly as q does (yaw keeps z).
    EXPECT_TRUE(near(s.q_red * Vector3<S>::UnitZ(), q * Vector3<S>::UnitZ(), 10 * tol<S>()));
  }
}

TYPED_TEST(ControlTest, AttitudeLawMatchesLinearisationForSmallErrors) {
  using S = TypeParam;
  AttitudeController<S> att;
  const auto& g = att.gains();
  // For small errors 2 q_vec ~= the rotation vector phi: omega = K phi, with
  // K = diag(k_rp, k_rp, k_yaw). The split's cross terms (y z, x z in q_red)
  // are ~|phi|^2 / 4 = 5e-7, times 2 k = 12: 6e-6 < 1e-5; float rounding of
  // unit quaternion products adds ~12 x 1e-7.
  const Eigen::Vector3d phi(0.0010, -0.0006, 0.0008);
  const Quaternion<S> q_wb = axis_angle<S>(0.7, Eigen::Vector3d(1, 2, 3));
  const Quaternion<S> q_des = q_wb * so3::exp_quat(Vector3<S>(phi.cast<S>()));
  Vector3<S> w;
  ASSERT_EQ(att.update(q_wb, q_des, Vector3<S>::Zero(), w), Status::kOk);
  const Eigen::Vector3d expect(double(g.k_roll_pitch) * phi.x(), double(g.k_roll_pitch) * phi.y(),
                               double(g.k_yaw) * phi.z());
  EXPECT_TRUE(near(w.template cast<double>(), expect, 1e-5));
}

TYPED_TEST(ControlTest, AttitudeTakesTheShortWayAt179DegreesAndAcrossYawPi) {
  using S = TypeParam;
  AttitudeController<S> att;
  control::AttitudeGains<S> g;
  g.max_roll_pitch_rate_rad_s = S(100);  // unclamped: check the law's magnitude
  g.max_yaw_rate_rad_s = S(100);
  ASSERT_EQ(att.configure(g), Status::kOk);
  const double deg = kPi<double> / 180.0;
  Vector3<S> w;
  // +-179 deg tilt about body x: rate along +-x with 2 k sin(89.5 deg).
  for (double sgn : {1.0, -1.0}) {
    ASSERT_EQ(att.update(Quaternion<S>::Identity(), axis_angle<S>(sgn * 179 * deg, {1, 0, 0}),
                         Vector3<S>::Zero(), w),
              Status::kOk);
    EXPECT_NEAR(double(w.x()), sgn * 2 * double(g.k_roll_pitch) * std::sin(89.5 * deg), 100 * tol<S>());
    EXPECT_NEAR(double(w.y()), 0.0, 100 * tol<S>());
    EXPECT_NEAR(double(w.z()), 0.0, 100 * tol<S>());
  }
  // Yaw 179 -> -179 deg is +2 deg, and back is -2 deg: omega_z = +-2 k sin(1 deg).
  const Quaternion<S> a = axis_angle<S>(179 * deg, {0, 0, 1});
  const Quaternion<S> b = axis_angle<S>(-179 * deg, {0, 0, 1});
  const double expect = 2 * double(g.k_yaw) * std::sin(1 * deg);
  ASSERT_EQ(att.update(a, b, Vector3<S>::Zero(), w), Status::kOk);
  EXPECT_NEAR(double(w.z()), expect, 100 * tol<S>());
  ASSERT_EQ(att.update(b, a, Vector3<S>::Zero(), w), Status::kOk);
  EXPECT_NEAR(double(w.z()), -expect, 100 * tol<S>());
  // The double cover: -q_des is the same attitude, the same command.
  const Quaternion<S> nb(-b.w(), -b.x(), -b.y(), -b.z());
  ASSERT_EQ(att.update(a, nb, Vector3<S>::Zero(), w), Status::kOk);
  EXPECT_NEAR(double(w.z()), expect, 100 * tol<S>());
  // Exactly 180 deg tilt, with and without yaw: finite, pure tilt rate.
  ASSERT_EQ(att.update(Quaternion<S>::Identity(), Quaternion<S>(S(0), S(0.6), S(0.8), S(0)),
                       Vector3<S>::Zero(), w),
            Status::kOk);
  EXPECT_TRUE(w.allFinite());
  EXPECT_NEAR(double(w.norm()), 2 * double(g.k_roll_pitch), 100 * tol<S>());
}

TYPED_TEST(ControlTest, AttitudeRatesAlwaysReduceTiltAndNeverNaN) {
  using S = TypeParam;
  AttitudeController<S> att;
  const auto& g = att.gains();
  sim::Random rng(5);
  const double deg = kPi<double> / 180.0;
  for (int k = 0; k < 4000; ++k) {
    const Eigen::Vector4d c = rng.normal_vector<4>();
    Quaternion<S> q(S(c(0)), S(c(1)), S(c(2)), S(c(3)));
    q.normalize();
    // Errors up to and right next to 180 deg, with arbitrary yaw mixed in.
    const double angle = (k % 4 == 0) ? (179.0 + rng.uniform()) * deg : rng.uniform() * kPi<double>;
    const Eigen::Vector3d axis = rng.normal_vector<3>();
    const Quaternion<S> q_e = axis_angle<S>(angle, axis);
    Vector3<S> w;
    ASSERT_EQ(att.update(q, Quaternion<S>(q * q_e), Vector3<S>::Zero(), w), Status::kOk);
    ASSERT_TRUE(w.allFinite());
    EXPECT_LE(std::hypot(double(w.x()), double(w.y())),
              double(g.max_roll_pitch_rate_rad_s) * (1 + 1e-6));
    EXPECT_LE(std::abs(double(w.z())), double(g.max_yaw_rate_rad_s) * (1 + 1e-6));
    // Desired z in body axes d; rotating the body at w changes it by -w x d, so
    // d/dt d_z = -(w_x d_y - w_y d_x) must be > 0 while tilted: the tilt shrinks.
    const Eigen::Vector3d d = (q_e * Vector3<S>::UnitZ()).template cast<double>();
    const double tilt = std::acos(std::fmin(1.0, d.z()));
    if (tilt > 1e-2) {
      const double ddz = -(double(w.x()) * d.y() - double(w.y()) * d.x());
      EXPECT_GT(ddz, 0.0) << "tilt " << tilt << " rad";
    }
  }
}

// -----------------------------------------------------------------------------
// Standalone stages: analytic outputs.

TYPED_TEST(ControlTest, PositionControllerHoverFeedForwardAndLimits) {
  using S = TypeParam;
  PositionController<S> pc;
  const S m = S(1.56), g = kGravity<S>;
  model::QuadrotorState<S> x;
  PositionSetpoint<S> sp;
  control::PositionCommand<S> c;
  // No error: thrust m g straight up, attitude = the yaw rotation.
  sp.yaw_rad = S(0.8);
  ASSERT_EQ(pc.update(x, sp, m, S(0.01), c), Status::kOk);
  EXPECT_TRUE(near(c.thrust_w, Vector3<S>(S(0), S(0), m * g), tol<S>()));
  EXPECT_LT(so3::angle_between(c.q_des_wb, axis_angle<S>(0.8, {0, 0, 1})), S(10 * tol<S>()));
  // Acceleration feed-forward: f = m (a + g e_z); body z of q_des along f.
  sp.a_w = Vector3<S>(S(1), S(-0.5), S(0.3));
  ASSERT_EQ(pc.update(x, sp, m, S(0.01), c), Status::kOk);
  const Vector3<S> f = m * Vector3<S>(S(1), S(-0.5), S(0.3) + g);
  EXPECT_TRUE(near(c.thrust_w, f, 10 * tol<S>()));
  EXPECT_TRUE(near(c.q_des_wb * Vector3<S>::UnitZ(), f.normalized(), 10 * tol<S>()));
  // The mass policy overload reads mass_kg().
  ASSERT_EQ(pc.update(x, sp, payload::ConstantMass<S>(S(1.41)), S(0.01), c), Status::kOk);
  EXPECT_NEAR(double(c.thrust_w.z()), 1.41 * (0.3 + 9.81), 10 * tol<S>());
  // Tilt limit with altitude priority: f_z kept, tilt exactly max_tilt.
  sp = PositionSetpoint<S>{};
  sp.p_w = Vector3<S>(S(100), S(0), S(0));
  ASSERT_EQ(pc.update(x, sp, m, S(0.01), c), Status::kOk);
  EXPECT_NEAR(double(c.thrust_w.z()), double(m * g), tol<S>());
  const double tilt = std::atan2(std::hypot(double(c.thrust_w.x()), double(c.thrust_w.y())),
                                 double(c.thrust_w.z()));
  EXPECT_NEAR(tilt, double(pc.limits().max_tilt_rad), 10 * tol<S>());
  EXPECT_TRUE(c.saturation & control::kPositionSaturationHorizontal);
  // Thrust limits.
  sp.p_w = Vector3<S>(S(0), S(0), S(100));
  ASSERT_EQ(pc.update(x, sp, m, S(0.01), c), Status::kOk);
  EXPECT_LE(double(c.thrust_n), double(pc.limits().max_thrust_n) * (1 + 1e-6));
  sp.p_w = Vector3<S>(S(3), S(0), S(-100));
  ASSERT_EQ(pc.update(x, sp, m, S(0.01), c), Status::kOk);
  EXPECT_NEAR(double(c.thrust_w.z()), double(pc.limits().min_thrust_n), tol<S>());
  EXPECT_TRUE(c.q_des_wb.coeffs().allFinite());
}

TYPED_TEST(ControlTest, PositionIntegratorIntegratesAndDoesNotWindUp) {
  using S = TypeParam;
  PositionController<S> pc;
  const S m = S(1.56), dt = S(0.01);
  model::QuadrotorState<S> x;
  PositionSetpoint<S> sp;
  control::PositionCommand<S> c;
  sp.p_w = Vector3<S>(S(0.1), S(-0.2), S(0.05));
  ASSERT_EQ(pc.update(x, sp, m, dt, c), Status::kOk);
  // One step: I = Ki e dt (unsaturated).
  EXPECT_TRUE(near(pc.integral_m_s2(), Vector3<S>(pc.gains().ki.cwiseProduct(sp.p_w) * dt), tol<S>()));
  // A 100 m altitude error saturates the thrust: I_z must not grow.
  pc.reset(m);
  sp.p_w = Vector3<S>(S(0), S(0), S(100));
  for (int k = 0; k < 1000; ++k) ASSERT_EQ(pc.update(x, sp, m, dt, c), Status::kOk);
  EXPECT_EQ(pc.integral_m_s2().z(), S(0));
  // Unsaturated, it is clamped at its limit.
  sp.p_w = Vector3<S>(S(0), S(0), S(0.5));
  for (int k = 0; k < 10000; ++k) ASSERT_EQ(pc.update(x, sp, m, dt, c), Status::kOk);
  EXPECT_EQ(pc.integral_m_s2().z(), pc.gains().integral_limit_m_s2.z());
  // Switched off: no integral action at all.
  pc.reset(m);
  pc.set_integrator_enabled(false);
  for (int k = 0; k < 100; ++k) ASSERT_EQ(pc.update(x, sp, m, dt, c), Status::kOk);
  EXPECT_EQ(pc.integral_m_s2(), Vector3<S>::Zero());
  EXPECT_NEAR(double(c.thrust_w.z()), 1.56 * (4.0 * 0.5 + 9.81), 10 * tol<S>());
}

TYPED_TEST(ControlTest, RateControllerIsInertiaTimesPidPlusGyroscopicTerm) {
  using S = TypeParam;
  RateController<S> rc;
  Matrix3<S> J;
  J << S(6.6e-3), S(1e-4), S(0), S(1e-4), S(7e-3), S(-2e-4), S(0), S(-2e-4), S(1.14e-2);
  ASSERT_EQ(rc.set_inertia(J), Status::kOk);
  const Vector3<S> w(S(0.4), S(-1.1), S(2.0)), w_des(S(0.9), S(0.2), S(-0.5));
  const S dt = S(0.002);
  Vector3<S> tau;
  ASSERT_EQ(rc.update(w, w_des, dt, tau), Status::kOk);
  // First call: no derivative yet; I = Ki e dt.
  const Vector3<S> e = w_des - w;
  const auto& g = rc.gains();
  const Vector3<S> expect =
      J * Vector3<S>(g.kp.cwiseProduct(e) + g.ki.cwiseProduct(e) * dt) + w.cross(J * w);
  EXPECT_TRUE(near(tau, expect, 10 * tol<S>()));
  // Derivative on the measurement: a rate setpoint step gives no kick, a
  // measured-rate step does (through the 40 Hz filter: k = 1 - exp(-2 pi 40 dt)).
  RateController<S> a, b;
  Vector3<S> ta, tb;
  ASSERT_EQ(a.update(Vector3<S>::Zero(), Vector3<S>::Zero(), dt, ta), Status::kOk);
  ASSERT_EQ(b.update(Vector3<S>::Zero(), Vector3<S>::Zero(), dt, tb), Status::kOk);
  const Vector3<S> dw(S(0.1), S(0), S(0));
  ASSERT_EQ(a.update(Vector3<S>::Zero(), dw, dt, ta), Status::kOk);  // setpoint step
  ASSERT_EQ(b.update(dw, Vector3<S>::Zero(), dt, tb), Status::kOk);  // measurement step
  const double Jxx = double(a.inertia()(0, 0));
  const double kp = double(g.kp.x()), ki = double(g.ki.x()), kd = double(g.kd.x());
  EXPECT_NEAR(double(ta.x()), Jxx * (kp * 0.1 + ki * 0.1 * 0.002), 10 * tol<S>() * Jxx);
  const double k = 1 - std::exp(-2 * kPi<double> * 40 * 0.002);
  const double expect_b = Jxx * (-kp * 0.1 - ki * 0.1 * 0.002 - kd * k * 0.1 / 0.002);
  EXPECT_NEAR(double(tb.x()), expect_b, 1e-3 * std::abs(expect_b));
}

// -----------------------------------------------------------------------------
// Closed-loop step responses with sim::Plant at 1 kHz, controllers at 500 Hz.
// Bounds come from the linear designs in the headers, widened for the motor
// lag/sampling the second-order formulas leave out, and stated per loop.

// The design model the headers' gains come from, integrated on its own: the
// linearised loops in continuous time, no sampling, thrust lag tau_m on the
// commanded angular/vertical acceleration (rotor speed lag; F = k_f w^2
// linearised about hover keeps the time constant), small angles, ideal D.
enum class Loop { kRate, kRoll, kYaw, kPositionX, kPositionZ };

StepFigures linear_step(Loop loop, double step, double t_end) {
  const control::RateGains<double> rg;
  const control::AttitudeGains<double> ag;
  const control::PositionGains<double> pg;
  const double tau_m = model::QuadrotorParams<double>{}.motor_time_constant_s, g = 9.81;
  const int ax = loop == Loop::kYaw ? 2 : 0;
  const double kp_r = rg.kp(ax), ki_r = rg.ki(ax), kd_r = rg.kd(ax);
  const double k_att = loop == Loop::kYaw ? ag.k_yaw : ag.k_roll_pitch;
  const double w_max = loop == Loop::kYaw ? ag.max_yaw_rate_rad_s : ag.max_roll_pitch_rate_rad_s;
  const int pa = loop == Loop::kPositionZ ? 2 : 0;
  const double kp_p = pg.kp(pa), kd_p = pg.kd(pa);
  // States: x, v (position), th, w, alpha, i (rotation axis), a_z (vertical lag).
  double x = 0, v = 0, th = 0, w = 0, alpha = 0, i = 0, az = 0;
  const double h = 1e-5;
  std::vector<double> t, y;
  const int n = static_cast<int>(std::lround(t_end / h));
  for (int k = 0; k < n; ++k) {
    if (loop == Loop::kPositionZ) {
      const double a_cmd = kp_p * (step - x) - kd_p * v;
      az += h * (a_cmd - az) / tau_m;
      x += h * v;
      v += h * az;
    } else {
      double w_des = step;  // kRate
      if (loop != Loop::kRate) {
        const double th_des = loop == Loop::kPositionX
                                  ? std::atan((kp_p * (step - x) - kd_p * v) / g) : step;
        w_des = std::fmax(-w_max, std::fmin(w_max, 2 * k_att * std::sin((th_des - th) / 2)));
      }
      const double e = w_des - w;
      const double a_cmd = kp_r * e + ki_r * i - kd_r * alpha;
      i += h * e;
      x += h * v;
      v += h * g * th;
      th += h * w;
      w += h * alpha;
      alpha += h * (a_cmd - alpha) / tau_m;
    }
    if (k % 100 == 99) {
      t.push_back((k + 1) * h);
      y.push_back(loop == Loop::kRate ? w : (loop == Loop::kRoll || loop == Loop::kYaw) ? th : x);
    }
  }
  return step_figures(t, y, 0.0, step);
}

// The closed loop on the plant must match the design model: rise time within
// 15 % (the plant adds the 500/100 Hz sample-and-hold, up to 6 ms, the 40 Hz
// derivative filter and the quadratic rotor thrust) and overshoot at most 2
// percentage points above it.
void expect_matches_design(const StepFigures& plant, const StepFigures& lin, const char* what,
                           bool is_float, double mass) {
  EXPECT_GT(plant.rise_s, 0.0) << what;
  EXPECT_NEAR(plant.rise_s, lin.rise_s, 0.15 * lin.rise_s) << what << " mass " << mass;
  EXPECT_LE(plant.overshoot, lin.overshoot + 0.02) << what << " mass " << mass;
  std::printf("[figures] %s %-6s m=%.2f rise %6.1f ms (design %6.1f) overshoot %5.2f %% (design %5.2f %%)\n",
              is_float ? "float " : "double", what, mass, 1e3 * plant.rise_s, 1e3 * lin.rise_s,
              100 * plant.overshoot, 100 * lin.overshoot);
}

template <typename S>
class StepTest : public ::testing::Test {};
TYPED_TEST_SUITE(StepTest, Scalars, );

/// The rig of the rate and attitude step tests: the plant hovering at 5 m
/// with the rate loop and mixer of the vehicle at `mass_kg`.
template <typename S>
struct InnerLoopRig {
  model::QuadrotorParams<S> p;
  sim::Plant<S> plant;
  RateController<S> rate;
  allocation::Mixer<S> mixer;

  explicit InnerLoopRig(double mass_kg) : p(vehicle<S>(mass_kg)) {
    EXPECT_EQ(plant.configure(p), Status::kOk);
    EXPECT_EQ(plant.reset(hover_state<S>(p, Vector3<S>(S(0), S(0), S(5)))), Status::kOk);
    EXPECT_EQ(rate.set_inertia(p.inertia_kgm2), Status::kOk);
    EXPECT_EQ(mixer.configure(p), Status::kOk);
  }

  /// Rate loop at hover thrust through the mixer: rotor speeds for w_des.
  Vector4<S> rotor_speeds(const Vector3<S>& omega_b, const Vector3<S>& w_des) {
    Vector3<S> tau;
    EXPECT_EQ(rate.update(omega_b, w_des, S(kControlDivider * kPhysicsDt), tau), Status::kOk);
    allocation::MixerOutput<S> m;
    EXPECT_EQ(mixer.mix(p.mass_kg * kGravity<S>, tau, m), Status::kOk);
    return m.omega_rad_s;
  }
};

TYPED_TEST(StepTest, RateLoopStepAtFullAndDryMass) {
  using S = TypeParam;
  for (double mass : {1.56, 1.41}) {
    InnerLoopRig<S> rig(mass);
    ASSERT_FALSE(::testing::Test::HasFailure());
    const Vector3<S> w_des(S(1), S(0), S(0));
    std::vector<double> t, y;
    run_closed_loop<S>(
        rig.plant, rig.p.mass_kg, 0.4,
        [&](const model::QuadrotorState<S>& x) { return rig.rotor_speeds(x.omega_b, w_des); },
        [&](double tt, const model::QuadrotorState<S>& x) {
          t.push_back(tt);
          y.push_back(double(x.omega_b.x()));
        });
    const StepFigures f = step_figures(t, y, 0.0, 1.0);
    // Stated bounds (rate_controller.hpp: wn 28.9 rad/s, zeta 0.72 -> 76 ms,
    // 4 %; the PI zero adds overshoot and a slow tail): rise 50-100 ms,
    // overshoot <= 12 %, within 6 % of the setpoint after 0.4 s.
    EXPECT_GT(f.rise_s, 0.050) << "mass " << mass;
    EXPECT_LT(f.rise_s, 0.100) << "mass " << mass;
    EXPECT_LT(f.overshoot, 0.12) << "mass " << mass;
    EXPECT_LT(std::abs(f.final_error), 0.06) << "mass " << mass;
    expect_matches_design(f, linear_step(Loop::kRate, 1.0, 0.4), "rate", std::is_same<S, float>::value, mass);
  }
}

TYPED_TEST(StepTest, AttitudeLoopRollAndYawStepsAtFullAndDryMass) {
  using S = TypeParam;
  const double deg = kPi<double> / 180.0;
  for (double mass : {1.56, 1.41}) {
    for (int axis : {0, 2}) {  // roll 10 deg, yaw 30 deg
      InnerLoopRig<S> rig(mass);
      ASSERT_FALSE(::testing::Test::HasFailure());
      AttitudeController<S> att;
      const double step = axis == 0 ? 10 * deg : 30 * deg;
      const Quaternion<S> q_des =
          axis_angle<S>(step, axis == 0 ? Eigen::Vector3d(1, 0, 0) : Eigen::Vector3d(0, 0, 1));
      std::vector<double> t, y;
      run_closed_loop<S>(
          rig.plant, rig.p.mass_kg, 2.0,
          [&](const model::QuadrotorState<S>& x) {
            Vector3<S> w_des;
            EXPECT_EQ(att.update(x.q_wb, q_des, Vector3<S>::Zero(), w_des), Status::kOk);
            return rig.rotor_speeds(x.omega_b, w_des);
          },
          [&](double tt, const model::QuadrotorState<S>& x) {
            t.push_back(tt);
            // Rotation vector of the attitude: the stepped axis' component.
            y.push_back(double(so3::log(x.q_wb)(axis)));
          });
      const StepFigures f = step_figures(t, y, 0.0, step);
      // Stated bounds (attitude_controller.hpp: dominant closed-loop pole
      // -9.5 s^-1 roll, -4.4 s^-1 yaw -> rise ~0.23 s / ~0.5 s, no overshoot):
      // roll 0.15-0.30 s, yaw 0.35-0.65 s, overshoot <= 3 %, within 2 % after 2 s.
      const double lo = axis == 0 ? 0.15 : 0.35, hi = axis == 0 ? 0.30 : 0.65;
      EXPECT_GT(f.rise_s, lo) << "mass " << mass << " axis " << axis;
      EXPECT_LT(f.rise_s, hi) << "mass " << mass << " axis " << axis;
      EXPECT_LT(f.overshoot, 0.03) << "mass " << mass << " axis " << axis;
      EXPECT_LT(std::abs(f.final_error), 0.02) << "mass " << mass << " axis " << axis;
      expect_matches_design(f, linear_step(axis == 0 ? Loop::kRoll : Loop::kYaw, step, 2.0),
                            axis == 0 ? "roll" : "yaw", std::is_same<S, float>::value, mass);
    }
  }
}

TYPED_TEST(StepTest, PositionLoopStepsThroughTheCascadeAtFullAndDryMass) {
  using S = TypeParam;
  for (double mass : {1.56, 1.41}) {
    for (int axis : {0, 2}) {  // x 0.5 m, z 0.2 m
      const auto p = vehicle<S>(mass);
      sim::Plant<S> plant;
      ASSERT_EQ(plant.configure(p), Status::kOk);
      const Vector3<S> p0(S(0), S(0), S(1));
      ASSERT_EQ(plant.reset(hover_state<S>(p, p0)), Status::kOk);
      Cascade<S> cascade(aero::NoCompensation<S>{}, payload::ConstantMass<S>(S(mass)));
      control::CascadeConfig<S> cfg;
      cfg.position_gains.integrator_enabled = false;  // the PD design below
      ASSERT_EQ(cascade.configure(p, cfg), Status::kOk);
      const double step = axis == 0 ? 0.5 : 0.2;
      PositionSetpoint<S> sp;
      sp.p_w = p0;
      sp.p_w(axis) += S(step);
      std::vector<double> t, y;
      run_closed_loop<S>(
          plant, p.mass_kg, 6.0,
          [&](const model::QuadrotorState<S>& x) {
            control::CascadeOutput<S> o;
            EXPECT_EQ(cascade.step(x, sp, S(kControlDivider * kPhysicsDt), o), Status::kOk);
            return o.omega_rad_s;
          },
          [&](double tt, const model::QuadrotorState<S>& x) {
            t.push_back(tt);
            y.push_back(double(x.p_w(axis)));
          });
      const StepFigures f = step_figures(t, y, double(p0(axis)), double(p0(axis)) + step);
      // Stated bounds (position_controller.hpp: z wn 2, zeta 1 -> 1.68 s, no
      // overshoot; x wn 1.5, zeta 0.8 -> 1.69 s, 1.5 %, made faster by the inner
      // loops' low-frequency gain > 1): rise z 1.4-2.0 s, x 1.1-1.8 s, overshoot
      // <= 3 % (z) / 5 % (x), within 2 % of the target after 6 s.
      const double lo = axis == 2 ? 1.4 : 1.1, hi = axis == 2 ? 2.0 : 1.8;
      EXPECT_GT(f.rise_s, lo) << "mass " << mass << " axis " << axis;
      EXPECT_LT(f.rise_s, hi) << "mass " << mass << " axis " << axis;
      EXPECT_LT(f.overshoot, axis == 2 ? 0.03 : 0.05) << "mass " << mass << " axis " << axis;
      EXPECT_LT(std::abs(f.final_error), 0.02) << "mass " << mass << " axis " << axis;
      expect_matches_design(f, linear_step(axis == 2 ? Loop::kPositionZ : Loop::kPositionX, step, 6.0),
                            axis == 2 ? "pos z" : "pos x", std::is_same<S, float>::value, mass);
    }
  }
}

// -----------------------------------------------------------------------------
// Steady state against the force balance, P-only (integrator off).

/// A compensation policy with a fixed ratio, test-local.
template <typename S>
struct FixedRatio {
  S r = S(0.9);
  Status rotor_force_ratio(const Vector3<S>&, const Quaternion<S>&, const Vector3<S>&,
                           Vector4<S>& ratio) const {
    ratio.setConstant(r);
    return Status::kOk;
  }
};

template <typename S, typename Comp, typename Mass>
double hover_offset_m(Cascade<S, Comp, Mass>& cascade, double plant_mass, double thrust_factor) {
  using Effect = model::ConstantWrench<S>;
  Effect ge;
  ge.wrench.rotor_thrust_factor.setConstant(S(thrust_factor));
  sim::Plant<S, Effect> plant(ge);
  const auto p = vehicle<S>(plant_mass);
  EXPECT_EQ(plant.configure(p), Status::kOk);
  const Vector3<S> p_ref(S(0.3), S(-0.2), S(0.25));
  EXPECT_EQ(plant.reset(hover_state<S>(p, p_ref)), Status::kOk);
  PositionSetpoint<S> sp;
  sp.p_w = p_ref;
  Vector3<S> p_end = Vector3<S>::Zero();
  run_closed_loop<S>(
      plant, p.mass_kg, 7.0,
      [&](const model::QuadrotorState<S>& x) {
        control::CascadeOutput<S> o;
        EXPECT_EQ(cascade.step(x, sp, S(kControlDivider * kPhysicsDt), o), Status::kOk);
        return o.omega_rad_s;
      },
      [&](double, const model::QuadrotorState<S>& x) { p_end = x.p_w; });
  // Horizontal position is unaffected by a uniform thrust factor.
  EXPECT_LT(std::hypot(double(p_end.x() - p_ref.x()), double(p_end.y() - p_ref.y())), 1e-3);
  return double(p_end.z() - p_ref.z());
}

TYPED_TEST(StepTest, HoverInGroundEffectSettlesWhereTheForceBalancePredicts) {
  using S = TypeParam;
  // Ground effect at 25 cm as a constant thrust factor k (paper eq. (5):
  // 1 / (1 - 5.71 (0.1 / (4 0.25))^2) = 1.061). Commanded T = m (Kp e + g),
  // delivered k T = m g  =>  z - z_ref = g (1 - 1/k) / Kp  (P-only, Kp = 4).
  const double k = 1.0 / (1.0 - 5.71 * std::pow(0.1 / (4 * 0.25), 2));
  const double kp_z = 4.0, g = 9.81;
  control::CascadeConfig<S> cfg;
  cfg.position_gains.integrator_enabled = false;
  {
    Cascade<S> c;
    ASSERT_EQ(c.configure(vehicle<S>(1.56), cfg), Status::kOk);
    const double dz = hover_offset_m(c, 1.56, k);
    // Residual of the critically damped transient after 7 s: (1 + 14) e^-14 < 2e-5
    // of 0.14 m; 1 mm covers float rounding and the 100 Hz position sampling.
    EXPECT_NEAR(dz, g * (1 - 1 / k) / kp_z, 1e-3);
    std::printf("[figures] %s GE k=%.4f offset %.2f cm (force balance %.2f cm)\n",
                std::is_same<S, float>::value ? "float " : "double", k, 100 * dz,
                100 * g * (1 - 1 / k) / kp_z);
  }
  {
    // Compensation with the exact inverse ratio removes the offset.
    Cascade<S, FixedRatio<S>> c(FixedRatio<S>{S(1 / k)}, payload::ConstantMass<S>{});
    ASSERT_EQ(c.configure(vehicle<S>(1.56), cfg), Status::kOk);
    EXPECT_NEAR(hover_offset_m(c, 1.56, k), 0.0, 1e-3);
  }
  {
    // Mass: plant at dry mass 1.41 kg, controller believes 1.56 kg (mass comp
    // off): m_c (Kp e + g) = m_p g  =>  z - z_ref = g (1 - m_p / m_c) / Kp.
    Cascade<S, aero::NoCompensation<S>, payload::ConstantMass<S>> c(
        aero::NoCompensation<S>{}, payload::ConstantMass<S>(S(1.41)));
    ASSERT_EQ(c.configure(vehicle<S>(1.56), cfg), Status::kOk);
    c.set_mass_compensation_enabled(false);
    EXPECT_NEAR(hover_offset_m(c, 1.41, 1.0), g * (1 - 1.41 / 1.56) / kp_z, 1e-3);
    // With the mass policy on, the estimate 1.41 kg is the truth: no offset.
    c.set_mass_compensation_enabled(true);
    c.reset();
    EXPECT_NEAR(hover_offset_m(c, 1.41, 1.0), 0.0, 1e-3);
  }
}

TYPED_TEST(StepTest, PositionIntegratorRemovesTheGroundEffectOffset) {
  using S = TypeParam;
  // Integrator on: the offset goes to zero and the integrator holds the force
  // balance, k m (g + I_z) = m g  =>  I_z = g (1/k - 1). The slowest closed-loop
  // pole of s^3 + 4 s^2 + 4 s + 1 is -0.38 s^-1: after 30 s, e^-11 of the
  // 14 cm initial offset is left.
  const double k = 1.0 / (1.0 - 5.71 * std::pow(0.1 / (4 * 0.25), 2));
  Cascade<S> c;
  ASSERT_EQ(c.configure(vehicle<S>(1.56), control::CascadeConfig<S>{}), Status::kOk);
  ASSERT_TRUE(c.position().integrator_enabled());
  using Effect = model::ConstantWrench<S>;
  Effect ge;
  ge.wrench.rotor_thrust_factor.setConstant(S(k));
  sim::Plant<S, Effect> plant(ge);
  const auto p = vehicle<S>(1.56);
  ASSERT_EQ(plant.configure(p), Status::kOk);
  const Vector3<S> p_ref(S(0), S(0), S(0.25));
  ASSERT_EQ(plant.reset(hover_state<S>(p, p_ref)), Status::kOk);
  PositionSetpoint<S> sp;
  sp.p_w = p_ref;
  double z_end = 0;
  run_closed_loop<S>(
      plant, p.mass_kg, 30.0,
      [&](const model::QuadrotorState<S>& x) {
        control::CascadeOutput<S> o;
        EXPECT_EQ(c.step(x, sp, S(kControlDivider * kPhysicsDt), o), Status::kOk);
        return o.omega_rad_s;
      },
      [&](double, const model::QuadrotorState<S>& x) { z_end = double(x.p_w.z()); });
  EXPECT_NEAR(z_end, 0.25, 1e-3);
  EXPECT_NEAR(double(c.position().integral_m_s2().z()), 9.81 * (1 / k - 1), 1e-3);
}

// -----------------------------------------------------------------------------
// Outside force from the flight data (estimation/external_force_observer.hpp)
// and its feed-forward into the position loop.

/// Attitude tilted by `tilt` about the axis (1, 1, 0) / sqrt 2: the thrust has
/// x, y and z parts.
template <typename S>
Quaternion<S> tilted(double tilt) {
  return axis_angle<S>(tilt, Eigen::Vector3d(1, 1, 0));
}

/// Kinematic acceleration of a rigid body of mass m under thrust T along
/// body z and an outside force F (paper eq. (3), computed here in double).
Eigen::Vector3d newton_accel(double m, const Eigen::Quaterniond& q, double T, const Eigen::Vector3d& F) {
  return (T * (q * Eigen::Vector3d::UnitZ()) + F) / m - Eigen::Vector3d(0, 0, 9.81);
}

TYPED_TEST(ControlTest, ForceObserverFollowsAStepInTheOutsideForceAsAFirstOrderLag) {
  using S = TypeParam;
  // Inputs consistent with Newton; the force steps on after the first
  // reading. The ZOH low-pass after k steps: F (1 - exp(-w k dt)) exactly.
  estimation::ExternalForceObserver<S> obs;
  estimation::ExternalForceObserverOptions<S> o;
  o.bandwidth_rad_s = Vector3<S>(S(3), S(5), S(0));
  o.thrust_lag_s = S(0);
  ASSERT_EQ(obs.configure(o), Status::kOk);
  const double m = 1.56, T = 15.8, dt = 0.002;
  const Quaternion<S> q = tilted<S>(0.08);
  const Eigen::Quaterniond qd = q.template cast<double>();
  const Eigen::Vector3d F(0.7, -0.4, 0.9);
  ASSERT_EQ(obs.update(S(dt), S(m), q, S(T), newton_accel(m, qd, T, Eigen::Vector3d::Zero()).cast<S>()),
            Status::kOk);
  EXPECT_NEAR(double(obs.force_w().norm()), 0.0, 20 * tol<S>());
  const Vector3<S> a = newton_accel(m, qd, T, F).cast<S>();
  for (int k = 1; k <= 400; ++k) {
    ASSERT_EQ(obs.update(S(dt), S(m), q, S(T), a), Status::kOk);
    if (k % 50 != 0) continue;
    EXPECT_NEAR(double(obs.force_w().x()), F.x() * (1 - std::exp(-3.0 * k * dt)), 20 * tol<S>()) << k;
    EXPECT_NEAR(double(obs.force_w().y()), F.y() * (1 - std::exp(-5.0 * k * dt)), 20 * tol<S>()) << k;
    EXPECT_EQ(obs.force_w().z(), S(0));  // w_z = 0: not estimated (the vertical has its own models)
  }
}

TYPED_TEST(ControlTest, ForceObserverSeesNoForceInAThrustStepWhenItKnowsTheMotorLag) {
  using S = TypeParam;
  // The rotors follow a thrust step with the motor lag tau; the vehicle feels
  // only that thrust. An observer that knows tau reads no outside force; one
  // that takes the command as the thrust reads a phantom of up to
  // (T1 - T0) sin(tilt) / sqrt 2 per horizontal axis.
  const double m = 1.56, T0 = 14.0, T1 = 18.0, dt = 0.002, tau = 0.03, tilt = 0.2;
  const Quaternion<S> q = tilted<S>(tilt);
  const Eigen::Quaterniond qd = q.template cast<double>();
  double worst[2] = {0.0, 0.0};
  for (int knows = 0; knows < 2; ++knows) {
    estimation::ExternalForceObserver<S> obs;
    estimation::ExternalForceObserverOptions<S> o;
    o.thrust_lag_s = S(knows ? tau : 0.0);
    o.bandwidth_rad_s = Vector3<S>(S(3), S(3), S(3));
    ASSERT_EQ(obs.configure(o), Status::kOk);
    ASSERT_EQ(obs.update(S(dt), S(m), q, S(T0), newton_accel(m, qd, T0, Eigen::Vector3d::Zero()).cast<S>()),
              Status::kOk);
    for (int k = 1; k <= 200; ++k) {
      const double T_true = T1 + (T0 - T1) * std::exp(-k * dt / tau);  // first order, exact
      const Vector3<S> a = newton_accel(m, qd, T_true, Eigen::Vector3d::Zero()).cast<S>();
      ASSERT_EQ(obs.update(S(dt), S(m), q, S(T1), a), Status::kOk);
      worst[knows] = std::max(worst[knows], double(obs.force_w().norm()));
    }
  }
  EXPECT_LT(worst[1], 2e3 * tol<S>());
  EXPECT_GT(worst[0], 0.02 * (T1 - T0));
}

TYPED_TEST(ControlTest, ForceObserverRejectsBadInputAndKeepsItsState) {
  using S = TypeParam;
  estimation::ExternalForceObserver<S> obs;
  ASSERT_EQ(obs.configure(estimation::ExternalForceObserverOptions<S>{}), Status::kOk);
  const Quaternion<S> q = tilted<S>(0.05);
  const Vector3<S> a(S(0.3), S(-0.2), S(0.1));
  ASSERT_EQ(obs.update(S(0.002), S(1.5), q, S(15), a), Status::kOk);
  ASSERT_EQ(obs.update(S(0.002), S(1.5), q, S(15), Vector3<S>(S(1), S(0), S(0))), Status::kOk);
  const Vector3<S> f0 = obs.force_w();
  const S lag0 = obs.thrust_lag_n();
  ASSERT_GT(f0.norm(), S(0));
  const S nan = std::numeric_limits<S>::quiet_NaN(), inf = std::numeric_limits<S>::infinity();
  const S denormal = std::numeric_limits<S>::denorm_min();
  const Quaternion<S> q_bad(S(1.1), S(0), S(0), S(0));
  EXPECT_EQ(obs.update(nan, S(1.5), q, S(15), a), Status::kNonFinite);
  EXPECT_EQ(obs.update(S(0.002), S(1.5), q, inf, a), Status::kNonFinite);
  EXPECT_EQ(obs.update(S(0.002), S(1.5), q, S(15), Vector3<S>(S(0), nan, S(0))), Status::kNonFinite);
  EXPECT_EQ(obs.update(denormal, S(1.5), q, S(15), a), Status::kOutOfRange);  // a dt that means nothing
  EXPECT_EQ(obs.update(S(0.5), S(1.5), q, S(15), a), Status::kOutOfRange);
  EXPECT_EQ(obs.update(S(0.002), S(0), q, S(15), a), Status::kOutOfRange);
  EXPECT_EQ(obs.update(S(0.002), S(1.5), q, S(-1), a), Status::kOutOfRange);
  EXPECT_EQ(obs.update(S(0.002), S(1.5), q_bad, S(15), a), Status::kOutOfRange);
  EXPECT_EQ(obs.update(S(0.002), S(1.5), q, S(15), Vector3<S>(S(2e3), S(0), S(0))), Status::kOutOfRange);
  EXPECT_EQ(obs.force_w(), f0);
  EXPECT_EQ(obs.thrust_lag_n(), lag0);
  estimation::ExternalForceObserverOptions<S> bad;
  bad.bandwidth_rad_s.x() = S(-1);
  EXPECT_EQ(obs.configure(bad), Status::kInvalidParameter);
  bad.bandwidth_rad_s.x() = nan;
  EXPECT_EQ(obs.configure(bad), Status::kNonFinite);
  EXPECT_EQ(obs.force_w(), f0);
}

TYPED_TEST(StepTest, ForceFeedForwardRemovesTheHoverOffsetInASteadyWind) {
  using S = TypeParam;
  // P-only position loop (the paper's controller) in a steady horizontal
  // force F: it settles where Kp e m = F, e = F / (m Kp). The observer fed
  // with the plant's acceleration over each control step and the thrust
  // commanded over it reads F; fed forward as -F / m it leaves no offset.
  const double m = 1.56, kp_xy = 2.25;
  const Eigen::Vector3d F(0.6, -0.35, 0.0);
  double offset[2] = {0, 0};
  for (int ff = 0; ff < 2; ++ff) {
    control::CascadeConfig<S> cfg;
    cfg.position_gains.integrator_enabled = false;
    Cascade<S> c;
    ASSERT_EQ(c.configure(vehicle<S>(m), cfg), Status::kOk);
    model::ConstantWrench<S> wind;
    wind.wrench.force_w = F.cast<S>();
    sim::Plant<S, model::ConstantWrench<S>> plant(wind);
    const auto p = vehicle<S>(m);
    ASSERT_EQ(plant.configure(p), Status::kOk);
    const Vector3<S> p_ref(S(0), S(0), S(1));
    ASSERT_EQ(plant.reset(hover_state<S>(p, p_ref)), Status::kOk);
    estimation::ExternalForceObserver<S> obs;
    ASSERT_EQ(obs.configure(estimation::ExternalForceObserverOptions<S>{}), Status::kOk);
    const S dt = S(kControlDivider * kPhysicsDt);
    Vector3<S> v_prev = plant.state().v_w;
    S thrust_prev = S(m * 9.81);
    Vector3<S> p_end = Vector3<S>::Zero();
    run_closed_loop<S>(
        plant, p.mass_kg, 12.0,
        [&](const model::QuadrotorState<S>& x) {
          EXPECT_EQ(obs.update(dt, S(m), x.q_wb, thrust_prev, ((x.v_w - v_prev) / dt).eval()), Status::kOk);
          v_prev = x.v_w;
          PositionSetpoint<S> sp;
          sp.p_w = p_ref;
          if (ff) sp.a_w = -obs.force_w() / S(m);
          control::CascadeOutput<S> o;
          EXPECT_EQ(c.step(x, sp, dt, o), Status::kOk);
          thrust_prev = o.force_n.sum();
          return o.omega_rad_s;
        },
        [&](double, const model::QuadrotorState<S>& x) { p_end = x.p_w; });
    offset[ff] = double((p_end - p_ref).template head<2>().norm());
    if (ff) {
      // 2 %: the observer reads the force the rotors produce from the command,
      // and the plant's rotors lag it by 30 ms (the observer's default lag).
      EXPECT_NEAR(double(obs.force_w().x()), F.x(), 0.02 * F.norm());
      EXPECT_NEAR(double(obs.force_w().y()), F.y(), 0.02 * F.norm());
    }
  }
  const double balance = F.norm() / (m * kp_xy);
  // The slowest xy pole, -zeta wn = -1.2 s^-1: after 12 s, e^-14 is left.
  EXPECT_NEAR(offset[0], balance, 0.02 * balance);
  EXPECT_LT(offset[1], 0.02 * balance);
  std::printf("[figures] %s steady wind %.2f N: offset %.2f cm P-only (force balance %.2f cm), %.3f cm fed forward\n",
              std::is_same<S, float>::value ? "float " : "double", F.norm(), 100 * offset[0], 100 * balance,
              100 * offset[1]);
}

// -----------------------------------------------------------------------------
// Runtime switches, bad input, allocation, multi-rate.

using testing::bit_equal;

/// A 2 s closed-loop flight (a setpoint moving in x and z, yaw turning) on a
/// plant driven by `driver`; every step, `each(x, sp, dt)` is called too.
template <typename S, typename Driver, typename Each>
void fly(Driver& driver, Each&& each) {
  const auto p = vehicle<S>(1.56);
  sim::Plant<S> plant;
  EXPECT_EQ(plant.configure(p), Status::kOk);
  EXPECT_EQ(plant.reset(hover_state<S>(p, Vector3<S>(S(0), S(0), S(0.3)))), Status::kOk);
  const S dt = S(kControlDivider * kPhysicsDt);
  int k = 0;
  run_closed_loop<S>(
      plant, p.mass_kg, 2.0,
      [&](const model::QuadrotorState<S>& x) {
        PositionSetpoint<S> sp;
        const S t = S(k++) * dt;
        sp.p_w = Vector3<S>(S(0.3) * t, S(0), S(0.3) + S(0.05) * std::sin(S(3) * t));
        sp.v_w = Vector3<S>(S(0.3), S(0), S(0.15) * std::cos(S(3) * t));
        sp.yaw_rad = S(3) * t - S(3.0);  // crosses -pi .. +pi
        sp.yaw_rate_rad_s = S(3);
        control::CascadeOutput<S> o;
        EXPECT_EQ(driver.step(x, sp, dt, o), Status::kOk);
        each(x, sp, dt);
        return o.omega_rad_s;
      },
      [](double, const model::QuadrotorState<S>&) {});
}

TYPED_TEST(ControlTest, SwitchedOffPoliciesAreBitIdenticalToTheNoneTypes) {
  using S = TypeParam;
  Cascade<S> none;  // NoCompensation, ConstantMass(1.56)
  Cascade<S, FixedRatio<S>, payload::ConstantMass<S>> off(FixedRatio<S>{S(0.9)},
                                                          payload::ConstantMass<S>(S(1.3)));
  off.set_compensation_enabled(false);
  off.set_mass_compensation_enabled(false);
  Cascade<S, FixedRatio<S>, payload::ConstantMass<S>> on(FixedRatio<S>{S(0.9)},
                                                         payload::ConstantMass<S>(S(1.3)));
  int mismatches = 0, steps = 0;
  fly<S>(none, [&](const model::QuadrotorState<S>& x, const PositionSetpoint<S>& sp, S dt) {
    control::CascadeOutput<S> a, b;
    EXPECT_EQ(off.step(x, sp, dt, a), Status::kOk);
    EXPECT_EQ(on.step(x, sp, dt, b), Status::kOk);
    if (!bit_equal(a, none.last_output())) ++mismatches;
    ++steps;
    // Switched on, the policies act: forces scaled by exactly 0.9, mass 1.3 kg.
    EXPECT_TRUE(b.force_n == (b.force_mixer_n * S(0.9)).eval());
    EXPECT_EQ(b.mass_kg, S(1.3));
  });
  EXPECT_EQ(mismatches, 0) << "of " << steps << " steps";
  EXPECT_EQ(steps, 1000);
}

TYPED_TEST(ControlTest, BadInputHoldsLastValidCommandAndLeavesStateUnchanged) {
  using S = TypeParam;
  const S nan = std::numeric_limits<S>::quiet_NaN(), inf = std::numeric_limits<S>::infinity();
  Cascade<S> twin, victim;
  // Before any valid step: level hover at the nominal mass.
  {
    control::CascadeOutput<S> o;
    model::QuadrotorState<S> x;
    x.p_w.x() = nan;
    EXPECT_EQ(victim.step(x, PositionSetpoint<S>{}, S(0.002), o), Status::kNonFinite);
    const S w_hover = model::QuadrotorParams<S>{}.hover_omega_rad_s(S(1.56));
    EXPECT_TRUE(near(o.omega_rad_s, Vector4<S>::Constant(w_hover), 10 * tol<S>() * double(w_hover)));
  }
  int bad = 0;
  fly<S>(twin, [&](const model::QuadrotorState<S>& x, const PositionSetpoint<S>& sp, S dt) {
    // Every step: a burst of bad inputs first, then the valid one.
    const control::CascadeOutput<S> held = victim.last_output();
    for (int kind = 0; kind < 12; ++kind) {
      model::QuadrotorState<S> xb = x;
      PositionSetpoint<S> sb = sp;
      S db = dt;
      switch (kind) {
        case 0: xb.p_w.z() = nan; break;
        case 1: xb.v_w.x() = inf; break;
        case 2: xb.q_wb.w() = nan; break;
        case 3: xb.omega_b.y() = -inf; break;
        case 4: sb.p_w.x() = nan; break;
        case 5: sb.v_w.z() = inf; break;
        case 6: sb.a_w.y() = nan; break;
        case 7: sb.yaw_rad = inf; break;
        case 8: db = S(0); break;
        case 9: db = S(-0.002); break;
        case 10: db = nan; break;
        case 11: xb.q_wb.coeffs().setZero(); break;
      }
      control::CascadeOutput<S> o;
      const Status s = victim.step(xb, sb, db, o);
      EXPECT_NE(s, Status::kOk) << "kind " << kind;
      EXPECT_TRUE(bit_equal(o, held)) << "kind " << kind;
      EXPECT_TRUE(o.omega_rad_s.allFinite());
      ++bad;
    }
    control::CascadeOutput<S> o;
    EXPECT_EQ(victim.step(x, sp, dt, o), Status::kOk);
    // State unchanged by the bad calls: the victim tracks its twin exactly.
    EXPECT_TRUE(bit_equal(o, twin.last_output()));
  });
  EXPECT_EQ(bad, 12000);
}

/// A compensation policy whose ratio the test sets, test-local.
template <typename S>
struct SettableRatio {
  S r = S(1);
  Status rotor_force_ratio(const Vector3<S>&, const Quaternion<S>&, const Vector3<S>&,
                           Vector4<S>& ratio) const {
    ratio.setConstant(r);
    return Status::kOk;
  }
};

TYPED_TEST(ControlTest, NonFiniteIntermediateRestoresEveryStage) {
  using S = TypeParam;
  // With max_force_ratio at the largest finite value a policy's ratio of that
  // value passes the clamp, the compensated forces are inf and the step fails
  // after every stage has run (cascade.hpp: it must then restore them all).
  const S huge = std::numeric_limits<S>::max();
  control::CascadeConfig<S> cfg;
  cfg.max_force_ratio = huge;
  Cascade<S, SettableRatio<S>, payload::ConstantMass<S>> twin, victim;
  ASSERT_EQ(twin.configure(vehicle<S>(1.56), cfg), Status::kOk);
  ASSERT_EQ(victim.configure(vehicle<S>(1.56), cfg), Status::kOk);
  int steps = 0, poisoned = 0;
  fly<S>(twin, [&](const model::QuadrotorState<S>& x, const PositionSetpoint<S>& sp, S dt) {
    // Every 7th step fails first: 7 and the position divider 5 are coprime, so
    // the failures meet every phase of the position countdown.
    if (steps++ % 7 == 3) {
      const control::CascadeOutput<S> held = victim.last_output();
      victim.compensation().r = huge;
      control::CascadeOutput<S> o;
      EXPECT_EQ(victim.step(x, sp, dt, o), Status::kOutOfRange);
      EXPECT_TRUE(bit_equal(o, held));
      EXPECT_TRUE(bit_equal(victim.last_output(), held));
      victim.compensation().r = S(1);
      ++poisoned;
    }
    control::CascadeOutput<S> o;
    EXPECT_EQ(victim.step(x, sp, dt, o), Status::kOk);
    // Nothing of the failed step remains: the victim tracks its twin exactly.
    EXPECT_TRUE(bit_equal(o, twin.last_output()));
    EXPECT_TRUE(victim.position().integral_m_s2() == twin.position().integral_m_s2());
    EXPECT_TRUE(victim.rate().integral_rad_s2() == twin.rate().integral_rad_s2());
    EXPECT_TRUE(victim.rate().last_command() == twin.rate().last_command());
    EXPECT_TRUE(victim.attitude().last_command() == twin.attitude().last_command());
    const control::PositionCommand<S>& a = victim.position().last_command();
    const control::PositionCommand<S>& b = twin.position().last_command();
    EXPECT_TRUE(a.thrust_w == b.thrust_w && a.q_des_wb.coeffs() == b.q_des_wb.coeffs() &&
                a.a_cmd_w == b.a_cmd_w);
    EXPECT_EQ(a.thrust_n, b.thrust_n);
    EXPECT_EQ(a.saturation, b.saturation);
  });
  EXPECT_GT(poisoned, 100);
  EXPECT_GT(twin.position().integral_m_s2().norm(), S(0));  // the integrators did move
}

/// A policy with both entries, told apart by their ratios, test-local.
template <typename S>
struct TwoEntries {
  Status rotor_force_ratio(const Vector3<S>&, const Quaternion<S>&, const Vector3<S>&,
                           Vector4<S>& ratio) const {
    ratio.setConstant(S(0.9));
    return Status::kOk;
  }
  Status rotor_force_ratio_checked(const Vector3<S>&, const Quaternion<S>&, const Vector3<S>&,
                                   Vector4<S>& ratio) const {
    ratio.setConstant(S(0.8));
    return Status::kOk;
  }
};

TYPED_TEST(ControlTest, CascadeCallsThePolicysEntryForCheckedInputsWhenItHasOne) {
  using S = TypeParam;
  static_assert(aero::has_checked_force_ratio_v<TwoEntries<S>, S>, "");
  static_assert(!aero::has_checked_force_ratio_v<SettableRatio<S>, S>, "");
  Cascade<S, TwoEntries<S>, payload::ConstantMass<S>> both;
  Cascade<S, SettableRatio<S>, payload::ConstantMass<S>> one;
  const model::QuadrotorState<S> x = hover_state<S>(vehicle<S>(1.56), Vector3<S>(S(0), S(0), S(0.25)));
  PositionSetpoint<S> sp;
  sp.p_w = x.p_w;
  control::CascadeOutput<S> a, b;
  ASSERT_EQ(both.step(x, sp, S(0.002), a), Status::kOk);
  ASSERT_EQ(one.step(x, sp, S(0.002), b), Status::kOk);
  EXPECT_EQ(a.force_ratio, Vector4<S>::Constant(S(0.8)));
  EXPECT_EQ(b.force_ratio, Vector4<S>::Ones());
}

TYPED_TEST(ControlTest, StagesAloneHoldTheirLastValidOutput) {
  using S = TypeParam;
  const S nan = std::numeric_limits<S>::quiet_NaN();
  PositionController<S> pc;
  control::PositionCommand<S> c;
  model::QuadrotorState<S> x;
  PositionSetpoint<S> sp;
  sp.p_w.z() = S(0.1);
  ASSERT_EQ(pc.update(x, sp, S(1.56), S(0.01), c), Status::kOk);
  const Vector3<S> i0 = pc.integral_m_s2();
  const Vector3<S> f0 = c.thrust_w;
  control::PositionCommand<S> d;
  EXPECT_EQ(pc.update(x, sp, nan, S(0.01), d), Status::kNonFinite);
  EXPECT_EQ(pc.update(x, sp, S(-1), S(0.01), d), Status::kInvalidParameter);
  EXPECT_EQ(pc.update(x, sp, S(1.56), S(0), d), Status::kNonPositiveStep);
  EXPECT_EQ(d.thrust_w, f0);
  EXPECT_EQ(pc.integral_m_s2(), i0);

  RateController<S> rc;
  Vector3<S> tau;
  ASSERT_EQ(rc.update(Vector3<S>::Zero(), Vector3<S>::UnitX(), S(0.002), tau), Status::kOk);
  const Vector3<S> t0 = tau;
  Vector3<S> t1;
  EXPECT_EQ(rc.update(Vector3<S>::Zero(), Vector3<S>::UnitX(), S(0), t1), Status::kNonPositiveStep);
  EXPECT_EQ(rc.update(Vector3<S>::Constant(nan), Vector3<S>::UnitX(), S(0.002), t1), Status::kNonFinite);
  EXPECT_EQ(t1, t0);

  AttitudeController<S> ac;
  Vector3<S> w;
  ASSERT_EQ(ac.update(Quaternion<S>::Identity(), axis_angle<S>(0.2, {1, 0, 0}), Vector3<S>::Zero(), w),
            Status::kOk);
  const Vector3<S> w0 = w;
  Vector3<S> w1;
  EXPECT_EQ(ac.update(Quaternion<S>(nan, S(0), S(0), S(0)), Quaternion<S>::Identity(),
                      Vector3<S>::Zero(), w1),
            Status::kNonFinite);
  EXPECT_EQ(w1, w0);
}

/// Policies that fail: the cascade falls back to the none behaviour and says so.
template <typename S>
struct BrokenCompensation {
  Status rotor_force_ratio(const Vector3<S>&, const Quaternion<S>&, const Vector3<S>&,
                           Vector4<S>& ratio) const {
    ratio.setConstant(std::numeric_limits<S>::quiet_NaN());
    return Status::kOk;
  }
};
template <typename S>
struct BrokenMass {
  S mass_kg() const { return std::numeric_limits<S>::quiet_NaN(); }
};

TYPED_TEST(ControlTest, FailingPoliciesFallBackToNoneAndReportIt) {
  using S = TypeParam;
  Cascade<S, BrokenCompensation<S>, BrokenMass<S>> broken;
  Cascade<S> none;
  model::QuadrotorState<S> x = hover_state<S>(vehicle<S>(1.56), Vector3<S>(S(0), S(0), S(0.25)));
  x.omega_b = Vector3<S>(S(0.1), S(-0.2), S(0.05));
  PositionSetpoint<S> sp;
  sp.p_w = Vector3<S>(S(0.1), S(0), S(0.3));
  control::CascadeOutput<S> a, b;
  ASSERT_EQ(broken.step(x, sp, S(0.002), a), Status::kOk);
  ASSERT_EQ(none.step(x, sp, S(0.002), b), Status::kOk);
  EXPECT_EQ(a.compensation_status, Status::kNonFinite);
  EXPECT_EQ(a.mass_status, Status::kNonFinite);
  EXPECT_EQ(a.omega_rad_s, b.omega_rad_s);
  EXPECT_EQ(a.mass_kg, S(1.56));
}

TYPED_TEST(ControlTest, CascadeStepDoesNotAllocate) {
  using S = TypeParam;
  Cascade<S, FixedRatio<S>, payload::ConstantMass<S>> c;
  model::QuadrotorState<S> x = hover_state<S>(vehicle<S>(1.56), Vector3<S>(S(0), S(0), S(0.25)));
  PositionSetpoint<S> sp;
  sp.p_w = Vector3<S>(S(0.2), S(0.1), S(0.3));
  control::CascadeOutput<S> o;
  const std::size_t n = testing::allocations_in([&] {
    for (int k = 0; k < 100; ++k) {
      c.step(x, sp, S(0.002), o);
      x.omega_b.x() += S(0.001);
    }
    x.p_w.x() = std::numeric_limits<S>::quiet_NaN();
    c.step(x, sp, S(0.002), o);
  });
  EXPECT_EQ(n, 0u);
  EXPECT_TRUE(o.omega_rad_s.allFinite());
}

TYPED_TEST(ControlTest, StagesRunAtTheirOwnRates) {
  using S = TypeParam;
  Cascade<S> c;
  EXPECT_EQ(c.position_divider(), 5u);
  EXPECT_EQ(c.attitude_divider(), 1u);
  control::CascadeConfig<S> cfg;
  cfg.attitude_rate_hz = S(250);
  ASSERT_EQ(c.configure(vehicle<S>(1.56), cfg), Status::kOk);
  model::QuadrotorState<S> x = hover_state<S>(vehicle<S>(1.56), Vector3<S>::Zero());
  PositionSetpoint<S> sp;
  for (int k = 0; k < 20; ++k) {
    control::CascadeOutput<S> o;
    ASSERT_EQ(c.step(x, sp, S(0.002), o), Status::kOk);
    EXPECT_EQ((o.stages & control::kStageRate) != 0, true);
    EXPECT_EQ((o.stages & control::kStageAttitude) != 0, k % 2 == 0) << k;
    EXPECT_EQ((o.stages & control::kStagePosition) != 0, k % 5 == 0) << k;
  }
  // Non-integer ratios and a slower rate loop are rejected; nothing changes.
  cfg.attitude_rate_hz = S(300);
  EXPECT_EQ(c.configure(vehicle<S>(1.56), cfg), Status::kInvalidParameter);
  cfg.attitude_rate_hz = S(1000);
  EXPECT_EQ(c.configure(vehicle<S>(1.56), cfg), Status::kInvalidParameter);
  EXPECT_EQ(c.attitude_divider(), 2u);
}

// --- Issue 20, items 6-8: no input, accepted or rejected, may cut the motors.

/// Hover at p_w with the setpoint on it: the force balance T = m g, level, so
/// the rotors carry sum k_f w_i^2 = m g and spin near sqrt(m g / (4 k_f)) (a rate
/// integrator charged by an earlier rate error leaves a small constant torque,
/// hence the 0.1 % per rotor).
template <typename S>
void expect_hover_command(const control::CascadeOutput<S>& o, const char* what) {
  const model::QuadrotorParams<S> p;
  const double w_hover = double(p.hover_omega_rad_s(S(1.56)));
  const double mg = 1.56 * double(kGravity<S>);
  ASSERT_TRUE(o.omega_rad_s.allFinite()) << what;
  const double lift = double(p.k_f) * o.omega_rad_s.template cast<double>().squaredNorm();
  EXPECT_NEAR(lift, mg, 10 * tol<S>() * mg) << what;
  EXPECT_TRUE(near(o.omega_rad_s.template cast<double>(), Eigen::Vector4d::Constant(w_hover),
                   1e-3 * w_hover))
      << what << ": " << o.omega_rad_s.transpose();
}

/// Every intermediate of an accepted step is finite.
template <typename S>
bool all_outputs_finite(const control::CascadeOutput<S>& o) {
  return o.omega_rad_s.allFinite() && o.force_n.allFinite() && o.force_mixer_n.allFinite() &&
         std::isfinite(o.thrust_n) && o.torque_b.allFinite() && o.omega_des_b.allFinite() &&
         o.q_des_wb.coeffs().allFinite();
}

/// Feeds `bad` (one call) between valid steps; checks it is rejected with the
/// held command, that the victim then tracks a twin that never saw it, and that
/// 10 s of hover input later the rotors hover (no permanent cut).
template <typename S, typename Bad>
void expect_bad_step_is_harmless(Bad&& bad, const char* what) {
  const auto p = vehicle<S>(1.56);
  Cascade<S> twin, victim;
  const model::QuadrotorState<S> x = hover_state<S>(p, Vector3<S>(S(0), S(0), S(0.25)));
  PositionSetpoint<S> sp;
  sp.p_w = x.p_w;
  model::QuadrotorState<S> xr = x;
  xr.omega_b.x() = S(0.1);  // a rate change, so the rate derivative is non-zero
  control::CascadeOutput<S> a, b;
  ASSERT_EQ(twin.step(x, sp, S(0.002), a), Status::kOk);
  ASSERT_EQ(victim.step(x, sp, S(0.002), b), Status::kOk);
  const control::CascadeOutput<S> held = victim.last_output();
  const Status s = bad(victim, xr, sp);
  EXPECT_NE(s, Status::kOk) << what;
  EXPECT_TRUE(bit_equal(victim.last_output(), held)) << what;
  EXPECT_TRUE(all_outputs_finite(victim.last_output())) << what;
  ASSERT_EQ(twin.step(xr, sp, S(0.002), a), Status::kOk);
  ASSERT_EQ(victim.step(xr, sp, S(0.002), b), Status::kOk);
  EXPECT_TRUE(bit_equal(a, b)) << what << ": the rejected call changed the state";
  for (int k = 0; k < 5000; ++k) {
    ASSERT_EQ(victim.step(x, sp, S(0.002), b), Status::kOk) << what;
    ASSERT_TRUE(all_outputs_finite(b)) << what << " at step " << k;
  }
  expect_hover_command(b, what);
}

TYPED_TEST(ControlTest, CascadeRejectsDenormalDtAndKeepsHoldingTheCommand) {
  using S = TypeParam;
  for (const S dt : {std::numeric_limits<S>::denorm_min(), std::numeric_limits<S>::min(),
                     S(1e-7), S(0.5), std::numeric_limits<S>::max()}) {
    expect_bad_step_is_harmless<S>(
        [&](Cascade<S>& c, const model::QuadrotorState<S>& x, const PositionSetpoint<S>& sp) {
          control::CascadeOutput<S> o;
          const Status st = c.step(x, sp, dt, o);
          EXPECT_TRUE(st != Status::kOk || all_outputs_finite(o));
          if (st != Status::kOk) {
            EXPECT_TRUE(bit_equal(o, c.last_output()));
          }
          return st;
        },
        "dt outside [1e-5, 0.1] s");
  }
}

TYPED_TEST(ControlTest, CascadeRejectsAbsurdGyroAndSetpointAndKeepsHoldingTheCommand) {
  using S = TypeParam;
  const S big = std::numeric_limits<S>::max() / S(4);
  for (int kind = 0; kind < 8; ++kind) {
    expect_bad_step_is_harmless<S>(
        [&](Cascade<S>& c, model::QuadrotorState<S> x, PositionSetpoint<S> sp) {
          switch (kind) {
            case 0: x.omega_b.x() = S(1.8e20); break;  // the float one-step cut
            case 1: x.omega_b.y() = big; break;        // 1e306 rad/s in double
            case 2: sp.p_w.x() = big; break;           // 3e38 m in float
            case 3: x.p_w.z() = -big; break;
            case 4: x.v_w.x() = big; break;
            case 5: sp.a_w.z() = big; break;
            case 6: sp.yaw_rate_rad_s = big; break;
            case 7: sp.v_w.y() = S(1e20); break;
          }
          control::CascadeOutput<S> o;
          return c.step(x, sp, S(0.002), o);
        },
        "input outside its physical range");
  }
}

TYPED_TEST(ControlTest, CascadeConfigureRejectsParametersOutsidePhysicalRanges) {
  using S = TypeParam;
  Cascade<S> c;
  const S huge = S(3.4e38);
  for (int kind = 0; kind < 7; ++kind) {
    auto p = vehicle<S>(1.56);
    control::CascadeConfig<S> cfg;
    switch (kind) {
      case 0: cfg.rate_gains.kp.x() = huge; break;
      case 1: p.mass_kg = std::numeric_limits<S>::min(); break;  // 1e-308 kg in double
      case 2: cfg.rate_gains.kd.y() = huge; break;
      case 3: cfg.attitude_gains.k_roll_pitch = huge; break;
      case 4: cfg.position_gains.kp.z() = huge; break;
      case 5: cfg.derive_thrust_limits_from_vehicle = false;
              cfg.position_limits.max_thrust_n = huge; break;
      case 6: cfg.rate_gains.derivative_cutoff_hz = huge; break;
    }
    EXPECT_EQ(c.configure(p, cfg), Status::kInvalidParameter) << "kind " << kind;
    EXPECT_EQ(c.nominal_mass_kg(), S(1.56));
    EXPECT_EQ(c.rate().gains().kp, control::RateGains<S>{}.kp);
  }
  // Nothing changed: the default cascade still hovers.
  const model::QuadrotorState<S> x = hover_state<S>(vehicle<S>(1.56), Vector3<S>::Zero());
  control::CascadeOutput<S> o;
  ASSERT_EQ(c.step(x, PositionSetpoint<S>{}, S(0.002), o), Status::kOk);
  expect_hover_command(o, "after rejected configure");
}

TYPED_TEST(ControlTest, CascadeNeverTurnsAMixerFailureIntoZeroSpeeds) {
  using S = TypeParam;
  // Every finite input either gives finite rotor speeds (kOk) or the held,
  // finite command: seeded random states and setpoints spread over 80 orders of
  // magnitude (both scalars) including values beyond the accepted ranges.
  sim::Random rng(20);
  const auto draw = [&] {
    const double sign = rng.uniform() < 0.5 ? -1.0 : 1.0;  // drawn first: the order is fixed
    return S(sign * std::pow(10.0, rng.uniform(-40.0, 40.0)));
  };
  Cascade<S> c;
  const auto p = vehicle<S>(1.56);
  int ok = 0;
  for (int k = 0; k < 3000; ++k) {
    model::QuadrotorState<S> x = hover_state<S>(p, Vector3<S>::Zero());
    PositionSetpoint<S> sp;
    const int which = k % 6;
    if (which == 0) x.omega_b = Vector3<S>(draw(), draw(), draw());
    if (which == 1) x.p_w = Vector3<S>(draw(), draw(), draw());
    if (which == 2) sp.p_w = Vector3<S>(draw(), draw(), draw());
    if (which == 3) sp.a_w = Vector3<S>(draw(), draw(), draw());
    if (which == 4) x.v_w = Vector3<S>(draw(), draw(), draw());
    const S dt = which == 5 ? std::abs(draw()) : S(0.002);
    control::CascadeOutput<S> o;
    const Status s = c.step(x, sp, dt, o);
    ASSERT_TRUE(o.omega_rad_s.allFinite()) << k;
    if (s == Status::kOk) {
      ++ok;
      ASSERT_TRUE(all_outputs_finite(o)) << k;
    }
    ASSERT_TRUE(all_outputs_finite(c.last_output())) << k;
  }
  EXPECT_GT(ok, 0);
  // And it still flies: hover input gives hover speeds.
  control::CascadeOutput<S> o;
  c.reset();
  const model::QuadrotorState<S> x = hover_state<S>(p, Vector3<S>::Zero());
  for (int k = 0; k < 5000; ++k) ASSERT_EQ(c.step(x, PositionSetpoint<S>{}, S(0.002), o), Status::kOk);
  expect_hover_command(o, "after the random inputs");
}

TYPED_TEST(ControlTest, RateControllerRejectsDenormalDtAndAbsurdRatesAndKeepsItsState) {
  using S = TypeParam;
  RateController<S> twin, victim;
  Vector3<S> ta, tb;
  ASSERT_EQ(twin.update(Vector3<S>::Zero(), Vector3<S>::Zero(), S(0.002), ta), Status::kOk);
  ASSERT_EQ(victim.update(Vector3<S>::Zero(), Vector3<S>::Zero(), S(0.002), tb), Status::kOk);
  const Vector3<S> w = Vector3<S>(S(0.1), S(0), S(0));
  const Vector3<S> held = victim.last_command();
  for (const S dt : {std::numeric_limits<S>::denorm_min(), S(1e-7), S(0.5)}) {
    Vector3<S> t;
    EXPECT_EQ(victim.update(w, Vector3<S>::Zero(), dt, t), Status::kOutOfRange);
    EXPECT_EQ(t, held);
  }
  Vector3<S> t;
  EXPECT_EQ(victim.update(Vector3<S>::Constant(std::numeric_limits<S>::max() / S(4)),
                          Vector3<S>::Zero(), S(0.002), t), Status::kOutOfRange);
  EXPECT_EQ(victim.update(Vector3<S>::Zero(), Vector3<S>::Constant(S(1e20)), S(0.002), t),
            Status::kOutOfRange);
  EXPECT_EQ(t, held);
  // The state is unchanged: the next valid update matches the twin, and it is
  // the analytic P+I+D torque of a 0.1 rad/s measured-rate step.
  ASSERT_EQ(twin.update(w, Vector3<S>::Zero(), S(0.002), ta), Status::kOk);
  ASSERT_EQ(victim.update(w, Vector3<S>::Zero(), S(0.002), tb), Status::kOk);
  EXPECT_EQ(ta, tb);
  EXPECT_TRUE(tb.allFinite());
  const control::RateGains<S> g;
  const double k = 1 - std::exp(-2 * 3.14159265358979 * double(g.derivative_cutoff_hz) * 0.002);
  const double alpha = -double(g.kp.x()) * 0.1 - double(g.ki.x()) * 0.1 * 0.002 -
                       double(g.kd.x()) * k * 0.1 / 0.002;
  EXPECT_NEAR(double(tb.x()), 6.6e-3 * alpha, 1e3 * tol<S>() * std::abs(6.6e-3 * alpha));
}

TYPED_TEST(ControlTest, StageGainsOutsidePhysicalRangesAreRejected) {
  using S = TypeParam;
  const S huge = S(3.4e38);
  control::RateGains<S> rg;
  rg.kp.x() = huge;
  EXPECT_EQ(rg.validate(), Status::kInvalidParameter);
  RateController<S> rc;
  EXPECT_EQ(rc.configure(rg), Status::kInvalidParameter);
  EXPECT_EQ(rc.set_inertia(Matrix3<S>::Identity() * huge), Status::kInvalidParameter);
  control::AttitudeGains<S> ag;
  ag.max_yaw_rate_rad_s = huge;
  EXPECT_EQ(ag.validate(), Status::kInvalidParameter);
  control::PositionGains<S> pg;
  pg.ki.y() = huge;
  EXPECT_EQ(pg.validate(), Status::kInvalidParameter);
  // The defaults are inside.
  EXPECT_EQ(control::RateGains<S>{}.validate(), Status::kOk);
  EXPECT_EQ(control::AttitudeGains<S>{}.validate(), Status::kOk);
  EXPECT_EQ(control::PositionGains<S>{}.validate(), Status::kOk);
  EXPECT_EQ(control::PositionLimits<S>{}.validate(), Status::kOk);
}

}  // namespace
}  // namespace pvcoat
