// benchmarks/cascade_setup.hpp — the cascade's operating point, shared by the
// timing benchmarks (bench_control.cpp) and the instruction budgets
// (budget.cpp): the paper's E2 panel, its eq. (6) compensation and a
// constant-flow mass estimate mid-spray.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>

#include "pvcoat/aero.hpp"
#include "pvcoat/control.hpp"
#include "pvcoat/geometry.hpp"
#include "pvcoat/payload.hpp"

namespace pvcoat::bench {

/// The real paper eq. (6) compensation over one 1.1 x 2.3 m panel tilted
/// 12.4 deg (rising along +y, 2.3 m along x), as in the paper's E2.
template <typename S>
geometry::Panel<S> bench_panel() {
  const S tilt = S(12.4) * kPi<S> / S(180);
  const S hx = S(1.15), hy = S(0.55) * std::cos(tilt), hz = S(0.55) * std::sin(tilt);
  geometry::Panel<S> p;
  (void)p.from_corners({Vector3<S>(-hx, -hy, -hz), Vector3<S>(hx, -hy, -hz),
                        Vector3<S>(hx, hy, hz), Vector3<S>(-hx, hy, hz)});
  return p;
}

template <typename S>
using BenchGroundEffect = aero::GroundEffectCompensation<geometry::Panel<S>>;

/// Over the tilted panel with the paper's rho, set explicitly (the policy has
/// no default rho; the cascade's configure() gives it the vehicle).
template <typename S>
BenchGroundEffect<S> bench_ground_effect() {
  BenchGroundEffect<S> ge(bench_panel<S>());
  (void)ge.configure(aero::GroundEffectCompensationParams<S>{});
  return ge;
}

/// Constant-flow mass estimate, paper eq. (7), 12 s into a spray.
template <typename S>
payload::ConstantFlowMassEstimator<S> bench_mass() {
  payload::ConstantFlowMassEstimator<S> m;
  (void)m.command_valve(S(0), true);
  (void)m.update(S(12));
  return m;
}

/// A cascade configured to run every stage on every call (position at 500 Hz
/// too, the worst case) at a state near p_w moving at 0.3 m/s, with a
/// setpoint 2 cm ahead; wiggle(k) varies the body rates so no two steps are
/// the same.
template <typename S>
struct OperatingPoint {
  model::QuadrotorState<S> x;
  control::PositionSetpoint<S> sp;
  std::array<S, 16> rates;

  template <typename Cascade>
  OperatingPoint(Cascade& c, const Vector3<S>& p_w) {
    control::CascadeConfig<S> cfg;
    cfg.position_rate_hz = S(500);
    (void)c.configure(model::QuadrotorParams<S>{}, cfg);
    x.p_w = p_w;
    x.v_w = Vector3<S>(S(0.3), S(0), S(0.01));
    x.q_wb = Quaternion<S>(Eigen::AngleAxis<S>(S(0.05), Vector3<S>(S(1), S(2), S(3)).normalized()));
    sp.p_w = p_w + Vector3<S>(S(0.02), S(0), S(-0.01));
    sp.v_w = Vector3<S>(S(0.3), S(0), S(0));
    sp.yaw_rad = S(0.1);
    for (std::size_t k = 0; k < rates.size(); ++k) rates[k] = S(0.01) * std::sin(S(k));
  }
  void wiggle(std::size_t k) {
    x.omega_b = Vector3<S>(rates[k & 15u], -rates[(k + 5) & 15u], rates[(k + 9) & 15u]);
  }
};

}  // namespace pvcoat::bench
