// pvcoat/sim/tank_plant.hpp — the simulated dispersion system: pressurised
// tank, solenoid valve, tubing and jet nozzle, with the jet's reaction force on
// the vehicle. This is the "world" the payload estimators are tested against;
// it is deliberately richer than their models and has its own parameters.
//
// Physics (why each term is here):
//  - Gas: polytropic p u^n = const (Cengel & Boles, "Thermodynamics", Sec.
//    4-2) with n = 1.15 by default: a 100 ml air pocket in a plastic bottle
//    exchanges heat with the liquid and wall on a time scale of tens of
//    seconds, comparable to the ~1 min discharge, so the expansion lies
//    between isothermal (1.0) and adiabatic (1.4). No reheating while closed.
//  - Driving pressure: gas overpressure plus the hydrostatic head of the
//    liquid column above the nozzle, rho g (h_0 + V_l / A_tank) (the tank sits
//    on top, the nozzle at the bottom of the vehicle; paper Fig. 1).
//  - Losses, in series (Idelchik, "Handbook of Hydraulic Resistance", Ch. 1):
//    the nozzle orifice dP_n = (rho / 2) (Q / Cd A)^2 and laminar
//    Hagen-Poiseuille friction in the tubing dP_f = R Q with
//    R = 128 mu L / (pi D^4) (water, 0.15 m of 2.5 mm tube: 1.6e8 Pa s/m^3,
//    Re ~ 2000). Solving dP = a Q^2 + R Q for Q:
//        Q = 2 dP / (R + sqrt(R^2 + 4 a dP)),  a = rho / (2 (Cd A)^2).
//  - Jet: vena-contracta velocity v = C_v sqrt(2 dP_n / rho) = C_v Q / (Cd A)
//    with the velocity coefficient C_v = 0.97 of a sharp orifice; reaction
//    force F = rho Q v (momentum flux) along -nozzle direction.
//  - Valve: a solenoid armature pulls in after the coil has been energised
//    for `open_delay_s` without interruption and drops out after it has been
//    off for `close_delay_s` (hysteresis: a pulse shorter than the pull-in
//    time passes nothing).
//  - Liquid runs out: once the tank is empty the remaining gas vents through
//    the open valve (its thrust, sqrt(rho_gas / rho_liquid) ~ 6 % of the
//    liquid's momentum flux for a fraction of a second, is neglected).
// The tank state (u, p) is integrated with RK4 at up to `max_step_s`.
//
// Frames: body z up; the nozzle points along nozzle_dir_b = (0, 0, -1)
// (down), so the jet pushes the vehicle up along +z_b. As an Effect policy
// (model/external_wrench.hpp) the force, held over the plant step, is added
// to force_w at the centre of mass (the nozzle sits under it: no torque).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>

#include "pvcoat/core/finite.hpp"
#include "pvcoat/core/scalar.hpp"
#include "pvcoat/core/status.hpp"
#include "pvcoat/core/types.hpp"
#include "pvcoat/model/external_wrench.hpp"
#include "pvcoat/model/quadrotor_state.hpp"
#include "pvcoat/sim/random.hpp"

namespace pvcoat::sim {

template <typename Scalar>
struct TankPlantParams {
  Scalar container_volume_m3 = Scalar(250e-6);
  Scalar initial_liquid_m3 = Scalar(150e-6);
  Scalar initial_gauge_pressure_pa = Scalar(240e3);
  Scalar ambient_pressure_pa = Scalar(101325);
  Scalar fluid_density_kg_m3 = Scalar(998);      // water at 20 C
  Scalar dry_mass_kg = Scalar(1.41);
  Scalar nozzle_cd_area_m2 = Scalar(1.75e-7);
  Scalar velocity_coefficient = Scalar(0.97);
  Scalar line_resistance_pa_s_m3 = Scalar(1.6e8);
  Scalar polytropic_exponent = Scalar(1.15);
  Scalar nozzle_head_m = Scalar(0.12);            // tank bottom above the nozzle
  Scalar tank_cross_section_m2 = Scalar(2.5e-3);  // 250 ml over 0.1 m of height
  Scalar open_delay_s = Scalar(0.015);
  Scalar close_delay_s = Scalar(0.025);
  Scalar max_step_s = Scalar(1e-3);
  Vector3<Scalar> nozzle_dir_b = Vector3<Scalar>(Scalar(0), Scalar(0), Scalar(-1));

