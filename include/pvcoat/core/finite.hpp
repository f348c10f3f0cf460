// pvcoat/core/finite.hpp — finite-value checks for scalars and Eigen objects.
#pragma once

// Every input check in pvcoat rejects NaN and infinity; -ffast-math (through
// -ffinite-math-only) lets the compiler assume neither exists and delete
// those checks, so bad input would pass as kOk. Refuse such builds instead.
#if defined(__FAST_MATH__) || (defined(__FINITE_MATH_ONLY__) && __FINITE_MATH_ONLY__)
#error "pvcoat needs IEEE NaN and infinity (its input checks rely on them): build it without -ffast-math / -ffinite-math-only"
#endif

#include <cmath>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace pvcoat {

template <typename Scalar>
inline bool is_finite(Scalar x) {
  return std::isfinite(x);
}

template <typename Derived>
inline bool all_finite(const Eigen::DenseBase<Derived>& m) {
  return m.allFinite();
}

template <typename Scalar, int Options>
inline bool all_finite(const Eigen::Quaternion<Scalar, Options>& q) {
  return q.coeffs().allFinite();
}

/// |x| <= bound; false for NaN (every comparison with NaN is false).
template <typename Scalar>
inline bool within(Scalar x, Scalar bound) {
  return std::abs(x) <= bound;
}

/// lo <= x <= hi; false for NaN.
template <typename Scalar>
inline bool within(Scalar x, Scalar lo, Scalar hi) {
  return x >= lo && x <= hi;
}

/// Every |m_ij| <= bound; false if any entry is NaN.
template <typename Derived>
inline bool all_within(const Eigen::DenseBase<Derived>& m, typename Derived::Scalar bound) {
  return (m.derived().array().abs() <= bound).all();
}

/// Every entry in [lo, hi]; false if any entry is NaN.
template <typename Derived>
inline bool all_within(const Eigen::DenseBase<Derived>& m, typename Derived::Scalar lo,
                       typename Derived::Scalar hi) {
  return (m.derived().array() >= lo).all() && (m.derived().array() <= hi).all();
}

}  // namespace pvcoat
