// pvcoat/sim/multirotor_ground_effect.hpp — the simulated world's ground
// effect: an Effect policy (model/external_wrench.hpp) for sim::Plant that
// multiplies each rotor's thrust by T_out / T_in over the panels of a Surface.
//
// It is deliberately NOT the compensator's model (aero/ground_effect_compensation.hpp,
// paper eq. (6) with rho = 5.71 and vertical heights). The world uses the same
// panel geometry (geometry::Panel planes and footprints, the exact disc/polygon
// overlap) but different physics, each difference argued:
//  1. Multirotor interaction (Sanchez-Cuevas, Heredia, Ollero, "Characterization
//     of the aerodynamic ground effect and its influence in multirotor control",
//     Int. J. Aerospace Eng. 2017, doi:10.1155/2017/1823056): a rotor near the
//     ground also feels the ground images of its neighbours and the fountain
//     flow on the body. For a level quadrotor at height z over an infinite
//     ground their model reads
//       T_out/T_in = 1 / (1 - (R/4z)^2 - R^2 z / (d^2+4z^2)^(3/2)
//                       - (R^2/2) z / (2d^2+4z^2)^(3/2) - 2 R^2 K_b z / (b^2+4z^2)^(3/2)),
//     d the distance between adjacent rotors, b a body distance, K_b an
//     empirical body coefficient. Its height dependence is not (r/4h)^2: a
//     one-parameter rho fit can match it only near the calibration heights, as
//     on the real vehicle. Defaults: b = 0.34 m (the motor-to-motor diagonal),
//     K_b = 0.5 (our assumption for a small 0.15 m body; K_b is fitted per
//     vehicle, which is why the user must calibrate).
//  2. Method of images in 3-D: every term above is the axial velocity a rotor's
//     mirror image across the panel plane induces at rotor i,
//       (R^2/4) (D . a_i) / |D|^3,   D = p_i - mirror(p_j),  a_i = rotor axis,
//     which reduces to the terms above for a level vehicle over flat ground and
//     gives the tilt dependence the paper's vertical-height model lacks: over a
//     tilted panel the image lies along the plane normal, at the normal
//     distance delta = h cos(tilt) (12.4 deg: 2.3 % closer, 4.8 % more effect),
//     and a tilted rotor axis sees cos(angle to the normal) of it.
//  3. Edge loss: a wake half over a panel spills off the open edge, so the
//     cushion builds less than the overlapping area suggests. Each image's
//     strength is alpha_j^gamma with gamma = 1.5 (an assumption; gamma = 1 is
//     the paper's linear-in-alpha model), alpha_j rotor j's overlap with the panel.
// The summed gain G_i is clamped to [0, max_gain] so a rotor touching the
// panel stays finite; a rotor on or under a panel's plane gets nothing from it.
// Because of 1.-3., rho cannot be read off this model or set to the paper's
// 5.71: identify it as the paper did, from simulated hovers
// (sim::calibrate_rho, ground_effect_calibration.hpp), so that the
// experiments test the compensator against a world it does not know.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>

#include "pvcoat/core/finite.hpp"
#include "pvcoat/core/scalar.hpp"
#include "pvcoat/core/status.hpp"
#include "pvcoat/core/types.hpp"
#include "pvcoat/geometry/panel_array.hpp"
#include "pvcoat/geometry/surface.hpp"
#include "pvcoat/model/external_wrench.hpp"
#include "pvcoat/model/quadrotor_params.hpp"
#include "pvcoat/model/quadrotor_state.hpp"
#include "pvcoat/model/rotor_layout.hpp"

namespace pvcoat::sim {

template <typename Scalar>
struct MultirotorGroundEffectParams {
  Scalar rotor_radius_m = Scalar(0.10);      // R (paper: 10 cm propellers)
  Scalar body_coefficient = Scalar(0.5);     // K_b
  Scalar body_distance_m = Scalar(0.34);     // b
  Scalar edge_loss_exponent = Scalar(1.5);   // gamma
  Scalar max_gain = Scalar(0.5);             // G cap: T_out / T_in <= 2
  Scalar min_distance_m = Scalar(0.02);      // distances held above this (rotor on the panel)

  Status validate() const {
    if (!is_finite(rotor_radius_m) || !is_finite(body_coefficient) ||
        !is_finite(body_distance_m) || !is_finite(edge_loss_exponent) || !is_finite(max_gain) ||
        !is_finite(min_distance_m)) {
      return Status::kNonFinite;
    }
    if (!(rotor_radius_m > Scalar(0)) || !(body_coefficient >= Scalar(0)) ||
        !(body_distance_m > Scalar(0)) || !(edge_loss_exponent > Scalar(0)) ||
        !(max_gain > Scalar(0)) || !(max_gain < Scalar(1)) || !(min_distance_m > Scalar(0))) {
      return Status::kInvalidParameter;
    }
    return Status::kOk;
  }
};

template <typename Surface>
class MultirotorGroundEffect {
  static_assert(geometry::is_surface_v<Surface>,
                "Surface must provide Scalar, panel_count() and panel(k) (geometry/surface.hpp)");

