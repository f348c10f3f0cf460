// pvcoat/estimation/msckf/zero_velocity.hpp — a zero-velocity pseudo-
// measurement v_w = 0 (OpenVINS' UpdaterZeroVelocity is the model of the
// division).
//
// H = [0 0 I 0 ...] on the velocity error, R = sigma^2 I: K = P H^T S^-1 with
// S = P_vv + R, and the covariance in Joseph form (I - KH) P (I - KH)^T +
// K R K^T (Bucy & Joseph 1968; three rows, so the form's cost is small).
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include "pvcoat/core/types.hpp"
#include "pvcoat/estimation/imu_state.hpp"

namespace pvcoat::estimation {

template <typename Scalar, int kDim>
struct ZeroVelocityUpdate {
  /// dx_ and P_ for v_w = 0 with std sigma_m_s given the estimate v_w; false
  /// (nothing changed) if S is not positive definite.
  template <typename Cov, typename DxT>
  bool apply(Scalar sigma_m_s, const Vector3<Scalar>& v_w, Cov& P_, DxT& dx_) {
    using namespace layout;
    Matrix3<Scalar> S = P_.template block<3, 3>(kVel, kVel);
    S.diagonal().array() += sigma_m_s * sigma_m_s;
    Eigen::LLT<Matrix3<Scalar>> llt(S);
    if (llt.info() != Eigen::Success) return false;
    // K = P H^T S^-1 with H = [0 0 I 0 ...]
    KvT_ = P_.template middleCols<3>(kVel).transpose();
    llt.solveInPlace(KvT_);
    Kv_ = KvT_.transpose();
    dx_.noalias() = Kv_ * (-v_w);
    // Joseph: (I - KH) P (I - KH)^T + K R K^T, in P itself: M = P - K H P,
    // then M - (M H^T) K^T + K R K^T. H P (rows of P) and M H^T (columns of
    // M) are copied first, since P is overwritten under them.
    HP_ = P_.template middleRows<3>(kVel);
    P_.noalias() -= Kv_ * HP_;
    MHt_ = P_.template middleCols<3>(kVel);
    P_.noalias() -= MHt_ * Kv_.transpose();
    P_.noalias() += (sigma_m_s * sigma_m_s) * Kv_ * Kv_.transpose();
    return true;
  }

  Eigen::Matrix<Scalar, kDim, 3> Kv_, MHt_;
  Eigen::Matrix<Scalar, 3, kDim> KvT_, HP_;
};

}  // namespace pvcoat::estimation
