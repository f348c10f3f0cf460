// tests/support/eigen_compare.hpp — matrix comparison that explains itself.
//
// Passes when |a - b| <= abs_tol + rel_tol * max(|a|, |b|) coefficient-wise;
// on failure reports the worst coefficient, both values and the bound.
#pragma once

#include <cmath>
#include <sstream>

#include <gtest/gtest.h>
#include <Eigen/Core>

namespace pvcoat::testing {

template <typename DA, typename DB>
::testing::AssertionResult near(const Eigen::MatrixBase<DA>& a, const Eigen::MatrixBase<DB>& b,
                                double abs_tol, double rel_tol = 0.0) {
  if (a.rows() != b.rows() || a.cols() != b.cols()) {
    return ::testing::AssertionFailure() << "size " << a.rows() << "x" << a.cols() << " vs "
                                         << b.rows() << "x" << b.cols();
  }
  double worst = -1.0;
  Eigen::Index wi = 0, wj = 0;
  for (Eigen::Index j = 0; j < a.cols(); ++j) {
    for (Eigen::Index i = 0; i < a.rows(); ++i) {
      const double x = static_cast<double>(a(i, j));
      const double y = static_cast<double>(b(i, j));
      const double bound = abs_tol + rel_tol * std::fmax(std::abs(x), std::abs(y));
      const double excess = std::isfinite(x) && std::isfinite(y) ? std::abs(x - y) - bound : 1e300;
      if (excess > worst) {
        worst = excess;
        wi = i;
        wj = j;
      }
    }
  }
  if (worst <= 0.0) return ::testing::AssertionSuccess();
  std::ostringstream os;
  os << "worst at (" << wi << "," << wj << "): " << static_cast<double>(a(wi, wj)) << " vs "
     << static_cast<double>(b(wi, wj)) << ", |diff| exceeds abs " << abs_tol << " + rel "
     << rel_tol << " by " << worst << "\na=\n" << a << "\nb=\n" << b;
  return ::testing::AssertionFailure() << os.str();
}

}  // namespace pvcoat::testing
