// tests/fuzz/fuzz_cascade.cpp — the cascade (control/cascade.hpp) stepped over
// sequences of fuzzed calls, in float and in double (the first byte picks the
// scalar): Cascade with the ground-effect compensation over a tilted panel
// (aero/ground_effect_compensation.hpp) and the constant-flow mass estimator
// (payload/constant_flow_mass_estimator.hpp). The calls: step() with fuzzed
// state estimates, setpoints and dt (mostly near hover, sometimes any double:
// NaN, Inf, denormals such as float's 1.4e-45, the largest double);
// configure() with a fuzzed vehicle and configuration; set_gains();
// the compensation's parameters and panel; valve commands and updates of the
// mass estimator; the runtime switches; reset().
//
// Invariants, after every call:
//  - rotor speeds finite and within [omega_min, omega_max] of the configured
//    vehicle whatever the Status (a held command is a command the ESCs get);
//  - kOk only with every intermediate finite (thrust, torque, rate setpoint,
//    q_des, forces, ratios, mass) and the rotor forces within the rotors'
//    [F_min, F_max] (F = k_f w^2 cannot be anything else);
//  - the force ratio of a kOk step within [min_force_ratio, max_force_ratio]
//    when the compensation ran, exactly 1 when it is off or failed (the none
//    policy); the mass used in (0, 1e3] kg;
//  - a rejected call (step, configure, set_gains, the compensation's configure)
//    changes nothing: a step rejected writes the held command, and the next
//    ordinary step gives bit for bit what a copy of the cascade that never saw
//    the rejected call gives;
//  - the integrators stay finite;
//  - after the whole sequence, 0.3 s of ordinary hover input (the state at the
//    setpoint, at rest, 500 Hz) returns kOk every step with a finite
//    hover-like command: collective thrust within the position loop's limits
//    and delivered by the rotors (sum of mixer forces = thrust when the mixer
//    did not limit thrust), so no input left a poisoned integrator behind.
#include <cmath>
#include <cstdint>
#include <cstring>
#include <type_traits>

#include "fuzz/fuzz_input.hpp"
#include "pvcoat/aero/ground_effect_compensation.hpp"
#include "pvcoat/control/cascade.hpp"
#include "pvcoat/geometry/panel.hpp"
#include "pvcoat/payload/constant_flow_mass_estimator.hpp"