  Status validate() const {
    const Scalar v[] = {container_volume_m3, initial_liquid_m3, initial_gauge_pressure_pa,
                        ambient_pressure_pa, fluid_density_kg_m3, dry_mass_kg, nozzle_cd_area_m2,
                        velocity_coefficient, line_resistance_pa_s_m3, polytropic_exponent,
                        nozzle_head_m, tank_cross_section_m2, open_delay_s, close_delay_s,
                        max_step_s};
    for (Scalar x : v) {
      if (!std::isfinite(x)) return Status::kNonFinite;
      if (x < Scalar(0)) return Status::kInvalidParameter;
    }
    if (!nozzle_dir_b.allFinite()) return Status::kNonFinite;
    if (!(container_volume_m3 > initial_liquid_m3) || !(ambient_pressure_pa > Scalar(0)) ||
        !(fluid_density_kg_m3 > Scalar(0)) || !(dry_mass_kg > Scalar(0)) ||
        !(nozzle_cd_area_m2 > Scalar(0)) || !(polytropic_exponent >= Scalar(1)) ||
        !(tank_cross_section_m2 > Scalar(0)) || !(max_step_s > Scalar(0)) ||
        std::abs(nozzle_dir_b.norm() - Scalar(1)) > ScalarTraits<Scalar>::kUnitNormBand) {
      return Status::kInvalidParameter;
    }
    return Status::kOk;
  }
};

template <typename Scalar>
class TankPlant {
 public:
  TankPlant() { configure(TankPlantParams<Scalar>{}); }
  explicit TankPlant(const TankPlantParams<Scalar>& p) {
    if (configure(p) != Status::kOk) configure(TankPlantParams<Scalar>{});
  }

  /// Adopts the parameters and refills (t = 0, valve closed). Unchanged on failure.
  Status configure(const TankPlantParams<Scalar>& p) {
    const Status s = p.validate();
    if (s != Status::kOk) return s;
    p_ = p;
    reset();
    return Status::kOk;
  }
  /// Full tank at the initial pressure, valve closed, t = t0_s.
  void reset(Scalar t0_s = Scalar(0)) {
    u_ = p_.container_volume_m3 - p_.initial_liquid_m3;
    pg_ = p_.initial_gauge_pressure_pa + p_.ambient_pressure_pa;
    t_s_ = t0_s;
    energised_ = false;
    flowing_ = false;
    t_coil_s_ = t0_s;
    refresh_outputs();
  }

  /// Energises (true) or releases the valve coil now.
  void command_valve(bool open) {
    if (open == energised_) return;
    energised_ = open;
    t_coil_s_ = t_s_;
  }

  /// Advances the tank and valve by dt_s.
  Status step(Scalar dt_s) {
    if (!std::isfinite(dt_s) || !(dt_s > Scalar(0))) return Status::kNonPositiveStep;
    const Scalar t_end = t_s_ + dt_s;
    while (t_s_ < t_end) {
      // Next armature transition, if the coil state asks for one.
      Scalar t_next = t_end;
      if (energised_ != flowing_) {
        const Scalar t_tr = t_coil_s_ + (energised_ ? p_.open_delay_s : p_.close_delay_s);
        if (t_tr <= t_s_) {
          flowing_ = energised_;
          continue;
        }
        if (t_tr < t_end) t_next = t_tr;
      }
      if (flowing_) integrate(t_next - t_s_);
      t_s_ = t_next;
    }
    t_s_ = t_end;
    refresh_outputs();
    return Status::kOk;
  }

