// pvcoat/aero/ground_effect_compensation.hpp — per-rotor ground-effect
// compensation, paper eq. (6), as a plain function and as the cascade's
// ThrustCompensation policy over a geometry Surface.
//
//   F_comp_i / F_i = 1 - alpha_i rho (r / (4 max(h_i, h_des_i)))^2     paper eq. (6)
// alpha_i: overlap fraction of rotor i with the surface below (geometry/),
// h_i: vertical height of rotor i above it from the estimated pose, h_des_i:
// the same for the rotor's desired position (setpoint position with the
// current attitude). The clipping max(h_i, h_des_i) is the paper's: below its
// desired height a rotor keeps the compensation it would have there, so a
// height error near the surface cannot cut thrust further (paper Sec. IV-A).
//
// Guarantees (documented bound): the ratio is finite and in [ratio_floor, 1]
// whatever the inputs, with
//   ratio_floor = max(min_ratio, 1 - rho (r / (4 min_height_m))^2)
// because the clipped height is also kept >= min_height_m (default r: eq. (5)
// is a far-field image model and is not used below h/r = 1) and the result is
// clamped at min_ratio (default 0.5: never remove more than half a rotor's
// thrust). In the plain function NaN in alpha or a height gives 1 (no
// compensation), alpha is clamped to [0, 1] and infinite heights end at the
// bounds; the policy rejects a non-finite pose with a Status instead.
//
// Configuration (one path, no silent defaults): the policy is NOT CONFIGURED
// until both configure(params) — rho is the vehicle's own fit (aero/rho_fit.hpp),
// not the paper's 5.71 — and set_vehicle(vehicle) — rotor positions and radius —
// have succeeded (or configure(params, vehicle)); until then rotor_force_ratio
// returns kNotInitialized, so a Cascade flies uncompensated and says so in
// CascadeOutput::compensation_status. control::Cascade::configure(vehicle, ...)
// calls set_vehicle itself (aero/thrust_compensation.hpp), so inside a cascade
// only the params are the user's call. The two must agree on the rotor radius
// (relative 1e-6): whichever call comes second returns kInvalidParameter
// otherwise and changes nothing.
//
// Accepted ranges: the model's (ground_effect.hpp), min_height_m in
// [1e-3, 100] m (its square must not underflow: with h_min = 1e-200 and rho = 0
// the weight alpha / h^2 was inf and 0 * inf = NaN) and min_ratio in (0, 1]
// (kInvalidParameter); for the policy, positions within 1e7 m of the origin per
// axis (kOutOfRange: heights near the largest double are inf).
#pragma once

#include <array>
#include <cmath>
#include <cstddef>

#include "pvcoat/aero/ground_effect.hpp"
#include "pvcoat/aero/thrust_compensation.hpp"
#include "pvcoat/core/finite.hpp"
#include "pvcoat/core/scalar.hpp"
#include "pvcoat/core/status.hpp"
#include "pvcoat/core/types.hpp"
#include "pvcoat/geometry/panel_array.hpp"
#include "pvcoat/geometry/surface.hpp"
#include "pvcoat/model/quadrotor_params.hpp"
#include "pvcoat/model/rotor_layout.hpp"

namespace pvcoat::aero {

template <typename Scalar>
struct GroundEffectCompensationParams {
  GroundEffectParams<Scalar> model{};
  /// Lowest height used in eq. (6) (m); default r = 0.10 m (h/r = 1).
  Scalar min_height_m = Scalar(0.10);
  /// Lowest ratio ever returned, in (0, 1].
  Scalar min_ratio = Scalar(0.5);