namespace {

using pvcoat::Status;
using pvcoat::fuzz::Input;
using pvcoat::fuzz::num;
using pvcoat::fuzz::same_bits;
using pvcoat::fuzz::same_coeffs;

template <typename S>
using Vec3 = pvcoat::Vector3<S>;


template <typename S>
Vec3<S> vec(Input& in, double lo, double hi) {
  const S x = num<S>(in, lo, hi), y = num<S>(in, lo, hi), z = num<S>(in, lo, hi);
  return Vec3<S>(x, y, z);
}


template <typename S>
bool same_output(const pvcoat::control::CascadeOutput<S>& a, const pvcoat::control::CascadeOutput<S>& b) {
  return same_coeffs(a.omega_rad_s, b.omega_rad_s) && same_coeffs(a.force_n, b.force_n) &&
         same_coeffs(a.force_mixer_n, b.force_mixer_n) && same_coeffs(a.force_ratio, b.force_ratio) &&
         same_bits(a.thrust_n, b.thrust_n) && same_coeffs(a.torque_b, b.torque_b) &&
         same_coeffs(a.omega_des_b, b.omega_des_b) && same_coeffs(a.q_des_wb.coeffs(), b.q_des_wb.coeffs()) &&
         same_bits(a.mass_kg, b.mass_kg) && a.mixer_saturation == b.mixer_saturation &&
         a.position_saturation == b.position_saturation && a.stages == b.stages &&
         a.compensation_status == b.compensation_status && a.mass_status == b.mass_status;
}

template <typename S>
pvcoat::model::QuadrotorParams<S> fuzz_vehicle(Input& in) {
  pvcoat::model::QuadrotorParams<S> p;
  const int what = in.integer(0, 7);
  if (what == 0) return p;  // the paper's vehicle
  p.mass_kg = num<S>(in, 0.2, 5.0);
  p.arm_length_m = num<S>(in, 0.05, 0.5);
  p.rotor_radius_m = num<S>(in, 0.03, 0.3);
  p.k_f = num<S>(in, 1e-6, 2e-5);
  p.k_m = p.k_f * num<S>(in, 0.005, 0.03);
  p.omega_max_rad_s = num<S>(in, 500.0, 3000.0);
  p.omega_min_rad_s = num<S>(in, 0.0, 200.0);
  const S j = num<S>(in, 1e-3, 5e-2);
  p.inertia_kgm2 = Vec3<S>(j, j * num<S>(in, 0.8, 1.2), j * num<S>(in, 1.2, 2.0)).asDiagonal();
  p.inertia_kgm2(0, 1) = p.inertia_kgm2(1, 0) = j * num<S>(in, -0.05, 0.05);
  p.motor_time_constant_s = num<S>(in, 0.0, 0.1);
  if (what == 2) p.airframe = pvcoat::model::px4_quad_x(p.arm_length_m);
  if (what == 3) p.airframe = pvcoat::model::paper_x_airframe(p.arm_length_m);
  return p;
}

template <typename S>
pvcoat::control::CascadeConfig<S> fuzz_config(Input& in) {
  pvcoat::control::CascadeConfig<S> c;
  if (in.integer(0, 3) == 0) return c;
  c.position_gains.kp = vec<S>(in, 0.0, 10.0);
  c.position_gains.kd = vec<S>(in, 0.0, 10.0);
  c.position_gains.ki = vec<S>(in, 0.0, 3.0);
  c.position_gains.integral_limit_m_s2 = vec<S>(in, 0.0, 5.0);
  c.position_gains.integrator_enabled = in.flag();
  c.derive_thrust_limits_from_vehicle = in.flag();
  c.position_limits.max_tilt_rad = num<S>(in, 0.1, 1.5);
  c.position_limits.min_thrust_n = num<S>(in, 0.1, 5.0);
  c.position_limits.max_thrust_n = num<S>(in, 5.0, 60.0);
  c.attitude_gains.k_roll_pitch = num<S>(in, 0.0, 20.0);
  c.attitude_gains.k_yaw = num<S>(in, 0.0, 10.0);
  c.attitude_gains.max_roll_pitch_rate_rad_s = num<S>(in, 0.1, 10.0);
  c.attitude_gains.max_yaw_rate_rad_s = num<S>(in, 0.1, 5.0);
  c.rate_gains.kp = vec<S>(in, 0.0, 50.0);
  c.rate_gains.ki = vec<S>(in, 0.0, 50.0);
  c.rate_gains.kd = vec<S>(in, 0.0, 1.0);
  c.rate_gains.integral_limit_rad_s2 = vec<S>(in, 0.0, 50.0);
  c.rate_gains.derivative_cutoff_hz = num<S>(in, 1.0, 200.0);
  const S rate = S(100) * static_cast<S>(in.integer(1, 10));
  c.rate_rate_hz = rate;
  c.attitude_rate_hz = rate / static_cast<S>(in.integer(1, 3));
  c.position_rate_hz = rate / static_cast<S>(in.integer(1, 10));
  if (in.integer(0, 7) == 0) c.position_rate_hz = num<S>(in, 1.0, 1000.0);  // not a divisor
  c.min_force_ratio = num<S>(in, 0.1, 1.0);
  c.max_force_ratio = c.min_force_ratio + num<S>(in, 0.0, 0.5);
  return c;
}

template <typename S>
struct Step {
  pvcoat::model::QuadrotorState<S> x;
  pvcoat::control::PositionSetpoint<S> sp;
  S dt = S(0.002);
};

template <typename S>
Step<S> fuzz_step(Input& in) {
  Step<S> s;
  s.x.p_w = vec<S>(in, -3.0, 3.0);
  s.x.v_w = vec<S>(in, -3.0, 3.0);
  const S qw = num<S>(in, 0.7, 1.0), qx = num<S>(in, -0.3, 0.3), qy = num<S>(in, -0.3, 0.3),
          qz = num<S>(in, -1.0, 1.0);
  s.x.q_wb = pvcoat::Quaternion<S>(qw, qx, qy, qz);
  s.x.omega_b = vec<S>(in, -3.0, 3.0);
  s.sp.p_w = vec<S>(in, -3.0, 3.0);
  s.sp.v_w = vec<S>(in, -2.0, 2.0);
  s.sp.a_w = vec<S>(in, -5.0, 5.0);
  s.sp.yaw_rad = num<S>(in, -4.0, 4.0);
  s.sp.yaw_rate_rad_s = num<S>(in, -1.0, 1.0);
  s.dt = num<S>(in, 1e-4, 0.02);
  return s;
}

/// An ordinary step: level, at rest, at the setpoint (hover above the panel).
template <typename S>
Step<S> hover_step(const Vec3<S>& p_w) {
  Step<S> s;
  s.x.p_w = p_w;
  s.sp.p_w = p_w;
  s.dt = S(0.002);
  return s;
}

template <typename S>
using Comp = pvcoat::aero::GroundEffectCompensation<pvcoat::geometry::Panel<S>>;
template <typename S>
using Mass = pvcoat::payload::ConstantFlowMassEstimator<S>;
template <typename S>
using Ctl = pvcoat::control::Cascade<S, Comp<S>, Mass<S>>;

template <typename S>
struct Harness {
  Ctl<S> c;
  pvcoat::model::QuadrotorParams<S> vehicle{};
  double t_valve_s = 0.0;