  /// Liquid plus dry mass (kg): the plant's mass input.
  Scalar mass_kg() const { return p_.dry_mass_kg + p_.fluid_density_kg_m3 * liquid_m3(); }
  Scalar liquid_m3() const {
    const Scalar v = p_.container_volume_m3 - u_;
    return v > Scalar(0) ? v : Scalar(0);
  }
  bool empty() const { return !(u_ < p_.container_volume_m3); }
  bool flowing() const { return flowing_; }
  Scalar gauge_pressure_pa() const { return pg_ - p_.ambient_pressure_pa; }
  /// Liquid flow and jet force at the current state (0 with the valve shut).
  Scalar flow_m3_s() const { return flow_m3_s_; }
  Scalar jet_force_n() const { return jet_force_n_; }
  Scalar time_s() const { return t_s_; }
  const TankPlantParams<Scalar>& params() const { return p_; }

  /// Effect policy: the jet reaction on the vehicle (world frame, at the CoM).
  void add_to(const model::QuadrotorState<Scalar>& x, const Vector4<Scalar>&, Scalar,
              model::ExternalWrench<Scalar>& w) const {
    if (jet_force_n_ > Scalar(0)) w.force_w += x.q_wb * (-jet_force_n_ * p_.nozzle_dir_b);
  }

 private:
  /// Flow for gas pressure p (abs) and gas volume u (see header comment).
  Scalar flow_at(Scalar u, Scalar p) const {
    Scalar vl = p_.container_volume_m3 - u;
    if (!(vl > Scalar(0))) return Scalar(0);
    const Scalar rho = p_.fluid_density_kg_m3;
    const Scalar head = p_.nozzle_head_m + vl / p_.tank_cross_section_m2;
    const Scalar dp = p - p_.ambient_pressure_pa + rho * kGravity<Scalar> * head;
    if (!(dp > Scalar(0))) return Scalar(0);
    const Scalar a = rho / (Scalar(2) * square(p_.nozzle_cd_area_m2));
    const Scalar r = p_.line_resistance_pa_s_m3;
    return Scalar(2) * dp / (r + std::sqrt(r * r + Scalar(4) * a * dp));
  }

  // In chunks of at most kMaxSubsteps RK4 steps, so that the step count is an
  // int for any finite dt (a clock jump of hours is a valid step). The loop
  // ends when the tank runs dry (integrate_chunk vents the gas then), when
  // (u, p) is at rest (a chunk that changes nothing in this precision: no
  // flow, or a step below its rounding), or after kMaxChunks chunks (2^32
  // steps, 50 days at the default 1 ms: a tank is empty long before).
  static constexpr int kMaxSubsteps = 1 << 16;
  static constexpr int kMaxChunks = 1 << 16;
  void integrate(Scalar dt) {
    for (int k = 0; k < kMaxChunks && dt > Scalar(0); ++k) {
      if (empty()) {
        pg_ = p_.ambient_pressure_pa;  // the gas vents
        return;
      }
      const Scalar chunk = std::min(dt, p_.max_step_s * Scalar(kMaxSubsteps));
      const Scalar u_before = u_, p_before = pg_;
      integrate_chunk(chunk);
      if (exactly_equal(u_, u_before) && exactly_equal(pg_, p_before)) return;
      dt -= chunk;  // may stay put in float for a huge dt: kMaxChunks ends it
    }
  }
  void integrate_chunk(Scalar dt) {
    int n = static_cast<int>(std::ceil(dt / p_.max_step_s));
    if (n < 1) n = 1;
    const Scalar h = dt / Scalar(n);
    const Scalar np = p_.polytropic_exponent;
    for (int i = 0; i < n; ++i) {
      const auto f = [&](Scalar u, Scalar p, Scalar& du, Scalar& dp) {
        du = flow_at(u, p);
        dp = -np * p * du / u;
      };
      Scalar du1, dp1, du2, dp2, du3, dp3, du4, dp4;
      f(u_, pg_, du1, dp1);
      f(u_ + Scalar(0.5) * h * du1, pg_ + Scalar(0.5) * h * dp1, du2, dp2);
      f(u_ + Scalar(0.5) * h * du2, pg_ + Scalar(0.5) * h * dp2, du3, dp3);
      f(u_ + h * du3, pg_ + h * dp3, du4, dp4);
      u_ += h / Scalar(6) * (du1 + Scalar(2) * (du2 + du3) + du4);
      pg_ += h / Scalar(6) * (dp1 + Scalar(2) * (dp2 + dp3) + dp4);
      if (!(u_ < p_.container_volume_m3)) {
        u_ = p_.container_volume_m3;
        pg_ = p_.ambient_pressure_pa;
        return;
      }
    }
  }

