// tests/support/msckf_test_filters.hpp — the small filter configurations the
// tests fly (6 clones, 256 tracks, 15 features per update: short runs, every
// code path). Each is compiled once, in its own translation unit
// (tests/CMakeLists.txt), like the shipped ones in estimation/msckf.hpp.
#pragma once

#include "pvcoat/estimation/msckf.hpp"

extern template class pvcoat::estimation::Msckf<double, 6, 256, 15>;
extern template class pvcoat::estimation::Msckf<float, 6, 256, 15>;
extern template class pvcoat::estimation::Msckf<double, 6, 256, 15,
                                                pvcoat::estimation::FullOnlineCalibration>;
extern template class pvcoat::estimation::Msckf<float, 6, 256, 15,
                                                pvcoat::estimation::FullOnlineCalibration>;
extern template class pvcoat::estimation::Msckf<double, 6, 256, 15,
                                                pvcoat::estimation::NoOnlineCalibration, 6>;
