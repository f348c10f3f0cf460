// pvcoat/payload/mass_policy.hpp — the mass policy slot of the cascade, and
// its "none" policy.
//
// MassPolicy concept — a type M for scalar S provides
//   S mass_kg() const;     // current best estimate of the total mass (kg)
// The estimator's own update calls (valve events, thrust measurements) are
// made by the flight stack; the cascade only reads mass_kg().
// Optional member, detected by has_vehicle_mass_v:
//   Status adopt_vehicle_mass(S mass_kg);
// control::Cascade::configure(vehicle, ...) calls it with vehicle.mass_kg (on a
// copy, committed only when the whole configuration is valid), so that a
// policy whose mass should BE the vehicle's cannot silently fly on another one.
// ConstantMass has it; the estimators do not (their initial mass comes from the
// dry mass and the tank they are configured with).
// Policies: ConstantMass (below, "none"), ConstantFlowMassEstimator (paper
// eq. (7)), BlowdownMassEstimator, ThrustCorrectedMassEstimator; each header
// static_asserts is_mass_policy_template_v (float and double).
#pragma once

#include <cmath>
#include <type_traits>
#include <utility>

#include "pvcoat/core/status.hpp"

namespace pvcoat::payload {

namespace detail {
template <typename M, typename S, typename = void>
struct is_mass_policy : std::false_type {};
template <typename M, typename S>
struct is_mass_policy<
    M, S, std::enable_if_t<std::is_same<decltype(std::declval<const M&>().mass_kg()), S>::value>>
    : std::true_type {};
}  // namespace detail

template <typename M, typename S>
constexpr bool is_mass_policy_v = detail::is_mass_policy<M, S>::value;

namespace detail {
template <typename M, typename S, typename = void>
struct has_vehicle_mass : std::false_type {};
template <typename M, typename S>
struct has_vehicle_mass<
    M, S,
    std::enable_if_t<std::is_same<decltype(std::declval<M&>().adopt_vehicle_mass(std::declval<S>())),
                                  Status>::value>> : std::true_type {};
}  // namespace detail

/// True when M has Status adopt_vehicle_mass(S): the cascade hands it the vehicle's mass.
template <typename M, typename S>
constexpr bool has_vehicle_mass_v = detail::has_vehicle_mass<M, S>::value;

/// is_mass_policy_v for both scalars every component is instantiated with.
/// Variadic so that it takes the estimators, whose second parameter (the
/// time policy) has a default: C++17 compilers differ on matching such a
/// template to a one-parameter template template parameter (P0522).
template <template <typename...> class M>
constexpr bool is_mass_policy_template_v =
    is_mass_policy_v<M<float>, float> && is_mass_policy_v<M<double>, double>;

/// Mass compensation off: a mass that does not change in flight.
///
/// Two uses, told apart by how it was made:
///  - default-constructed, it FOLLOWS THE VEHICLE: Cascade::configure(vehicle)
///    gives it vehicle.mass_kg (adopt_vehicle_mass), so the none policy always
///    flies on the configured vehicle's mass. Before any configure() it holds
///    the paper's take-off mass, 1.56 kg (Sec. II-A), the default vehicle's.
///  - constructed with a mass or given one by set_mass_kg(), it is PINNED: that
///    mass stays whatever vehicle is configured (a known payload, or a perfect
///    mass estimate in experiments); adopt_vehicle_mass() then leaves it alone.
template <typename Scalar>
class ConstantMass {
 public:
  ConstantMass() = default;
  explicit ConstantMass(Scalar mass_kg) { set_mass_kg(mass_kg); }

  /// Pins the mass (finite, > 0; unchanged on failure).
  Status set_mass_kg(Scalar mass_kg) {
    if (!std::isfinite(mass_kg)) return Status::kNonFinite;
    if (!(mass_kg > Scalar(0))) return Status::kInvalidParameter;
    mass_kg_ = mass_kg;
    pinned_ = true;
    return Status::kOk;
  }
  /// Takes the vehicle's mass unless the mass is pinned (same checks as
  /// set_mass_kg; a pinned mass returns kOk and stays).
  Status adopt_vehicle_mass(Scalar mass_kg) {
    if (!std::isfinite(mass_kg)) return Status::kNonFinite;
    if (!(mass_kg > Scalar(0))) return Status::kInvalidParameter;
    if (!pinned_) mass_kg_ = mass_kg;
    return Status::kOk;
  }
  Scalar mass_kg() const { return mass_kg_; }
  /// True once set_mass_kg() (or the mass constructor) succeeded.
  bool pinned() const { return pinned_; }

 private:
  Scalar mass_kg_ = Scalar(1.56);
  bool pinned_ = false;
};

static_assert(is_mass_policy_template_v<ConstantMass>, "ConstantMass must provide S mass_kg() const");
static_assert(has_vehicle_mass_v<ConstantMass<float>, float> &&
                  has_vehicle_mass_v<ConstantMass<double>, double>,
              "ConstantMass must provide Status adopt_vehicle_mass(S)");

}  // namespace pvcoat::payload
