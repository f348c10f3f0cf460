// pvcoat/sim/ground_effect_calibration.hpp — the paper's rho calibration
// (Sec. IV-A) run against the simulated world, as a user would run it on the
// real vehicle: hover level at several heights over a flat area of a panel,
// log the commanded thrust, fit rho with aero::fit_rho.
//
// The hover thrust comes from the plant's steady state, not from the
// compensator's model: for a level hover with all rotor forces equal to m g / 4
// (roll/pitch balance; yaw balances when the world's factors f_i are equal, as
// over the middle of a flat panel), the commanded thrust is
//   T_in = sum_i (m g / 4) / f_i,   f_i = T_out,i / T_in,i from the Effect,
// exact because the effect's factors depend on the pose only. (The test suite
// checks that sim::Plant holds this hover.) Thrust noise is added per sample,
// as the average of a few seconds of logged hover thrust would carry it.
//
// Which heights to calibrate at. The world's ground effect
// (multirotor_ground_effect.hpp) is not (r/4h)^2 in height: its effective
// rho, (1 - T_in/T_out) / (r/4h)^2, grows with height
// (tests/test_sim_ground_effect.cpp checks that it does), so a one-parameter
// fit is right only near its samples, as on a real vehicle. Paper eq. (6)
// clips each rotor's height at max(h_i, h_des_i), so the compensator never
// uses a height below the coating height h_des: calibrate from h_des upwards.
// paper_experiments does so by default (8 heights, 0.25-1.0 m) and prints the
// fitted rho with its standard error; `--rho-heights low` adds 15 and 20 cm,
// where the image model departs most from (r/4h)^2, and prints what that
// costs in E1 and E2 (examples/paper/README.md).
#pragma once

#include <array>
#include <cstddef>

#include "pvcoat/aero/rho_fit.hpp"
#include "pvcoat/core/finite.hpp"
#include "pvcoat/core/scalar.hpp"
#include "pvcoat/core/status.hpp"
#include "pvcoat/core/types.hpp"
#include "pvcoat/geometry/panel.hpp"
#include "pvcoat/model/external_wrench.hpp"
#include "pvcoat/model/quadrotor_params.hpp"
#include "pvcoat/model/quadrotor_state.hpp"

namespace pvcoat::sim {

/// Hover samples at heights_m[j] above `panel` (vertically below xy_w, level
/// attitude, zero yaw) in the world `effect`. `noise` is any callable returning
/// a standard normal draw; each sample's thrust gets thrust_noise_rel * m g *
/// noise(). kNotInitialized for an unfitted panel, kNonFinite / kInvalidParameter
/// for bad inputs or vehicle; `out` is written only on kOk.
template <typename Scalar, typename Effect, std::size_t N, typename Noise>
inline Status simulate_hover_samples(const Effect& effect,
                                     const model::QuadrotorParams<Scalar>& vehicle,
                                     const geometry::Panel<Scalar>& panel,
                                     const Vector2<Scalar>& xy_w,
                                     const std::array<Scalar, N>& heights_m,
                                     Scalar thrust_noise_rel, Noise&& noise,
                                     std::array<aero::HoverSample<Scalar>, N>& out) {
  static_assert(model::is_effect_v<Effect, Scalar>, "Effect must model the Effect concept");
  if (!panel.valid()) return Status::kNotInitialized;
  const Status vs = vehicle.validate();
  if (vs != Status::kOk) return vs;
  if (!all_finite(xy_w) || !is_finite(thrust_noise_rel)) return Status::kNonFinite;
  if (!(thrust_noise_rel >= Scalar(0))) return Status::kInvalidParameter;
  const Scalar weight = vehicle.mass_kg * kGravity<Scalar>;
  std::array<aero::HoverSample<Scalar>, N> s;
  for (std::size_t j = 0; j < N; ++j) {
    const Scalar h = heights_m[j];
    if (!is_finite(h)) return Status::kNonFinite;
    if (!(h > Scalar(0))) return Status::kInvalidParameter;
    model::QuadrotorState<Scalar> x;
    const Vector3<Scalar> ground = panel.plane().point_below_w(Vector3<Scalar>(xy_w.x(), xy_w.y(), Scalar(0)));
    x.p_w = ground + Vector3<Scalar>(Scalar(0), Scalar(0), h);
    x.rotor_speed_rad_s.setConstant(vehicle.hover_omega_rad_s(vehicle.mass_kg));
    const Vector4<Scalar> nominal = Vector4<Scalar>::Constant(weight / Scalar(4));
    model::ExternalWrench<Scalar> w;
    effect.add_to(x, nominal, Scalar(0), w);
    if (!all_finite(w.rotor_thrust_factor) || !(w.rotor_thrust_factor.minCoeff() > Scalar(0))) {
      return Status::kNonFinite;
    }
    const Scalar t_in = (nominal.array() / w.rotor_thrust_factor.array()).sum();
    const Scalar noisy = t_in + thrust_noise_rel * weight * static_cast<Scalar>(noise());
    s[j] = aero::HoverSample<Scalar>{h, noisy, weight};
  }
  out = s;
  return Status::kOk;
}

/// simulate_hover_samples followed by aero::fit_rho (its statuses).
template <typename Scalar, typename Effect, std::size_t N, typename Noise>
inline Status calibrate_rho(const Effect& effect, const model::QuadrotorParams<Scalar>& vehicle,
                            const geometry::Panel<Scalar>& panel, const Vector2<Scalar>& xy_w,
                            const std::array<Scalar, N>& heights_m, Scalar thrust_noise_rel,
                            Noise&& noise, aero::RhoFit<Scalar>& fit) {
  std::array<aero::HoverSample<Scalar>, N> samples;
  const Status s = simulate_hover_samples(effect, vehicle, panel, xy_w, heights_m,
                                          thrust_noise_rel, noise, samples);
  if (s != Status::kOk) return s;
  return aero::fit_rho(samples, vehicle.rotor_radius_m, fit);
}

}  // namespace pvcoat::sim
