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
#pragma once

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

}  // namespace pvcoat::aero
