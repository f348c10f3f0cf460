// tests/support/ge_reference.hpp — shared helpers of test_geometry.cpp and test_aero.cpp:
// a platform-independent RNG and hand formulas written independently of the library.
#pragma once

#include <cmath>
#include <cstdint>
#include "support/constants.hpp"

namespace pvcoat::testing {

/// splitmix64 (Steele, Lea, Flood 2014): the same stream on every platform,
/// unlike std::uniform_real_distribution / std::normal_distribution.
struct SplitMix {
  std::uint64_t s;
  explicit SplitMix(std::uint64_t seed) : s(seed) {}
  std::uint64_t next() {
    std::uint64_t z = (s += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }
  double uniform() { return static_cast<double>(next() >> 11) * (1.0 / 9007199254740992.0); }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  /// Box–Muller standard normal.
  double normal() {
    const double u1 = 1.0 - uniform();  // (0, 1]
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * 3.14159265358979323846 * u2);
  }
};


/// Area of the disc part beyond a chord at distance d from the centre, by hand:
/// sector r^2 * theta / 2 minus the triangle, theta = 2 acos(d / r).
inline double hand_segment(double r, double d) {
  const double th = 2.0 * std::acos(d / r);
  return 0.5 * r * r * (th - std::sin(th));
}

}  // namespace pvcoat::testing
