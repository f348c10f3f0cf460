// tests/support/monte_carlo.hpp — how many seeds a Monte Carlo test runs.
//
// The sanitizer build (CMake option PVCOAT_TEST_FEWER_SEEDS, on in the asan
// preset) runs the longest Monte Carlo tests on their first seed(s) only: an
// out-of-bounds access or undefined behaviour shows on one seed as on ten, and
// ASan + UBSan make each run 5-10x slower. Such a test then checks what holds
// for every single run (status, failed updates, per-run chi-squared bounds)
// and leaves the statistics over all its seeds, which need them all, to the
// ci and clang builds, which run every seed.
#pragma once

namespace pvcoat::testing {

#if defined(PVCOAT_TEST_FEWER_SEEDS)
inline constexpr bool kFewerSeeds = true;
#else
inline constexpr bool kFewerSeeds = false;
#endif

/// Of a test's `all` seeds, how many this build runs (`fewer` under the sanitizers).
constexpr int monte_carlo_seeds(int all, int fewer) { return kFewerSeeds && fewer < all ? fewer : all; }

}  // namespace pvcoat::testing
