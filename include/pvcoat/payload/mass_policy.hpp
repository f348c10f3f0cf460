// pvcoat/payload/mass_policy.hpp — the mass policy slot of the cascade, and
// its "none" policy.
//
// MassPolicy concept — a type M for scalar S provides
//   S mass_kg() const;     // current best estimate of the total mass (kg)
// The estimator's own update calls (valve events, thrust measurements) are
// made by the flight stack; the cascade only reads mass_kg().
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

/// is_mass_policy_v for both scalars every component is instantiated with.
template <template <typename> class M>
constexpr bool is_mass_policy_template_v =
    is_mass_policy_v<M<float>, float> && is_mass_policy_v<M<double>, double>;

/// Mass compensation off: the mass stays what it was set to (take-off mass).
template <typename Scalar>
class ConstantMass {
 public:
  /// Default: the paper's take-off mass, 1.56 kg (Sec. II-A).
  ConstantMass() = default;
  explicit ConstantMass(Scalar mass_kg) { set_mass_kg(mass_kg); }

  Status set_mass_kg(Scalar mass_kg) {
    if (!std::isfinite(mass_kg)) return Status::kNonFinite;
    if (!(mass_kg > Scalar(0))) return Status::kInvalidParameter;
    mass_kg_ = mass_kg;
    return Status::kOk;
  }
  Scalar mass_kg() const { return mass_kg_; }

 private:
  Scalar mass_kg_ = Scalar(1.56);
};

static_assert(is_mass_policy_template_v<ConstantMass>, "ConstantMass must provide S mass_kg() const");

}  // namespace pvcoat::payload