  /// What every output must satisfy, whatever the status.
  void check_output(Status st, const pvcoat::control::CascadeOutput<S>& o) const {
    const S w_min = vehicle.omega_min_rad_s, w_max = vehicle.omega_max_rad_s;
    PVCOAT_FUZZ_CHECK(o.omega_rad_s.allFinite());
    PVCOAT_FUZZ_CHECK((o.omega_rad_s.array() >= w_min).all());
    PVCOAT_FUZZ_CHECK((o.omega_rad_s.array() <= w_max).all());
    PVCOAT_FUZZ_CHECK(same_output(o, c.last_output()));
    if (st != Status::kOk) return;
    PVCOAT_FUZZ_CHECK(std::isfinite(o.thrust_n));
    PVCOAT_FUZZ_CHECK(o.torque_b.allFinite());
    PVCOAT_FUZZ_CHECK(o.omega_des_b.allFinite());
    PVCOAT_FUZZ_CHECK(o.q_des_wb.coeffs().allFinite());
    PVCOAT_FUZZ_CHECK(std::abs(o.q_des_wb.norm() - S(1)) < S(1e-3));
    PVCOAT_FUZZ_CHECK(o.force_n.allFinite() && o.force_mixer_n.allFinite() && o.force_ratio.allFinite());
    const S f_min = vehicle.min_rotor_thrust_n(), f_max = vehicle.max_rotor_thrust_n();
    const S slack = S(1e-5) * f_max;
    PVCOAT_FUZZ_CHECK((o.force_mixer_n.array() >= f_min - slack).all());
    PVCOAT_FUZZ_CHECK((o.force_mixer_n.array() <= f_max + slack).all());
    if (c.compensation_enabled() && o.compensation_status == Status::kOk) {
      PVCOAT_FUZZ_CHECK((o.force_ratio.array() >= c.config().min_force_ratio).all());
      PVCOAT_FUZZ_CHECK((o.force_ratio.array() <= c.config().max_force_ratio).all());
    } else {  // off or failed: the none policy's ratio 1, unclamped (header comment)
      PVCOAT_FUZZ_CHECK((o.force_ratio.array() == S(1)).all());
    }
    PVCOAT_FUZZ_CHECK(std::isfinite(o.mass_kg) && o.mass_kg > S(0) && o.mass_kg <= S(1e3));
    PVCOAT_FUZZ_CHECK((o.stages & pvcoat::control::kStageRate) != 0);
  }

  void check_state() const {
    PVCOAT_FUZZ_CHECK(c.rate().integral_rad_s2().allFinite());
    PVCOAT_FUZZ_CHECK(c.rate().last_command().allFinite());
    PVCOAT_FUZZ_CHECK(c.position().integral_m_s2().allFinite());
    PVCOAT_FUZZ_CHECK(c.position().last_command().thrust_w.allFinite());
    PVCOAT_FUZZ_CHECK(c.attitude().last_command().allFinite());
  }

  Status step(const Step<S>& s) {
    pvcoat::control::CascadeOutput<S> o;
    const Status st = c.step(s.x, s.sp, s.dt, o);
    check_output(st, o);
    return st;
  }

  /// A call said rejected: the cascade must behave as the copy taken before it.
  void expect_unchanged(const Ctl<S>& before, const pvcoat::model::QuadrotorParams<S>& vehicle_before) {
    PVCOAT_FUZZ_CHECK(same_output(before.last_output(), c.last_output()));
    PVCOAT_FUZZ_CHECK(before.attitude_divider() == c.attitude_divider() &&
                      before.position_divider() == c.position_divider());
    Ctl<S> twin = before;
    const Step<S> probe = hover_step<S>(Vec3<S>(S(0.1), S(-0.2), S(1.0)));
    pvcoat::control::CascadeOutput<S> a, b;
    const Status sa = c.step(probe.x, probe.sp, probe.dt, a);
    const Status sb = twin.step(probe.x, probe.sp, probe.dt, b);
    (void)vehicle_before;
    PVCOAT_FUZZ_CHECK(sa == sb);
    PVCOAT_FUZZ_CHECK(same_output(a, b));
    check_output(sa, a);
  }