  Status validate() const {
    const Status s = model.validate();
    if (s != Status::kOk) return s;
    if (!is_finite(min_height_m) || !is_finite(min_ratio)) return Status::kNonFinite;
    if (!(min_height_m > Scalar(0)) || !(min_ratio > Scalar(0)) || !(min_ratio <= Scalar(1)) ||
        !within(min_height_m, Scalar(1e-3), Scalar(100))) {
      return Status::kInvalidParameter;
    }
    return Status::kOk;
  }
  /// The documented lower bound of every ratio.
  Scalar ratio_floor() const {
    const Scalar at_floor =
        cheeseman_bennett_ratio(min_height_m, model.rotor_radius_m, model.rho);
    return at_floor > min_ratio ? at_floor : min_ratio;
  }
};

namespace detail {
/// rho r^2 / 16 of eq. (6): the ratio's loss per unit of alpha / h^2.
template <typename Scalar>
inline Scalar weight_gain(const GroundEffectCompensationParams<Scalar>& p) {
  const Scalar r = p.model.rotor_radius_m;
  return p.model.rho * r * r / Scalar(16);
}
/// 1 - gain * w with w = sum alpha_k / h_eff_k^2, clamped to [floor, 1]
/// (gain and floor kept by the policy: they change only with the params).
template <typename Scalar>
inline Scalar ratio_from_weight(Scalar w, Scalar gain, Scalar floor) {
  return clamp(Scalar(1) - gain * w, floor, Scalar(1));
}
template <typename Scalar>
inline Scalar ratio_from_weight(Scalar w, const GroundEffectCompensationParams<Scalar>& p) {
  return ratio_from_weight(w, weight_gain(p), p.ratio_floor());
}
/// The clipped height of eq. (6), kept >= min_height_m.
template <typename Scalar>
inline Scalar clipped_height(Scalar h_m, Scalar h_des_m, Scalar min_height_m) {
  const Scalar h = h_m > h_des_m ? h_m : h_des_m;
  return h > min_height_m ? h : min_height_m;
}
}  // namespace detail

/// Paper eq. (6) for one rotor, total: always finite, in [p.ratio_floor(), 1].
/// alpha is clamped to [0, 1]; NaN in alpha, h or h_des gives 1. `p` must be
/// valid (p.validate() == kOk); with invalid params the result is 1.
template <typename Scalar>
inline Scalar ground_effect_compensation_ratio(Scalar alpha, Scalar h_m, Scalar h_des_m,
                                               const GroundEffectCompensationParams<Scalar>& p) {
  if (p.validate() != Status::kOk) return Scalar(1);
  if (std::isnan(alpha) || std::isnan(h_m) || std::isnan(h_des_m)) return Scalar(1);
  const Scalar a = clamp(alpha, Scalar(0), Scalar(1));
  if (!(a > Scalar(0))) return Scalar(1);
  const Scalar h = detail::clipped_height(h_m, h_des_m, p.min_height_m);  // +inf -> ratio 1
  return detail::ratio_from_weight(a / (h * h), p);
}

/// ThrustCompensation policy (aero/thrust_compensation.hpp) over a Surface
/// (geometry/surface.hpp: Panel, PanelArray, NoSurface).
///
/// Per rotor i and panel k: h_ik from the estimated rotor position p_w + R_wb r_i,
/// h_des_ik from p_des_w + R_wb r_i (current attitude), alpha_ik from the
/// estimated position; panels the rotor is not above are skipped. Several panels
/// combine as in geometry/panel_array.hpp, after the per-panel clipping:
///   ratio_i = 1 - rho r^2/16 * sum_k alpha_ik / max(h_ik, h_des_ik, h_min)^2,
/// (the sum of alpha_ik capped at 1 by scaling), clamped to [ratio_floor, 1].
template <typename Surface>
class GroundEffectCompensation {
  static_assert(geometry::is_surface_v<Surface>,
                "Surface must provide Scalar, panel_count() and panel(k) (geometry/surface.hpp)");

 public:
  using Scalar = typename Surface::Scalar;
  using Params = GroundEffectCompensationParams<Scalar>;
  /// Accepted position range per axis (header comment), m.
  static constexpr Scalar kMaxPosition = Scalar(1e7);

