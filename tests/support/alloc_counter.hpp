// tests/support/alloc_counter.hpp — proves a call does not touch the heap.
//
// Two independent nets: a replaced global operator new/delete that counts
// every allocation (catches std containers and anything else), and Eigen's
// EIGEN_RUNTIME_NO_MALLOC switch (asserts inside Eigen at the offending line).
#pragma once

#include <cstddef>

#include <Eigen/Core>

namespace pvcoat::testing {

/// Number of global operator new calls since the program started.
std::size_t allocation_count();

/// Counts the allocations made by `f()` with Eigen's malloc switched off.
template <typename F>
std::size_t allocations_in(F&& f) {
  const std::size_t before = allocation_count();
#ifdef EIGEN_RUNTIME_NO_MALLOC
  Eigen::internal::set_is_malloc_allowed(false);
#endif
  f();
#ifdef EIGEN_RUNTIME_NO_MALLOC
  Eigen::internal::set_is_malloc_allowed(true);
#endif
  return allocation_count() - before;
}

}  // namespace pvcoat::testing
