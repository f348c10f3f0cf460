// tests/fuzz/fuzz_payload.cpp — mass estimators and valve timing (payload/:
// constant_flow_mass_estimator, blowdown_mass_estimator,
// thrust_corrected_mass_estimator, blowdown_model, blowdown_fit, valve_timer,
// valve_clock, mass_policy) over sequences of fuzzed calls, in float and in
// double (first byte): configure() with fuzzed tanks, flows, nozzles and
// latencies; valve commands, updates, predictions and thrust measurements at
// fuzzed (sometimes decreasing, NaN or enormous) times; the blowdown model
// advanced from fuzzed states; the bench fits on fuzzed samples.
//
// Invariants, after every call:
//  - mass finite and within [dry, dry + full load] of the configured tank
//    (a tank cannot give more than it holds, nor take liquid back), remaining
//    liquid within [0, initial fill];
//  - flows and jet forces finite and >= 0 (a valve does not suck liquid in);
//  - cumulative open time finite, >= 0, non-decreasing (to an ulp) and at most the time
//    elapsed since the configure time (the valve cannot be open longer than
//    the clock ran); with zero latency and the valve commanded open, it grows
//    by exactly the elapsed time; the estimator's time is its last input;
//  - valve state consistent: commanded_open() is the last accepted command,
//    and with zero latency flowing() == commanded_open();
//  - a rejected call changes nothing (mass, open time, time, valve state, and
//    the filter's state and covariance bit for bit);
//  - the thrust-corrected filter: state and covariance finite, covariance
//    symmetric with a non-negative diagonal, flow scale >= 0;
//  - the blowdown model: gas volume within [initial gas, container] and
//    pressure finite and positive after any advance;
//  - fits: kOk only with finite, positive, valid parameters;
//  - the thrust-corrected filter on integer microseconds (MicrosecondTime),
//    with stamps near and beyond the accepted 2^61 us and the int64 limits:
//    time() exactly the last accepted stamp and never backwards, the same
//    bounds and the same "rejected changes nothing".
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <cstring>
#include <type_traits>

#include "fuzz/fuzz_input.hpp"
#include "pvcoat/payload/blowdown_fit.hpp"
#include "pvcoat/payload/blowdown_mass_estimator.hpp"
#include "pvcoat/payload/blowdown_model.hpp"
#include "pvcoat/payload/constant_flow_mass_estimator.hpp"
#include "pvcoat/payload/mass_policy.hpp"
#include "pvcoat/payload/thrust_corrected_mass_estimator.hpp"
#include "pvcoat/payload/valve_clock.hpp"
#include "pvcoat/payload/valve_timer.hpp"

