// pvcoat/aero/thrust_compensation.hpp — the thrust-compensation policy slot of
// the cascade, and its "none" policy.
//
// ThrustCompensation policy concept — a type C for scalar S provides
//   Status rotor_force_ratio(const Vector3<S>& p_w, const Quaternion<S>& q_wb,
//                            const Vector3<S>& p_des_w, Vector4<S>& ratio) const;
// writing ratio_i = F_comp_i / F_i in (0, 1] for each rotor (paper eq. (6)):
// the cascade multiplies the mixer's rotor forces by it before converting to
// speeds. p_w, q_wb: estimated pose (world z up, q_wb body -> world); p_des_w:
// position setpoint, from which the desired height under each rotor follows.
// On failure it returns a non-kOk Status and leaves `ratio` untouched.
//
// Optional member, detected by has_vehicle_setter_v:
//   Status set_vehicle(const model::QuadrotorParams<S>& vehicle);
// control::Cascade::configure(vehicle, ...) calls it (on a copy, committed
// only when the whole configuration is valid), so a policy that needs the
// airframe (rotor positions, rotor radius) always has the one the mixer uses.
//
// Optional member, detected by has_checked_force_ratio_v:
//   Status rotor_force_ratio_checked(<the same arguments>) const;
// the same result for inputs the caller has checked (p_w, p_des_w finite and
// within 1e5 m per axis, q_wb finite and unit to rounding), without checking
// them again. control::Cascade calls it when present (it checks the state and
// setpoint once per step and normalises q_wb), rotor_force_ratio otherwise.
//
// believed_thrust_gain(): the inverse view of the same model, for estimators
// that read mass from thrust (payload/thrust_corrected_mass_estimator.hpp).
#pragma once

#include <cmath>
#include <limits>
#include <type_traits>
#include <utility>

#include "pvcoat/core/status.hpp"
#include "pvcoat/core/types.hpp"
#include "pvcoat/model/quadrotor_params.hpp"

namespace pvcoat::aero {

namespace detail {
template <typename C, typename S, typename = void>
struct is_thrust_compensation : std::false_type {};
template <typename C, typename S>
struct is_thrust_compensation<
    C, S,
    std::enable_if_t<std::is_same<
        decltype(std::declval<const C&>().rotor_force_ratio(
            std::declval<const Vector3<S>&>(), std::declval<const Quaternion<S>&>(),
            std::declval<const Vector3<S>&>(), std::declval<Vector4<S>&>())),
        Status>::value>> : std::true_type {};
}  // namespace detail

template <typename C, typename S>
constexpr bool is_thrust_compensation_v = detail::is_thrust_compensation<C, S>::value;

namespace detail {
template <typename C, typename S, typename = void>
struct has_vehicle_setter : std::false_type {};
template <typename C, typename S>
struct has_vehicle_setter<
    C, S,
    std::enable_if_t<std::is_same<decltype(std::declval<C&>().set_vehicle(
                                      std::declval<const model::QuadrotorParams<S>&>())),
                                  Status>::value>> : std::true_type {};
}  // namespace detail

/// True when C has Status set_vehicle(const model::QuadrotorParams<S>&): the
/// cascade gives it the vehicle in configure().
template <typename C, typename S>
constexpr bool has_vehicle_setter_v = detail::has_vehicle_setter<C, S>::value;

namespace detail {
template <typename C, typename S, typename = void>
struct has_checked_force_ratio : std::false_type {};
template <typename C, typename S>
struct has_checked_force_ratio<
    C, S,
    std::enable_if_t<
        std::is_same<decltype(std::declval<const C&>().rotor_force_ratio_checked(
                         std::declval<const Vector3<S>&>(), std::declval<const Quaternion<S>&>(),
                         std::declval<const Vector3<S>&>(), std::declval<Vector4<S>&>())),
                     Status>::value>> : std::true_type {};
}  // namespace detail

/// True when C has rotor_force_ratio_checked (header comment): the cascade,
/// whose inputs are checked, calls it instead of rotor_force_ratio.
template <typename C, typename S>
constexpr bool has_checked_force_ratio_v = detail::has_checked_force_ratio<C, S>::value;

/// Compensation off: every rotor keeps its force.
template <typename Scalar>
struct NoCompensation {
  Status rotor_force_ratio(const Vector3<Scalar>&, const Quaternion<Scalar>&,
                           const Vector3<Scalar>&, Vector4<Scalar>& ratio) const {
    ratio.setOnes();
    return Status::kOk;
  }
};

static_assert(is_thrust_compensation_v<NoCompensation<float>, float>, "");
static_assert(is_thrust_compensation_v<NoCompensation<double>, double>, "");
static_assert(!has_vehicle_setter_v<NoCompensation<double>, double>,
              "NoCompensation needs no vehicle");
static_assert(!has_checked_force_ratio_v<NoCompensation<double>, double>,
              "NoCompensation checks nothing: one entry is enough");

/// What a compensation policy believes the rotors really give, T_out / T_in
/// (paper eq. (5): ratio_i is its inverse, eq. (6)), weighted by the rotor
/// forces `force_n`: gain = sum F_i / ratio_i / sum F_i, evaluated at the
/// current pose with the setpoint at the pose (no clipping at a desired
/// height: the estimator wants the effect where the vehicle is). kOk with
/// `gain` written, or kNonFinite for a non-finite force, kOutOfRange for a
/// negative one, the policy's Status, kDegenerate for a non-positive total
/// force, kNonFinite for a non-finite result; `gain` untouched then.
/// A rotor force is k_f w^2 >= 0; with mixed signs the weighted mean left
/// [1, 1 / min ratio] (forces (1e-6, 1, -1, 0) gave a gain of 4065).
template <typename Compensation, typename Scalar>
Status believed_thrust_gain(const Compensation& c, const Vector3<Scalar>& p_w, const Quaternion<Scalar>& q_wb,
                            const Vector4<Scalar>& force_n, Scalar& gain) {
  static_assert(is_thrust_compensation_v<Compensation, Scalar>,
                "Compensation must be a ThrustCompensation policy (aero/thrust_compensation.hpp)");
  if (!force_n.allFinite()) return Status::kNonFinite;
  if (!(force_n.minCoeff() >= Scalar(0))) return Status::kOutOfRange;
  Vector4<Scalar> ratio = Vector4<Scalar>::Ones();
  const Status s = c.rotor_force_ratio(p_w, q_wb, p_w, ratio);
  if (s != Status::kOk) return s;
  Vector4<Scalar> f = force_n;
  // Forces so small that F_i / ratio_i would be subnormal lose their digits
  // there (4.9e-324 / 0.66 rounds back to 4.9e-324: a gain of 2 for 1.5), so
  // they are first scaled by a power of two, exactly; the gain is a ratio of
  // sums and stays the same. Ordinary forces are untouched.
  const Scalar f_max = f.maxCoeff();
  if (f_max > Scalar(0) && f_max < std::numeric_limits<Scalar>::min() / std::numeric_limits<Scalar>::epsilon()) {
    int e = 0;
    (void)std::frexp(f_max, &e);
    for (int i = 0; i < 4; ++i) f(i) = std::ldexp(f(i), -e);  // f_max in [0.5, 1)
  }
  const Scalar den = f.sum();
  if (!(den > Scalar(0))) return Status::kDegenerate;
  Scalar num = Scalar(0);
  for (int i = 0; i < 4; ++i) num += f(i) / ratio(i);
  const Scalar g = num / den;
  if (!std::isfinite(g)) return Status::kNonFinite;
  gain = g;
  return Status::kOk;
}

}  // namespace pvcoat::aero
