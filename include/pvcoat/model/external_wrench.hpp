// pvcoat/model/external_wrench.hpp — how outside effects (ground effect, wind,
// the spray jet) act on the plant, and the policy concept that produces them.
//
// An effect sees the instantaneous state and each rotor's nominal thrust
// k_f w_i^2 and adds to an ExternalWrench. It is evaluated at every RK4 stage,
// so a height-dependent effect such as ground effect is integrated as part of
// the dynamics rather than held over the step.
//
// Effect policy concept — a type E provides
//   template <class S> void add_to(const model::QuadrotorState<S>& x,
//                                  const Vector4<S>& rotor_thrust_n,
//                                  S t_s, model::ExternalWrench<S>& w) const;
// It must be pure (no state change) and multiply/add into `w`, never overwrite.
#pragma once

#include <tuple>
#include <type_traits>
#include <utility>

#include "pvcoat/core/types.hpp"
#include "pvcoat/model/quadrotor_state.hpp"

namespace pvcoat::model {

template <typename Scalar>
struct ExternalWrench {
  /// Multiplies rotor i's thrust k_f w_i^2 (ground effect: T_out / T_in).
  Vector4<Scalar> rotor_thrust_factor = Vector4<Scalar>::Ones();
  /// Added along body z at rotor i (N); acts through the rotor's moment arm.
  Vector4<Scalar> rotor_force_n = Vector4<Scalar>::Zero();
  /// Force on the centre of mass in the world frame (N): wind drag, jet reaction.
  Vector3<Scalar> force_w = Vector3<Scalar>::Zero();
  /// Torque about the centre of mass in the body frame (N m).
  Vector3<Scalar> torque_b = Vector3<Scalar>::Zero();
};

namespace detail {
template <typename E, typename S, typename = void>
struct is_effect : std::false_type {};
template <typename E, typename S>
struct is_effect<E, S,
                 std::void_t<decltype(std::declval<const E&>().add_to(
                     std::declval<const QuadrotorState<S>&>(), std::declval<const Vector4<S>&>(),
                     std::declval<S>(), std::declval<ExternalWrench<S>&>()))>> : std::true_type {};
}  // namespace detail

/// Compile-time check of the Effect concept above.
template <typename E, typename S>
constexpr bool is_effect_v = detail::is_effect<E, S>::value;

/// The "none" effect.
struct NoEffect {
  template <typename S>
  void add_to(const QuadrotorState<S>&, const Vector4<S>&, S, ExternalWrench<S>&) const {}
};

/// A constant wrench, e.g. a test disturbance.
template <typename Scalar>
struct ConstantWrench {
  ExternalWrench<Scalar> wrench;
  void add_to(const QuadrotorState<Scalar>&, const Vector4<Scalar>&, Scalar,
              ExternalWrench<Scalar>& w) const {
    w.rotor_thrust_factor.array() *= wrench.rotor_thrust_factor.array();
    w.rotor_force_n += wrench.rotor_force_n;
    w.force_w += wrench.force_w;
    w.torque_b += wrench.torque_b;
  }
};

/// Several effects applied in order (factors multiply, forces add).
template <typename... Effects>
struct EffectSet {
  std::tuple<Effects...> effects;

  EffectSet() = default;
  explicit EffectSet(Effects... e) : effects(std::move(e)...) {}

  template <typename S>
  void add_to(const QuadrotorState<S>& x, const Vector4<S>& thrust, S t,
              ExternalWrench<S>& w) const {
    std::apply([&](const auto&... e) { (e.add_to(x, thrust, t, w), ...); }, effects);
  }
  template <std::size_t I>
  auto& get() { return std::get<I>(effects); }
  template <std::size_t I>
  const auto& get() const { return std::get<I>(effects); }
};

}  // namespace pvcoat::model