namespace {

using pvcoat::Status;
using pvcoat::fuzz::Input;
using pvcoat::fuzz::num;
using pvcoat::fuzz::same_bits;
using namespace pvcoat::payload;

template <typename S>
double eps() {
  return std::is_same<S, float>::value ? 1.2e-7 : 2.3e-16;
}

template <typename S>
TankSpec<S> fuzz_tank(Input& in) {
  TankSpec<S> t;
  if (in.integer(0, 3) == 0) return t;
  t.container_volume_m3 = num<S>(in, 50e-6, 2e-3);
  t.initial_liquid_m3 = t.container_volume_m3 * num<S>(in, 0.0, 0.95);
  t.initial_gauge_pressure_pa = num<S>(in, 0.0, 600e3);
  t.ambient_pressure_pa = num<S>(in, 50e3, 110e3);
  t.fluid_density_kg_m3 = num<S>(in, 500.0, 1500.0);
  t.dry_mass_kg = num<S>(in, 0.2, 10.0);
  return t;
}
template <typename S>
ValveLatency<S> fuzz_latency(Input& in) {
  ValveLatency<S> l;
  if (in.flag()) return l;  // zero latency: the exact checks apply
  l.open_delay_s = num<S>(in, 0.0, 0.05);
  l.close_delay_s = num<S>(in, 0.0, 0.05);
  return l;
}
template <typename S>
BlowdownParams<S> fuzz_blowdown(Input& in) {
  BlowdownParams<S> b;
  if (in.flag()) return b;
  b.cd_area_m2 = num<S>(in, 1e-8, 1e-6);
  b.polytropic_exponent = in.flag() ? S(1) : num<S>(in, 1.0, 1.67);
  b.max_step_s = num<S>(in, 1e-3, 0.1);
  return b;
}

/// Time of the next call: mostly forward by up to `step`, sometimes anything.
inline double next_time(Input& in, double t, double step) {
  const int k = in.integer(0, 15);
  if (k == 0) return in.number(-1e3, 1e3);  // any, often backwards
  if (k == 1) return t;                     // the same instant
  return t + in.in_range(0.0, step);
}

/// What every estimator shows, to check "unchanged" and the bounds.
template <typename S>
struct View {
  S mass, liquid, open;
  double time;
  bool commanded;
};

template <typename S, typename E>
View<S> view(const E& e) {
  return View<S>{e.mass_kg(), e.remaining_liquid_m3(), e.open_time_s(), e.time_s(), e.valve().commanded_open()};
}
template <typename S>
bool same_view(const View<S>& a, const View<S>& b) {
  return same_bits(a.mass, b.mass) && same_bits(a.liquid, b.liquid) && same_bits(a.open, b.open) &&
         same_bits(a.time, b.time) && a.commanded == b.commanded;
}

template <typename S>
struct Bounds {
  TankSpec<S> tank;
  double t0 = 0;
  bool zero_latency = true;