  void refresh_outputs() {
    if (!flowing_ || empty()) {
      flow_m3_s_ = Scalar(0);
      jet_force_n_ = Scalar(0);
      return;
    }
    flow_m3_s_ = flow_at(u_, pg_);
    const Scalar v_jet = p_.velocity_coefficient * flow_m3_s_ / p_.nozzle_cd_area_m2;
    jet_force_n_ = p_.fluid_density_kg_m3 * flow_m3_s_ * v_jet;
  }

  TankPlantParams<Scalar> p_{};
  Scalar u_ = Scalar(0);   // gas volume (m^3)
  Scalar pg_ = Scalar(0);  // gas pressure, absolute (Pa)
  Scalar t_s_ = Scalar(0);
  bool energised_ = false;
  bool flowing_ = false;
  Scalar t_coil_s_ = Scalar(0);
  Scalar flow_m3_s_ = Scalar(0);
  Scalar jet_force_n_ = Scalar(0);
};

static_assert(model::is_effect_v<TankPlant<float>, float>, "TankPlant must be an Effect");
static_assert(model::is_effect_v<TankPlant<double>, double>, "TankPlant must be an Effect");

/// The bench test a user runs before flying: valve opened at t = 0, the liquid
/// left read every `sample_period_s` (a kitchen scale under the tank, noise
/// 1-sigma `sigma_volume_m3`) for `duration_s`. Writes up to `capacity` samples
/// into t_s / liquid_m3 (t ascending, the first at t = 0) and returns how many.
/// Noise comes from sim::Random so the samples are the same on every platform.
template <typename Scalar>
Result<std::size_t> simulate_bench_test(const TankPlantParams<Scalar>& params, Scalar duration_s,
                                        Scalar sample_period_s, Scalar sigma_volume_m3, Random& rng,
                                        Scalar* t_s, Scalar* liquid_m3, std::size_t capacity) {
  using R = Result<std::size_t>;
  if (t_s == nullptr || liquid_m3 == nullptr) return R::failure(Status::kInvalidParameter);
  if (!std::isfinite(duration_s) || !std::isfinite(sample_period_s) || !std::isfinite(sigma_volume_m3)) {
    return R::failure(Status::kNonFinite);
  }
  if (!(duration_s > Scalar(0)) || !(sample_period_s > Scalar(0)) || sigma_volume_m3 < Scalar(0)) {
    return R::failure(Status::kInvalidParameter);
  }
  TankPlant<Scalar> tank;
  const Status s = tank.configure(params);
  if (s != Status::kOk) return R::failure(s);
  tank.command_valve(true);
  std::size_t n = 0;
  for (; n < capacity; ++n) {
    const Scalar t = Scalar(n) * sample_period_s;
    if (t > duration_s) break;
    if (n > 0) tank.step(sample_period_s);
    t_s[n] = t;
    liquid_m3[n] = tank.liquid_m3() + static_cast<Scalar>(rng.normal(0.0, static_cast<double>(sigma_volume_m3)));
  }
  return R::success(n);
}

}  // namespace pvcoat::sim