  void run(Input& in) {
    int ops = 0;
    while (!in.empty() && ops++ < 400) {
      const int op = in.integer(0, 15);
      const Ctl<S> before = c;
      const pvcoat::model::QuadrotorParams<S> vehicle_before = vehicle;
      if (op <= 7) {  // a step, mostly
        const Step<S> s = fuzz_step<S>(in);
        const int repeat = in.integer(1, 8);
        for (int r = 0; r < repeat; ++r) {
          const Ctl<S> b = r == 0 ? before : c;
          const Status st = step(s);
          if (st != Status::kOk) {
            expect_unchanged(b, vehicle);
            break;
          }
        }
      } else if (op == 8) {
        const pvcoat::model::QuadrotorParams<S> p = fuzz_vehicle<S>(in);
        const pvcoat::control::CascadeConfig<S> cfg = fuzz_config<S>(in);
        if (c.configure(p, cfg) == Status::kOk) {
          vehicle = p;
          check_output(Status::kNotInitialized, c.last_output());  // the held hover: speeds only
        } else {
          expect_unchanged(before, vehicle_before);
        }
      } else if (op == 9) {
        const pvcoat::control::CascadeConfig<S> cfg = fuzz_config<S>(in);
        if (c.set_gains(cfg.position_gains, cfg.attitude_gains, cfg.rate_gains) != Status::kOk) {
          expect_unchanged(before, vehicle_before);
        }
      } else if (op == 10) {  // the compensation's parameters
        typename Comp<S>::Params gp;
        gp.model.rho = num<S>(in, 0.0, 10.0);
        gp.model.rotor_radius_m = in.flag() ? vehicle.rotor_radius_m : num<S>(in, 0.01, 0.5);
        gp.min_height_m = num<S>(in, 0.01, 0.5);
        gp.min_ratio = num<S>(in, 0.1, 1.0);
        if (c.compensation().configure(gp) != Status::kOk) expect_unchanged(before, vehicle_before);
      } else if (op == 11) {  // the panel below
        pvcoat::geometry::Panel<S> panel;
        const Vec3<S> centre = vec<S>(in, -2.0, 2.0);
        const S w = num<S>(in, 0.1, 4.0), l = num<S>(in, 0.1, 4.0), tilt = num<S>(in, 0.0, 0.6),
                yaw = num<S>(in, -3.2, 3.2);
        if (panel.from_centre(centre, w, l, tilt, yaw) == Status::kOk) c.compensation().surface() = panel;
      } else if (op == 12) {  // valve
        t_valve_s += in.number(0.0, 1.0);
        (void)c.mass_policy().command_valve(t_valve_s, in.flag());
        PVCOAT_FUZZ_CHECK(std::isfinite(c.mass_policy().mass_kg()));
      } else if (op == 13) {
        t_valve_s += in.number(0.0, 5.0);
        (void)c.mass_policy().update(t_valve_s);
        PVCOAT_FUZZ_CHECK(std::isfinite(c.mass_policy().mass_kg()));
      } else if (op == 14) {
        const int which = in.integer(0, 3);
        const bool on = in.flag();
        if (which == 0) c.set_compensation_enabled(on);
        if (which == 1) c.set_mass_compensation_enabled(on);
        if (which == 2) c.set_integrator_enabled(on);
        if (which == 3) c.compensation().set_enabled(on);
      } else {
        c.reset();
        check_output(Status::kNotInitialized, c.last_output());
      }
      check_state();
    }

    // 0.3 s of ordinary hover at 500 Hz: no poisoned state may survive.
    const S rate_hz = c.config().rate_rate_hz;
    const Step<S> h = [&] {
      Step<S> s = hover_step<S>(Vec3<S>(S(0.3), S(0.2), S(0.8)));
      s.dt = S(1) / rate_hz;
      return s;
    }();
    const int n = static_cast<int>(std::ceil(S(0.3) * rate_hz));
    pvcoat::control::CascadeOutput<S> o;
    for (int k = 0; k < n; ++k) {
      const Status st = c.step(h.x, h.sp, h.dt, o);
      PVCOAT_FUZZ_CHECK(st == Status::kOk);
      check_output(st, o);
    }
    check_state();
    const auto& lim = c.position().limits();
    PVCOAT_FUZZ_CHECK(o.thrust_n >= lim.min_thrust_n && o.thrust_n <= lim.max_thrust_n);
    if ((o.mixer_saturation & pvcoat::allocation::kSaturationThrust) == 0) {
      PVCOAT_FUZZ_CHECK(std::abs(o.force_mixer_n.sum() - o.thrust_n) <=
                        S(1e-3) * (o.thrust_n + vehicle.max_rotor_thrust_n()));
    } else {
      // Thrust limited: the rotors are at a bound, not at a NaN's idle.
      PVCOAT_FUZZ_CHECK(o.force_mixer_n.sum() > S(0) || vehicle.min_rotor_thrust_n() <= S(0));
    }
  }
};

template <typename S>
void run(Input& in) {
  Harness<S> h;
  h.run(in);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Input in(data, size);
  if (in.flag()) {
    run<float>(in);
  } else {
    run<double>(in);
  }
  return 0;
}