  /// Not configured (header comment): configure() and set_vehicle() first.
  GroundEffectCompensation() = default;
  explicit GroundEffectCompensation(const Surface& surface) : surface_(surface) {}

  /// Adopts compensation parameters (validated; unchanged on failure).
  /// kInvalidParameter when a vehicle is set whose rotor radius differs.
  Status configure(const Params& p) {
    const Status s = p.validate();
    if (s != Status::kOk) return s;
    if (vehicle_set_ && !same_radius(p.model.rotor_radius_m, vehicle_radius_m_)) {
      return Status::kInvalidParameter;
    }
    params_ = p;
    gain_ = detail::weight_gain(p);
    floor_ = p.ratio_floor();
    params_set_ = true;
    return Status::kOk;
  }
  /// Takes the rotor positions and radius from the vehicle (validated;
  /// unchanged on failure). kInvalidParameter when configured params have
  /// another rotor radius.
  Status set_vehicle(const model::QuadrotorParams<Scalar>& vehicle) {
    model::RotorLayout<Scalar> rotors;
    const Status s = rotors.set_vehicle(vehicle);
    if (s != Status::kOk) return s;
    if (params_set_ && !same_radius(params_.model.rotor_radius_m, vehicle.rotor_radius_m)) {
      return Status::kInvalidParameter;
    }
    rotors_ = rotors;
    vehicle_radius_m_ = vehicle.rotor_radius_m;
    vehicle_set_ = true;
    return Status::kOk;
  }
  /// Both at once, for use outside a cascade (unchanged on failure).
  Status configure(const Params& p, const model::QuadrotorParams<Scalar>& vehicle) {
    GroundEffectCompensation c = *this;
    c.params_set_ = false;
    c.vehicle_set_ = false;
    Status s = c.set_vehicle(vehicle);
    if (s != Status::kOk) return s;
    if ((s = c.configure(p)) != Status::kOk) return s;
    *this = c;
    return Status::kOk;
  }
  /// True once both params and vehicle were set.
  bool configured() const { return params_set_ && vehicle_set_; }
  const Params& params() const { return params_; }
  const model::RotorLayout<Scalar>& rotors() const { return rotors_; }

  /// Runtime switch (the paper's on/off experiments): disabled -> all ratios 1.
  void set_enabled(bool on) { enabled_ = on; }
  bool enabled() const { return enabled_; }

  Surface& surface() { return surface_; }
  const Surface& surface() const { return surface_; }

  /// The policy call. kNotInitialized until configured(); kNonFinite for
  /// NaN/Inf inputs, kInvalidParameter for a quaternion whose norm is off 1 by
  /// more than 1e-3, kOutOfRange for a position beyond 1e7 m on any axis;
  /// `ratio` untouched then.
  Status rotor_force_ratio(const Vector3<Scalar>& p_w, const Quaternion<Scalar>& q_wb,
                           const Vector3<Scalar>& p_des_w, Vector4<Scalar>& ratio) const {
    return force_ratio<true>(p_w, q_wb, p_des_w, ratio);
  }

  /// rotor_force_ratio() for inputs the caller checked: p_w, p_des_w finite and
  /// within kMaxPosition per axis, q_wb finite with a norm within kUnitNormBand
  /// of 1 (control::Cascade::check guarantees all three). Only kNotInitialized
  /// is left to report.
  Status rotor_force_ratio_checked(const Vector3<Scalar>& p_w, const Quaternion<Scalar>& q_wb,
                                   const Vector3<Scalar>& p_des_w, Vector4<Scalar>& ratio) const {
    return force_ratio<false>(p_w, q_wb, p_des_w, ratio);
  }