 public:
  using Scalar = typename Surface::Scalar;
  using Params = MultirotorGroundEffectParams<Scalar>;

  /// Rotors of the paper's vehicle (model::RotorLayout).
  MultirotorGroundEffect() = default;
  explicit MultirotorGroundEffect(const Surface& s) : surface_(s) {}

  Status configure(const Params& p) {
    const Status s = p.validate();
    if (s != Status::kOk) return s;
    params_ = p;
    return Status::kOk;
  }
  /// Rotor positions from the vehicle (validated; unchanged on failure).
  Status set_vehicle(const model::QuadrotorParams<Scalar>& v) { return rotors_.set_vehicle(v); }
  const Params& params() const { return params_; }
  Surface& surface() { return surface_; }
  const Surface& surface() const { return surface_; }

  /// T_out / T_in per rotor at pose (p_w, q_wb); q_wb must be a unit quaternion.
  Vector4<Scalar> thrust_factor(const Vector3<Scalar>& p_w, const Quaternion<Scalar>& q_wb) const {
    const Matrix3<Scalar> R_wb = q_wb.toRotationMatrix();
    const Vector3<Scalar> axis_w = R_wb.col(2);
    std::array<Vector3<Scalar>, 4> p;
    for (std::size_t j = 0; j < 4; ++j) p[j] = p_w + R_wb * rotors_.position_b(j);
    const Scalar R = params_.rotor_radius_m;
    const Scalar R2 = R * R;
    const Scalar b2 = square(params_.body_distance_m);
    Vector4<Scalar> gain = Vector4<Scalar>::Zero();
    for (int k = 0; k < surface_.panel_count(); ++k) {
      const geometry::Panel<Scalar>& pk = surface_.panel(k);
      const Vector3<Scalar>& n = pk.plane().normal_w;
      std::array<Scalar, 4> delta{}, strength{};
      bool any = false;
      for (std::size_t j = 0; j < 4; ++j) {
        delta[j] = pk.plane().signed_distance_m(p[j]);
        strength[j] = Scalar(0);
        if (!(delta[j] > Scalar(0))) continue;
        const Scalar a = pk.overlap_fraction(p[j], R);
        if (!(a > Scalar(0))) continue;
        strength[j] = std::pow(a, params_.edge_loss_exponent);
        any = true;
      }
      if (!any) continue;
      for (std::size_t i = 0; i < 4; ++i) {
        if (!(delta[i] > Scalar(0))) continue;
        const Scalar di = delta[i] > params_.min_distance_m ? delta[i] : params_.min_distance_m;
        Scalar g = Scalar(0);
        for (std::size_t j = 0; j < 4; ++j) {
          if (!(strength[j] > Scalar(0))) continue;
          const Scalar dj = delta[j] > params_.min_distance_m ? delta[j] : params_.min_distance_m;
          // Image of rotor j across the plane, seen from rotor i (held at the
          // minimum distance so contact stays finite).
          const Vector3<Scalar> D =
              (p[i] - delta[i] * n + di * n) - (p[j] - delta[j] * n - dj * n);
          const Scalar D2 = D.squaredNorm();
          const Scalar axial = D.dot(axis_w);
          if (axial > Scalar(0)) g += strength[j] * Scalar(0.25) * R2 * axial / (D2 * std::sqrt(D2));
        }
        // Body fountain term (Sanchez-Cuevas et al. 2017), weighted by rotor i's own strength.
        const Scalar s4 = b2 + Scalar(4) * di * di;
        g += strength[i] * Scalar(2) * R2 * params_.body_coefficient * di / (s4 * std::sqrt(s4));
        gain(static_cast<Eigen::Index>(i)) += g;
      }
    }
    Vector4<Scalar> f;
    for (int i = 0; i < 4; ++i) {
      f(i) = Scalar(1) / (Scalar(1) - clamp(gain(i), Scalar(0), params_.max_gain));
    }
    return f;
  }

  /// Effect concept (model/external_wrench.hpp).
  void add_to(const model::QuadrotorState<Scalar>& x, const Vector4<Scalar>&, Scalar,
              model::ExternalWrench<Scalar>& w) const {
    w.rotor_thrust_factor.array() *= thrust_factor(x.p_w, x.q_wb).array();
  }

 private:
  Surface surface_{};
  Params params_{};
  model::RotorLayout<Scalar> rotors_{};
};

static_assert(model::is_effect_v<MultirotorGroundEffect<geometry::PanelArray<double, 4>>, double>,
              "MultirotorGroundEffect must satisfy the Effect concept");
static_assert(model::is_effect_v<MultirotorGroundEffect<geometry::Panel<float>>, float>,
              "MultirotorGroundEffect must satisfy the Effect concept");

}  // namespace pvcoat::sim