  void check(const View<S>& v) const {
    const double full = double(tank.initial_mass_kg());
    const double tol = 16 * eps<S>() * (full + double(tank.fluid_density_kg_m3 * tank.container_volume_m3));
    PVCOAT_FUZZ_CHECK(std::isfinite(v.mass));
    PVCOAT_FUZZ_CHECK(double(v.mass) >= double(tank.dry_mass_kg) - tol);
    PVCOAT_FUZZ_CHECK(double(v.mass) <= full + tol);
    PVCOAT_FUZZ_CHECK(std::isfinite(v.liquid) && v.liquid >= S(0));
    PVCOAT_FUZZ_CHECK(double(v.liquid) <= double(tank.initial_liquid_m3) +
                                              16 * eps<S>() * double(tank.container_volume_m3));
    PVCOAT_FUZZ_CHECK(std::isfinite(v.open) && v.open >= S(0));
    PVCOAT_FUZZ_CHECK(double(v.open) <= (v.time - t0) * (1 + 16 * eps<S>()) + 64 * eps<S>() * (1 + std::abs(v.time)));
  }
};

template <typename S>
bool exactly_zero(const ValveLatency<S>& l) {
  return !(l.open_delay_s > S(0)) && !(l.close_delay_s > S(0)) && !(l.open_delay_s < S(0)) &&
         !(l.close_delay_s < S(0));
}

/// Sequences on one estimator type (constant-flow or blowdown, same interface).
template <typename S, typename E, typename Configure>
void run_estimator(Input& in, Configure&& configure) {
  E e;
  Bounds<S> b;  // the default configuration
  b.tank = e.tank_spec_for_bounds();
  b.check(view<S>(e));
  // Last update time, and whether the valve was commanded open all the time since.
  double t_update = e.time_s();
  bool open_throughout = false, closed_throughout = true;
  int ops = 0;
  while (!in.empty() && ops++ < 200) {
    const E before = e;
    const View<S> v0 = view<S>(e);
    const int op = in.integer(0, 7);
    Status s = Status::kOk;
    if (op == 0) {
      Bounds<S> nb;
      nb.tank = fuzz_tank<S>(in);
      const ValveLatency<S> lat = fuzz_latency<S>(in);
      nb.zero_latency = exactly_zero(lat);
      nb.t0 = in.number(-100.0, 100.0);
      s = configure(in, e, nb.tank, lat, nb.t0);
      if (s == Status::kOk) {
        b = nb;
        PVCOAT_FUZZ_CHECK(same_bits(e.time_s(), nb.t0) && e.open_time_s() == S(0));
        PVCOAT_FUZZ_CHECK(!e.valve().commanded_open());
        t_update = nb.t0;
        open_throughout = false;
        closed_throughout = true;
      }
    } else if (op <= 3) {
      const bool open = in.flag();
      const double t = next_time(in, e.time_s(), 2.0);
      s = e.command_valve(t, open);
      if (s == Status::kOk) {
        PVCOAT_FUZZ_CHECK(e.valve().commanded_open() == open);
        PVCOAT_FUZZ_CHECK(same_bits(e.time_s(), t));
        if (!open) open_throughout = false;
        if (open) closed_throughout = false;
      }
    } else {
      const double t = next_time(in, e.time_s(), op == 7 ? 1e4 : 2.0);
      s = e.update(t);
      if (s == Status::kOk) {
        PVCOAT_FUZZ_CHECK(same_bits(e.time_s(), t));
        // Non-decreasing up to rounding: committing a pulse (Kahan sum) and
        // measuring the open one round differently, by an ulp of the total.
        PVCOAT_FUZZ_CHECK(double(e.open_time_s()) >= double(v0.open) * (1 - 4 * eps<S>()));
        if (b.zero_latency && open_throughout) {
          const double d = double(e.open_time_s()) - double(v0.open), dt = t - t_update;
          PVCOAT_FUZZ_CHECK(std::abs(d - dt) <= 64 * eps<S>() * (1 + std::abs(t - b.t0)));
        }
        if (b.zero_latency && closed_throughout) PVCOAT_FUZZ_CHECK(e.open_time_s() == v0.open);
        t_update = t;
        open_throughout = e.valve().commanded_open();
        closed_throughout = !open_throughout;
      }
    }
    const View<S> v = view<S>(e);
    if (s != Status::kOk) {
      PVCOAT_FUZZ_CHECK(same_view(v, v0));
      // The next ordinary call behaves as on the copy that never saw the rejected one.
      E twin = before;
      const double t = e.time_s() + 0.01;
      const Status probe = e.update(t);
      PVCOAT_FUZZ_CHECK(probe == twin.update(t));
      PVCOAT_FUZZ_CHECK(same_view(view<S>(e), view<S>(twin)));
      if (probe == Status::kOk) {
        t_update = t;
        open_throughout = e.valve().commanded_open();
        closed_throughout = !open_throughout;
      }
    }
    b.check(view<S>(e));
    if (b.zero_latency) PVCOAT_FUZZ_CHECK(e.valve().flowing(e.time_s()) == e.valve().commanded_open());
    e.check_flows();
  }
}

// Thin wrappers giving the two estimators the names the sequence above uses.
template <typename S>
struct ConstantFlow : ConstantFlowMassEstimator<S> {
  TankSpec<S> tank_spec_for_bounds() const { return this->tank(); }
  void check_flows() const {
    PVCOAT_FUZZ_CHECK(std::isfinite(this->flow_rate_m3_s()) && this->flow_rate_m3_s() >= S(0));
    PVCOAT_FUZZ_CHECK(this->empty() == !(this->remaining_liquid_m3() > S(0)));
  }
};
template <typename S>
struct Blowdown : BlowdownMassEstimator<S> {
  TankSpec<S> tank_spec_for_bounds() const { return this->model().tank(); }
  void check_flows() const {
    PVCOAT_FUZZ_CHECK(std::isfinite(this->flow_m3_s()) && this->flow_m3_s() >= S(0));
    PVCOAT_FUZZ_CHECK(std::isfinite(this->jet_force_n()) && this->jet_force_n() >= S(0));
    PVCOAT_FUZZ_CHECK(std::isfinite(this->gauge_pressure_pa()));
    const GasState<S>& g = this->gas_state();
    const TankSpec<S>& t = this->model().tank();
    PVCOAT_FUZZ_CHECK(std::isfinite(g.gas_m3) && std::isfinite(g.pressure_pa) && g.pressure_pa > S(0));
    PVCOAT_FUZZ_CHECK(g.gas_m3 <= t.container_volume_m3);
    PVCOAT_FUZZ_CHECK(double(g.gas_m3) >= double(t.initial_gas_m3()) * (1 - 8 * eps<S>()));
    if (this->flowing()) PVCOAT_FUZZ_CHECK(this->valve().flowing(this->time_s()));
  }
};

template <typename S>
void run_thrust_corrected(Input& in) {
  ThrustCorrectedMassEstimator<S> e;
  Bounds<S> b;
  b.tank = TankSpec<S>{};
  int ops = 0;
  while (!in.empty() && ops++ < 200) {
    const ThrustCorrectedMassEstimator<S> before = e;
    const View<S> v0 = View<S>{e.mass_kg(), e.remaining_liquid_m3(), S(0), e.time_s(), e.valve().commanded_open()};
    const int op = in.integer(0, 7);
    Status s = Status::kOk;
    if (op == 0) {
      Bounds<S> nb;
      nb.tank = fuzz_tank<S>(in);
      const BlowdownParams<S> bp = fuzz_blowdown<S>(in);
      const ValveLatency<S> lat = fuzz_latency<S>(in);
      ThrustCorrectionOptions<S> o;
      if (in.flag()) {
        o.sigma_mass_kg = num<S>(in, 0.0, 0.1);
        o.sigma_flow_scale = num<S>(in, 0.0, 1.0);
        o.sigma_accel_m_s2 = num<S>(in, 0.01, 2.0);
        o.thrust_lag_s = num<S>(in, 0.0, 0.1);
        o.gate_sigma = num<S>(in, 0.5, 10.0);
        o.min_tilt_cos = num<S>(in, 0.0, 1.0);
        o.max_gap_s = num<S>(in, 1e-3, 1.0);
      }
      nb.t0 = in.number(-100.0, 100.0);
      s = e.configure(nb.tank, bp, lat, o, nb.t0);
      if (s == Status::kOk) b = nb;
    } else if (op == 1) {
      const double t = next_time(in, e.time_s(), 1.0);
      s = e.command_valve(t, in.flag());
    } else if (op == 2) {
      s = e.predict(next_time(in, e.time_s(), 5.0));
    } else {
      ThrustMeasurement<S> z;
      const S m = e.mass_kg();
      z.thrust_cmd_n = m * pvcoat::kGravity<S> * num<S>(in, 0.8, 1.2);
      z.ge_ratio = num<S>(in, 0.9, 1.2);
      z.q_wb = pvcoat::Quaternion<S>(num<S>(in, 0.9, 1.0), num<S>(in, -0.2, 0.2), num<S>(in, -0.2, 0.2),
                                     num<S>(in, -1.0, 1.0));
      if (in.integer(0, 7) != 0) z.q_wb.normalize();
      z.accel_z_w_m_s2 = num<S>(in, -2.0, 2.0);
      const double t = next_time(in, e.time_s(), 0.02);
      s = e.update(t, z);
    }
    if (s != Status::kOk) {
      PVCOAT_FUZZ_CHECK(same_bits(e.mass_kg(), v0.mass) && same_bits(e.time_s(), v0.time));
      PVCOAT_FUZZ_CHECK(e.valve().commanded_open() == v0.commanded);
      PVCOAT_FUZZ_CHECK(same_bits(e.state(), before.state()) && same_bits(e.covariance(), before.covariance()));
      ThrustCorrectedMassEstimator<S> twin = before;
      const double t = e.time_s() + 0.01;
      PVCOAT_FUZZ_CHECK(e.predict(t) == twin.predict(t));
      PVCOAT_FUZZ_CHECK(same_bits(e.state(), twin.state()) && same_bits(e.covariance(), twin.covariance()));
    }
    const auto& P = e.covariance();
    PVCOAT_FUZZ_CHECK(e.state().allFinite() && P.allFinite());
    PVCOAT_FUZZ_CHECK((P - P.transpose()).cwiseAbs().maxCoeff() <= S(1e-6) * (S(1) + P.cwiseAbs().maxCoeff()));
    PVCOAT_FUZZ_CHECK((P.diagonal().array() >= S(0)).all());
    PVCOAT_FUZZ_CHECK(e.flow_scale() >= S(0));
    const double tol = 16 * eps<S>() * double(b.tank.initial_mass_kg());
    PVCOAT_FUZZ_CHECK(std::isfinite(e.mass_kg()) && double(e.mass_kg()) >= double(b.tank.dry_mass_kg) - tol &&
                      double(e.mass_kg()) <= double(b.tank.initial_mass_kg()) + tol);
    PVCOAT_FUZZ_CHECK(e.remaining_liquid_m3() >= S(0) && std::isfinite(e.remaining_liquid_m3()));
    PVCOAT_FUZZ_CHECK(std::isfinite(e.sigma_mass_kg()));
    if (s == Status::kOk && op >= 3) PVCOAT_FUZZ_CHECK(std::isfinite(e.last_nis()) && e.last_nis() >= S(0));
  }
}

/// Next stamp in integer microseconds: mostly forward by up to `step_us`,
/// sometimes the same, backwards, or near and beyond the accepted 2^61 us.
inline std::int64_t next_time_us(Input& in, std::int64_t t, std::int64_t step_us) {
  const int k = in.integer(0, 31);
  constexpr std::int64_t kMax = pvcoat::payload::MicrosecondTime::kMaxAbs;
  if (k == 0) return static_cast<std::int64_t>(in.in_range(-1e9, 1e9));  // any, often backwards
  if (k == 1) return t;
  if (k == 2) return in.flag() ? kMax - in.integer(0, 1000) : kMax + in.integer(1, 1000);
  if (k == 3) return in.flag() ? std::numeric_limits<std::int64_t>::max() : std::numeric_limits<std::int64_t>::min();
  if (t > kMax - step_us) return t;  // stay clear of the accepted range's end
  return t + static_cast<std::int64_t>(in.in_range(0.0, static_cast<double>(step_us)));
}

/// The thrust-corrected estimator on the integer clock (payload/time_base.hpp):
/// the same invariants as above, with time() exact and never backwards.
template <typename S>
void run_thrust_corrected_us(Input& in) {
  using E = ThrustCorrectedMassEstimator<S, pvcoat::payload::MicrosecondTime>;
  E e;
  TankSpec<S> tank{};
  int ops = 0;
  while (!in.empty() && ops++ < 200) {
    const E before = e;
    const int op = in.integer(0, 7);
    Status s = Status::kOk;
    if (op == 0) {
      const TankSpec<S> nt = fuzz_tank<S>(in);
      const BlowdownParams<S> bp = fuzz_blowdown<S>(in);
      const ValveLatency<S> lat = fuzz_latency<S>(in);
      const std::int64_t t0 = next_time_us(in, 0, 1000000000);
      s = e.configure(nt, bp, lat, ThrustCorrectionOptions<S>{}, t0);
      if (s == Status::kOk) {
        tank = nt;
        PVCOAT_FUZZ_CHECK(e.time() == t0 && !e.valve().commanded_open());
      }
    } else if (op == 1) {
      const std::int64_t t = next_time_us(in, e.time(), 1000000);
      s = e.command_valve(t, in.flag());
      if (s == Status::kOk) PVCOAT_FUZZ_CHECK(e.time() == t);
    } else if (op == 2) {
      const std::int64_t t = next_time_us(in, e.time(), 5000000);
      s = e.predict(t);
      if (s == Status::kOk) PVCOAT_FUZZ_CHECK(e.time() == t);
    } else {
      ThrustMeasurement<S> z;
      z.thrust_cmd_n = e.mass_kg() * pvcoat::kGravity<S> * num<S>(in, 0.8, 1.2);
      z.ge_ratio = num<S>(in, 0.9, 1.2);
      z.q_wb = pvcoat::Quaternion<S>(num<S>(in, 0.9, 1.0), num<S>(in, -0.2, 0.2), num<S>(in, -0.2, 0.2),
                                     num<S>(in, -1.0, 1.0));
      z.q_wb.normalize();
      z.accel_z_w_m_s2 = num<S>(in, -2.0, 2.0);
      const std::int64_t t = next_time_us(in, e.time(), 20000);
      s = e.update(t, z);
      if (s == Status::kOk) PVCOAT_FUZZ_CHECK(e.time() == t);
    }
    if (s != Status::kOk) {
      PVCOAT_FUZZ_CHECK(e.time() == before.time() && same_bits(e.mass_kg(), before.mass_kg()));
      PVCOAT_FUZZ_CHECK(e.valve().commanded_open() == before.valve().commanded_open());
      PVCOAT_FUZZ_CHECK(same_bits(e.state(), before.state()) && same_bits(e.covariance(), before.covariance()));
    }
    PVCOAT_FUZZ_CHECK(e.time() >= before.time() || (op == 0 && s == Status::kOk));
    const auto& P = e.covariance();
    PVCOAT_FUZZ_CHECK(e.state().allFinite() && P.allFinite());
    PVCOAT_FUZZ_CHECK((P - P.transpose()).cwiseAbs().maxCoeff() <= S(1e-6) * (S(1) + P.cwiseAbs().maxCoeff()));
    PVCOAT_FUZZ_CHECK((P.diagonal().array() >= S(0)).all());
    const double tol = 16 * eps<S>() * double(tank.initial_mass_kg());
    PVCOAT_FUZZ_CHECK(std::isfinite(e.mass_kg()) && double(e.mass_kg()) >= double(tank.dry_mass_kg) - tol &&
                      double(e.mass_kg()) <= double(tank.initial_mass_kg()) + tol);
    PVCOAT_FUZZ_CHECK(e.remaining_liquid_m3() >= S(0) && std::isfinite(e.remaining_liquid_m3()));
  }
}

template <typename S>
void run_model(Input& in) {
  BlowdownModel<S> m;
  const TankSpec<S> tank = fuzz_tank<S>(in);
  const BlowdownParams<S> bp = fuzz_blowdown<S>(in);
  if (m.configure(tank, bp) != Status::kOk) return;
  const S vc = tank.container_volume_m3, u0 = tank.initial_gas_m3();
  GasState<S> x = m.initial_state();
  for (int k = 0; k < 16 && !in.empty(); ++k) {
    // state_at_liquid() is an unchecked query (no Status): finite volumes only.
    if (in.integer(0, 3) == 0) x = m.state_at_liquid(S(in.in_range(0.0, double(tank.initial_liquid_m3))));
    const S open = num<S>(in, 0.0, in.flag() ? 0.01 : 100.0);
    const GasState<S> y = m.advance(x, open);
    PVCOAT_FUZZ_CHECK(std::isfinite(y.gas_m3) && std::isfinite(y.pressure_pa) && y.pressure_pa > S(0));
    PVCOAT_FUZZ_CHECK(y.gas_m3 <= vc && double(y.gas_m3) >= double(u0) * (1 - 8 * eps<S>()));
    PVCOAT_FUZZ_CHECK(y.gas_m3 >= x.gas_m3);  // liquid only leaves
    PVCOAT_FUZZ_CHECK(std::isfinite(m.flow_m3_s(y)) && m.flow_m3_s(y) >= S(0));
    // The pressure only falls, up to its rounding: near the stall a few ulp of
    // p (0.008 Pa in float at 1e5 Pa) are a flow of Cd A sqrt(2 ulp / rho).
    const double q_ulp = double(bp.cd_area_m2) * std::sqrt(2 * 8 * eps<S>() * double(x.pressure_pa) /
                                                            double(tank.fluid_density_kg_m3));
    PVCOAT_FUZZ_CHECK(double(m.flow_m3_s(y)) <= double(m.flow_m3_s(x)) * (1 + 1e-4) + q_ulp);
    PVCOAT_FUZZ_CHECK(std::isfinite(m.jet_force_n(y)) && m.jet_force_n(y) >= S(0));
    x = y;
  }
  const S a = num<S>(in, 0.0, double(tank.initial_liquid_m3)), c = num<S>(in, 0.0, double(tank.initial_liquid_m3));
  const S t = m.open_time_between_s(a, c);
  PVCOAT_FUZZ_CHECK(std::isfinite(t));
  PVCOAT_FUZZ_CHECK(t >= S(0) || t == S(-1));
}

template <typename S>
void run_fits(Input& in) {
  constexpr std::size_t kMax = 8;
  std::array<S, kMax> t{}, v{};
  const std::size_t n = static_cast<std::size_t>(in.integer(0, int(kMax)));
  const TankSpec<S> tank = fuzz_tank<S>(in);
  double ti = 0;
  for (std::size_t i = 0; i < n; ++i) {
    ti += in.in_range(0.0, 5.0);
    t[i] = in.integer(0, 15) == 0 ? num<S>(in, -10.0, 10.0) : S(ti);
    v[i] = tank.initial_liquid_m3 - S(3.84e-6) * t[i] * num<S>(in, 0.5, 1.5);
    if (in.integer(0, 15) == 0) v[i] = num<S>(in, -1.0, 1.0);
  }
  if (in.flag()) {
    const pvcoat::Result<S> f = fit_constant_flow(t.data(), v.data(), n, num<S>(in, 0.0, 40.0));
    if (f.ok()) PVCOAT_FUZZ_CHECK(std::isfinite(f.value) && f.value > S(0));
    return;
  }
  BlowdownFitOptions<S> opt;
  opt.fit_initial_pressure = in.flag();
  opt.max_iterations = in.integer(1, 8);
  opt.sigma_volume_m3 = num<S>(in, 1e-8, 1e-5);
  opt.max_relative_sd = num<S>(in, 0.01, 1.0);
  const auto r = fit_blowdown<S, kMax>(tank, t.data(), v.data(), n, opt);
  if (r.ok()) {
    PVCOAT_FUZZ_CHECK(r.value.tank.validate() == Status::kOk && r.value.params.validate() == Status::kOk);
    PVCOAT_FUZZ_CHECK(std::isfinite(r.value.rms_residual_m3) && r.value.rms_residual_m3 >= S(0));
    PVCOAT_FUZZ_CHECK(std::isfinite(r.value.sigma_cd_area_rel) && r.value.sigma_cd_area_rel >= S(0));
    PVCOAT_FUZZ_CHECK(std::isfinite(r.value.sigma_pressure_rel) && r.value.sigma_pressure_rel >= S(0));
  }
}

template <typename S>
void run_constant_mass(Input& in) {
  ConstantMass<S> m;
  for (int k = 0; k < 16 && !in.empty(); ++k) {
    const S x = num<S>(in, 0.0, 10.0);
    const S before = m.mass_kg();
    const bool pinned = m.pinned();
    const Status s = in.flag() ? m.set_mass_kg(x) : m.adopt_vehicle_mass(x);
    PVCOAT_FUZZ_CHECK((s == Status::kOk) == (std::isfinite(x) && x > S(0)));
    if (s != Status::kOk) PVCOAT_FUZZ_CHECK(same_bits(m.mass_kg(), before) && m.pinned() == pinned);
    PVCOAT_FUZZ_CHECK(std::isfinite(m.mass_kg()) && m.mass_kg() > S(0));
  }
}

template <typename S>
void run(Input& in) {
  const int what = in.integer(0, 6);
  if (what == 0) {
    run_estimator<S, ConstantFlow<S>>(in, [](Input& i, ConstantFlow<S>& e, const TankSpec<S>& tank,
                                             const ValveLatency<S>& lat, double t0) {
      return e.configure(tank, num<S>(i, 0.0, 2e-5), lat, t0);
    });
  } else if (what == 1) {
    run_estimator<S, Blowdown<S>>(in, [](Input& i, Blowdown<S>& e, const TankSpec<S>& tank,
                                         const ValveLatency<S>& lat, double t0) {
      return e.configure(tank, fuzz_blowdown<S>(i), lat, t0);
    });
  } else if (what == 2) {
    run_thrust_corrected<S>(in);
  } else if (what == 3) {
    run_model<S>(in);
  } else if (what == 4) {
    run_fits<S>(in);
  } else if (what == 6) {
    run_thrust_corrected_us<S>(in);
  } else {
    run_constant_mass<S>(in);
  }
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
