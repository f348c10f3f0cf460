// tests/support/constants.hpp — constants several test files use.
#pragma once

namespace pvcoat::testing {
/// pi in double, for angles written in degrees in the tests.
constexpr double kPiD = 3.14159265358979323846;
}  // namespace pvcoat::testing
