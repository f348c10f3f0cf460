// tests/support/msckf_test_filters.hpp — the small filter configurations the
// tests fly (6 clones, 256 tracks, 15 features per update: short runs, every
// code path). Each is compiled once, in its own translation unit
// (tests/CMakeLists.txt), like the shipped ones in estimation/msckf.hpp.
#pragma once

#include "pvcoat/estimation/msckf.hpp"

namespace pvcoat::testing {
template <typename Scalar>
using SmallMsckf = estimation::Msckf<Scalar, 6, 256, 15>;
template <typename Scalar>
using SmallCalibratingMsckf = estimation::Msckf<Scalar, 6, 256, 15, estimation::FullOnlineCalibration>;
using SmallLandmarkMsckf = estimation::Msckf<double, 6, 256, 15, estimation::NoOnlineCalibration, 6>;
}  // namespace pvcoat::testing

PVCOAT_MSCKF_INSTANTIATE(extern, double, 6, 256, 15)
PVCOAT_MSCKF_INSTANTIATE(extern, float, 6, 256, 15)
PVCOAT_MSCKF_INSTANTIATE(extern, double, 6, 256, 15, pvcoat::estimation::FullOnlineCalibration)
PVCOAT_MSCKF_INSTANTIATE(extern, float, 6, 256, 15, pvcoat::estimation::FullOnlineCalibration)
PVCOAT_MSCKF_INSTANTIATE(extern, double, 6, 256, 15, pvcoat::estimation::NoOnlineCalibration, 6)
