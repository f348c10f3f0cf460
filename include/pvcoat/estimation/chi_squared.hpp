// pvcoat/estimation/chi_squared.hpp — 95 % quantile of the chi-squared
// distribution for the per-feature gate.
//
// dof 1..10 from the table (Abramowitz & Stegun, Table 26.8); above, the
// Wilson-Hilferty cube-root approximation (Wilson & Hilferty 1931;
// A&S eq. 26.4.17) chi2_p(k) ~ k (1 - 2/(9k) + z_p sqrt(2/(9k)))^3 with
// z_0.95 = 1.6448536, whose relative error is below 0.1 % for k > 10.
#pragma once

#include <cmath>

namespace pvcoat::estimation {

template <typename Scalar>
inline Scalar chi2_95(int dof) {
  constexpr double kTable[10] = {3.841459, 5.991465, 7.814728, 9.487729, 11.070498,
                                 12.591587, 14.067140, 15.507313, 16.918978, 18.307038};
  if (dof <= 0) return Scalar(0);
  if (dof <= 10) return Scalar(kTable[dof - 1]);
  const double k = double(dof);
  const double c = 2.0 / (9.0 * k);
  const double t = 1.0 - c + 1.6448536269514722 * std::sqrt(c);
  return Scalar(k * t * t * t);
}

}  // namespace pvcoat::estimation
