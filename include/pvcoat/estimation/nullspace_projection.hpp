// pvcoat/estimation/nullspace_projection.hpp — projects a feature's
// measurement rows onto the left null space of its point Jacobian with Givens
// rotations, in place (Mourikis & Roumeliotis ICRA 2007, eq. 24; Golub & Van
// Loan, "Matrix Computations", 4th ed., Sec. 5.1.8-5.1.9).
//
// Rotating rows so that H_f becomes upper triangular leaves its last m-3 rows
// zero; the same rotations applied to [H_x | r] give the projected system
// A^T H_x, A^T r with A^T A = I, A^T H_f = 0. The filter (msckf.hpp) forms
// the same projector's information directly (H_x^T (I - H_f H_f^+) H_x),
// which keeps H_x's block sparsity; this routine is the explicit reference.
#pragma once

#include <cmath>

#include <Eigen/Core>

namespace pvcoat::estimation {

/// On return rows [0, m-3) of H_x and r hold the projected system (shifted up),
/// and the function returns m-3 (or 0 when m <= 3).
template <typename DF, typename DX, typename DR>
inline int nullspace_project_in_place(Eigen::MatrixBase<DF>& H_f, Eigen::MatrixBase<DX>& H_x,
                                      Eigen::MatrixBase<DR>& r) {
  using Scalar = typename DF::Scalar;
  const int m = static_cast<int>(H_f.rows());
  const int nf = static_cast<int>(H_f.cols());
  if (m <= nf) return 0;
  for (int j = 0; j < nf; ++j) {
    for (int i = m - 1; i > j; --i) {
      // Zero H_f(i, j) against H_f(i-1, j).
      const Scalar a = H_f(i - 1, j);
      const Scalar b = H_f(i, j);
      if (b == Scalar(0)) continue;
      const Scalar h = std::hypot(a, b);
      const Scalar c = a / h;
      const Scalar s = b / h;
      auto rot = [&](auto& M) {
        for (Eigen::Index k = 0; k < M.cols(); ++k) {
          const Scalar u = M(i - 1, k);
          const Scalar w = M(i, k);
          M(i - 1, k) = c * u + s * w;
          M(i, k) = -s * u + c * w;
        }
      };
      rot(H_f);
      rot(H_x);
      rot(r);
    }
  }
  const int out = m - nf;
  for (int i = 0; i < out; ++i) {
    H_x.row(i) = H_x.row(i + nf);
    r.row(i) = r.row(i + nf);
  }
  return out;
}

}  // namespace pvcoat::estimation
