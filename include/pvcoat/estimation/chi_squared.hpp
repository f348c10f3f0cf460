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

/// In Scalar arithmetic throughout: a float build (a Cortex-M4 without a
/// double FPU) pays no soft-double call; float's 6e-8 relative rounding is far
/// below the approximation's 1e-3.
template <typename Scalar>
inline Scalar chi2_95(int dof) {
  static constexpr Scalar kTable[10] = {Scalar(3.841459),  Scalar(5.991465),  Scalar(7.814728),  Scalar(9.487729),
                                        Scalar(11.070498), Scalar(12.591587), Scalar(14.067140), Scalar(15.507313),
                                        Scalar(16.918978), Scalar(18.307038)};
  if (dof <= 0) return Scalar(0);
  if (dof <= 10) return kTable[dof - 1];
  const Scalar k = Scalar(dof);
  const Scalar c = Scalar(2) / (Scalar(9) * k);
  const Scalar t = Scalar(1) - c + Scalar(1.6448536269514722) * std::sqrt(c);
  return k * t * t * t;
}

}  // namespace pvcoat::estimation
