// pvcoat/estimation/msckf/compressed_update.hpp — one EKF update with the
// frame's stacked information, compressed to at most one row per state.
//
// The features' projected rows and the landmarks' rows arrive as normal
// equations Lambda = H^T H, g = H^T r over the update block (layout.hpp).
// Their pivoted Cholesky factor U (Lambda = U U^T; Higham, "Accuracy and
// Stability of Numerical Algorithms", 2nd ed., Sec. 10.3, stopped at the
// numerical rank) is the R factor of the QR compression of the stacked rows
// (Mourikis & Roumeliotis ICRA 2007 eq. 26-28; Golub & Van Loan Sec. 5.2.2:
// R^T R = H^T H), so the update has at most kUpdCols rows, H = U^T E^T
// (E selects the update block's columns) with unit noise and residual rc,
// U rc = g.
// The covariance update is either the square-root form P - W W^T with
// W = P H^T L^-T, S = L L^T (symmetric by construction, about half the cost;
// the default) or the Joseph form (I-KH) P (I-KH)^T + K R K^T (Bucy & Joseph
// 1968), chosen by MsckfOptions::joseph_form. Both are followed by the
// filter's symmetrisation and positive-diagonal check (Msckf::finish_update).
// The Joseph form needs no buffer of its own: with R = I it is
// P+ = M - (M H^T - K) K^T for M = (I - K H) P, and M is formed in P itself,
// M H^T - K in the P H^T buffer that M no longer needs.
// The large buffers are arrays seen through Maps (storage.hpp).
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <type_traits>
#include <utility>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include "pvcoat/estimation/msckf/storage.hpp"

namespace pvcoat::estimation {

template <typename Scalar, typename Layout>
struct CompressedUpdate {
  static constexpr int kDim = Layout::kDim;
  static constexpr int kUpdCol = Layout::kUpdCol;
  static constexpr int kUpdCols = Layout::kUpdCols;
  static constexpr std::size_t ui(int i) { return static_cast<std::size_t>(i); }

  /// Starts a frame: no information.
  void clear() {
    Lambda_.view().setZero();
    g_.setZero();
  }

  /// Lambda = U U^T by Cholesky with diagonal pivoting, stopping at the
  /// numerical rank; returns the rank r, U in U_ (kUpdCols x r) and the
  /// compressed residual rc_ with U rc = g.
  int compress() {
    auto W = W_.view();
    W = Lambda_.view();
    for (int i = 0; i < kUpdCols; ++i) perm_[ui(i)] = i;
    const Scalar max_diag = W.diagonal().maxCoeff();
    if (!(max_diag > Scalar(0))) return 0;
    const Scalar tol = max_diag * (std::is_same<Scalar, float>::value ? Scalar(1e-6) : Scalar(1e-12));
    int rank = 0;
    for (int k = 0; k < kUpdCols; ++k) {
      Eigen::Index j;
      const Scalar piv = W.diagonal().tail(kUpdCols - k).maxCoeff(&j);
      if (!(piv > tol)) break;
      const int jj = k + static_cast<int>(j);
      if (jj != k) {
        W.row(k).swap(W.row(jj));
        W.col(k).swap(W.col(jj));
        std::swap(perm_[ui(k)], perm_[ui(jj)]);
      }
      const Scalar d = std::sqrt(W(k, k));
      W(k, k) = d;
      const int rest = kUpdCols - k - 1;
      if (rest > 0) {
        W.col(k).tail(rest) /= d;
        W.bottomRightCorner(rest, rest).noalias() -=
            W.col(k).tail(rest) * W.col(k).tail(rest).transpose();
      }
      ++rank;
    }
    if (rank == 0) return 0;
    U_.resize(kUpdCols, rank);
    auto U = U_.view();
    for (int i = 0; i < kUpdCols; ++i) {
      for (int k = 0; k < rank; ++k) {
        U(perm_[ui(i)], k) = (k <= i) ? W(i, k) : Scalar(0);
      }
    }
    rc_.resize(rank, 1);
    for (int i = 0; i < rank; ++i) rc_(i) = g_(perm_[ui(i)]);
    W.topLeftCorner(rank, rank).template triangularView<Eigen::Lower>().solveInPlace(rc_);
    return rank;
  }

  /// The update with the rank rows compress() left: dx_ and P_. false (P_
  /// unchanged) if the innovation covariance is not positive definite.
  template <typename Cov, typename DxT>
  bool apply(int rank, Cov& P_, DxT& dx_, bool joseph_form) {
    // H = U^T E^T (E selects the update block's columns), R = I.
    const auto U = U_.view();
    PHt_.resize(kDim, rank);
    auto PHt = PHt_.view();
    PHt.noalias() = P_.template middleCols<kUpdCols>(kUpdCol) * U;                 // P H^T
    Sup_.resize(rank, rank);
    auto Sup = Sup_.view();
    Sup.noalias() = U.transpose() * PHt.template middleRows<kUpdCols>(kUpdCol);  // H P H^T
    Sup.diagonal().array() += Scalar(1);
    // In place: the factor overwrites Sup (an LLT member would be another
    // kUpdCols^2 buffer).
    Eigen::LLT<Eigen::Ref<typename SupStorage::Matrix>> llt(Sup);
    if (llt.info() != Eigen::Success) return false;
    Kt_.resize(rank, kDim);
    auto Kt = Kt_.view();
    Kt = PHt.transpose();
    if (!joseph_form) {
      // W = P H^T L^-T; dx = W L^-1 r; P+ = P - W W^T
      llt.matrixL().solveInPlace(Kt);          // L^-1 H P = W^T
      llt.matrixL().solveInPlace(rc_);         // L^-1 r
      dx_.noalias() = Kt.transpose() * rc_;
      P_.template selfadjointView<Eigen::Lower>().rankUpdate(Kt.transpose(), Scalar(-1));
      P_.template triangularView<Eigen::StrictlyUpper>() = P_.transpose();
      return true;
    }
    llt.solveInPlace(Kt);  // K^T = S^-1 H P
    dx_.noalias() = Kt.transpose() * rc_;
    // Joseph form: M = (I - K H) P = P - K (P H^T)^T; P+ = M - (M H^T - K) K^T.
    P_.noalias() -= Kt.transpose() * PHt.transpose();
    PHt.noalias() = P_.template middleCols<kUpdCols>(kUpdCol) * U;
    PHt -= Kt.transpose();
    P_.noalias() -= PHt * Kt;
    return true;
  }

  /// The frame's information over the update block (feature_update.hpp,
  /// landmark_update.hpp add to it).
  auto Lambda() { return Lambda_.view(); }

  using SupStorage = MatrixStorage<Scalar, Eigen::Dynamic, Eigen::Dynamic, kUpdCols, kUpdCols>;
  MatrixStorage<Scalar, kUpdCols, kUpdCols> Lambda_, W_;
  Eigen::Matrix<Scalar, kUpdCols, 1> g_;
  std::array<int, static_cast<std::size_t>(kUpdCols)> perm_{};
  MatrixStorage<Scalar, Eigen::Dynamic, Eigen::Dynamic, kUpdCols, kUpdCols> U_;
  Eigen::Matrix<Scalar, Eigen::Dynamic, 1, 0, kUpdCols, 1> rc_;
  MatrixStorage<Scalar, Eigen::Dynamic, Eigen::Dynamic, kDim, kUpdCols> PHt_;
  MatrixStorage<Scalar, Eigen::Dynamic, Eigen::Dynamic, kUpdCols, kDim> Kt_;
  SupStorage Sup_;
};

}  // namespace pvcoat::estimation
