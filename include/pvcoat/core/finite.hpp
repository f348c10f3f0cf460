// pvcoat/core/finite.hpp — finite-value checks for scalars and Eigen objects.
#pragma once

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

}  // namespace pvcoat
