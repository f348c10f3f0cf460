// pvcoat/sim/wind.hpp — wind: a mean vector plus gusts, and the aerodynamic
// force it puts on the vehicle. An Effect for sim::Plant.
//
// Gusts: one first-order Gauss-Markov process per world axis with standard
// deviation sigma and correlation time tau. This is the Dryden shaping filter
// H(s) = sigma sqrt(2 L / (pi V)) / (1 + (L / V) s) (MIL-F-8785C) with the
// length-over-airspeed ratio L/V replaced by a correlation time: Dryden's
// scales assume forward flight above 10 ft, while the coating vehicle
// hovers at 25 cm. Discretised exactly: g_k+1 = a g_k + sigma sqrt(1 - a^2) n,
// a = exp(-dt / tau).
//
// Force on the vehicle, with v_rel = v_w - wind_w:
//   rotor drag, linear in the body-frame relative velocity (Martin & Salaun,
//   ICRA 2010; Faessler, Franchi, Scaramuzza, RA-L 2018, eq. (4)):
//       f_rotor = -R_wb D R_wb^T v_rel,   D = diag(d_xy, d_xy, d_z) (N s/m)
//   body drag, quadratic (Hoerner, "Fluid-Dynamic Drag", 1965):
//       f_body  = -1/2 rho_air Cd A |v_rel| v_rel
// Defaults: d_xy = 0.45 N s/m (0.29 1/s per kg, in the range Faessler et al.
// identified), d_z = 0.10 N s/m, Cd A = 0.045 m^2 (a 0.30 x 0.15 m frontal box,
// Cd ~ 1), rho_air = 1.225 kg/m^3.
#pragma once

#include <cmath>

#include "pvcoat/core/finite.hpp"
#include "pvcoat/core/status.hpp"
#include "pvcoat/core/types.hpp"
#include "pvcoat/model/external_wrench.hpp"
#include "pvcoat/sim/random.hpp"

namespace pvcoat::sim {

template <typename Scalar>
struct WindParams {
  Vector3<Scalar> mean_w = Vector3<Scalar>::Zero();  // mean wind (m/s), world frame
  Scalar sigma_gust_m_s = Scalar(0);                  // per-axis gust std (m/s)
  Scalar gust_tau_s = Scalar(2);                      // gust correlation time (s)
  Scalar rotor_drag_xy_n_s_m = Scalar(0.45);
  Scalar rotor_drag_z_n_s_m = Scalar(0.10);
  Scalar body_cd_area_m2 = Scalar(0.045);
  Scalar air_density_kg_m3 = Scalar(1.225);
};

template <typename Scalar>
class Wind {
 public:
  Wind() = default;
  explicit Wind(const WindParams<Scalar>& p) { (void)configure(p); }

  Status configure(const WindParams<Scalar>& p) {
    if (!all_finite(p.mean_w) || !std::isfinite(p.sigma_gust_m_s) || !std::isfinite(p.gust_tau_s) ||
        !std::isfinite(p.rotor_drag_xy_n_s_m) || !std::isfinite(p.rotor_drag_z_n_s_m) ||
        !std::isfinite(p.body_cd_area_m2) || !std::isfinite(p.air_density_kg_m3)) {
      return Status::kNonFinite;
    }
    if (p.sigma_gust_m_s < 0 || !(p.gust_tau_s > 0) || p.rotor_drag_xy_n_s_m < 0 ||
        p.rotor_drag_z_n_s_m < 0 || p.body_cd_area_m2 < 0 || p.air_density_kg_m3 < 0) {
      return Status::kInvalidParameter;
    }
    params_ = p;
    gust_w_.setZero();
    return Status::kOk;
  }

  /// Advances the gust state by dt (held constant within a physics step).
  Status advance(Scalar dt, Random& rng) {
    if (!std::isfinite(dt) || !(dt > 0)) return Status::kNonPositiveStep;
    const double a = std::exp(-static_cast<double>(dt / params_.gust_tau_s));
    const double s = static_cast<double>(params_.sigma_gust_m_s) * std::sqrt(1.0 - a * a);
    for (int i = 0; i < 3; ++i) {
      gust_w_(i) = static_cast<Scalar>(a * static_cast<double>(gust_w_(i)) + s * rng.normal());
    }
    return Status::kOk;
  }

  Vector3<Scalar> wind_w() const { return params_.mean_w + gust_w_; }

  /// Effect policy: the aerodynamic force at the current state.
  void add_to(const model::QuadrotorState<Scalar>& x, const Vector4<Scalar>&, Scalar,
              model::ExternalWrench<Scalar>& w) const {
    w.force_w += force_w(x.q_wb, x.v_w);
  }

  Vector3<Scalar> force_w(const Quaternion<Scalar>& q_wb, const Vector3<Scalar>& v_w) const {
    const Vector3<Scalar> v_rel_w = v_w - wind_w();
    const Vector3<Scalar> v_rel_b = q_wb.conjugate() * v_rel_w;
    const Vector3<Scalar> f_rotor_b(-params_.rotor_drag_xy_n_s_m * v_rel_b.x(),
                                    -params_.rotor_drag_xy_n_s_m * v_rel_b.y(),
                                    -params_.rotor_drag_z_n_s_m * v_rel_b.z());
    const Vector3<Scalar> f_body_w = -Scalar(0.5) * params_.air_density_kg_m3 *
                                     params_.body_cd_area_m2 * v_rel_w.norm() * v_rel_w;
    return q_wb * f_rotor_b + f_body_w;
  }

  const WindParams<Scalar>& params() const { return params_; }

 private:
  WindParams<Scalar> params_{};
  Vector3<Scalar> gust_w_ = Vector3<Scalar>::Zero();
};

}  // namespace pvcoat::sim
