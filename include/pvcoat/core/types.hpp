// pvcoat/core/types.hpp — fixed-size Eigen aliases used across pvcoat.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace pvcoat {

template <typename Scalar>
using Vector2 = Eigen::Matrix<Scalar, 2, 1>;
template <typename Scalar>
using Vector3 = Eigen::Matrix<Scalar, 3, 1>;
template <typename Scalar>
using Vector4 = Eigen::Matrix<Scalar, 4, 1>;
template <typename Scalar>
using Matrix3 = Eigen::Matrix<Scalar, 3, 3>;
template <typename Scalar>
using Matrix4 = Eigen::Matrix<Scalar, 4, 4>;
template <typename Scalar>
using Quaternion = Eigen::Quaternion<Scalar>;

}  // namespace pvcoat