 private:
  /// Both entries in one body (each instantiation compiles as one function).
  template <bool kCheckInputs>
  Status force_ratio(const Vector3<Scalar>& p_w, const Quaternion<Scalar>& q_wb,
                     const Vector3<Scalar>& p_des_w, Vector4<Scalar>& ratio) const {
    if (!configured()) return Status::kNotInitialized;
    if constexpr (kCheckInputs) {
      // One pass over the 10 inputs (as control::Cascade::check): v * 0 is 0
      // for finite v and NaN otherwise, so the sum is 0 exactly when all are.
      const Scalar z =
          (p_w * Scalar(0)).sum() + (q_wb.coeffs() * Scalar(0)).sum() + (p_des_w * Scalar(0)).sum();
      if (!exactly_equal(z, Scalar(0))) return Status::kNonFinite;
      if (!(p_w.cwiseAbs().cwiseMax(p_des_w.cwiseAbs()).maxCoeff() <= kMaxPosition)) {
        return Status::kOutOfRange;
      }
      if (!(std::abs(q_wb.norm() - Scalar(1)) <= ScalarTraits<Scalar>::kUnitNormBand)) {
        return Status::kInvalidParameter;
      }
    }
    if (!enabled_) {
      ratio.setOnes();
      return Status::kOk;
    }
    const Matrix3<Scalar> R_wb = q_wb.normalized().toRotationMatrix();
    const Scalar r = params_.model.rotor_radius_m;
    const int n = surface_.panel_count();
    Vector4<Scalar> out;
    for (int i = 0; i < 4; ++i) {
      const Vector3<Scalar> arm_w = R_wb * rotors_.position_b(static_cast<std::size_t>(i));
      const Vector3<Scalar> p_i = p_w + arm_w;
      const Vector3<Scalar> p_des_i = p_des_w + arm_w;
      Scalar sum_alpha = Scalar(0), weight = Scalar(0);
      for (int k = 0; k < n; ++k) {
        const geometry::Panel<Scalar>& pk = surface_.panel(k);
        const Scalar h = pk.height_above_m(p_i);
        if (!(h > Scalar(0))) continue;  // under the plane: no compensation
        const Scalar a = pk.overlap_fraction(p_i, r);
        if (!(a > Scalar(0))) continue;
        const Scalar he = detail::clipped_height(h, pk.height_above_m(p_des_i), params_.min_height_m);
        sum_alpha += a;
        weight += a / (he * he);
      }
      if (sum_alpha > Scalar(1)) weight /= sum_alpha;
      out(i) = detail::ratio_from_weight(weight, gain_, floor_);
    }
    ratio = out;
    return Status::kOk;
  }

  static bool same_radius(Scalar a_m, Scalar b_m) {
    return std::abs(a_m - b_m) <= Scalar(1e-6) * b_m;
  }

  Surface surface_{};
  Params params_{};
  Scalar gain_ = Scalar(0), floor_ = Scalar(1);  // of params_ (configure)
  model::RotorLayout<Scalar> rotors_{};
  Scalar vehicle_radius_m_ = Scalar(0);
  bool params_set_ = false;
  bool vehicle_set_ = false;
  bool enabled_ = true;
};

static_assert(is_thrust_compensation_v<GroundEffectCompensation<geometry::PanelArray<double, 4>>,
                                       double>,
              "GroundEffectCompensation must satisfy the ThrustCompensation concept");
static_assert(is_thrust_compensation_v<GroundEffectCompensation<geometry::PanelArray<float, 4>>,
                                       float>,
              "GroundEffectCompensation must satisfy the ThrustCompensation concept");
static_assert(is_thrust_compensation_v<GroundEffectCompensation<geometry::Panel<double>>, double>,
              "GroundEffectCompensation must satisfy the ThrustCompensation concept");
static_assert(has_vehicle_setter_v<GroundEffectCompensation<geometry::Panel<float>>, float>,
              "the cascade must give GroundEffectCompensation its vehicle");
static_assert(has_checked_force_ratio_v<GroundEffectCompensation<geometry::Panel<double>>, double>,
              "the cascade must skip GroundEffectCompensation's input checks");

}  // namespace pvcoat::aero
