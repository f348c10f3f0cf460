// tests/support/panel_fixtures.hpp — panel corner sets shared by the
// ground-effect tests of aero/ (compensator) and sim/ (world).
#pragma once

#include <array>

#include "pvcoat/core/types.hpp"

namespace pvcoat::testing {

/// Axis-aligned rectangle [x0, x1] x [y0, y1] at height z, corners
/// counter-clockwise seen from above (normal +z).
inline std::array<Vector3<double>, 4> rect(double x0, double x1, double y0, double y1,
                                           double z = 0.0) {
  return {Vector3<double>(x0, y0, z), Vector3<double>(x1, y0, z), Vector3<double>(x1, y1, z),
          Vector3<double>(x0, y1, z)};
}

}  // namespace pvcoat::testing
