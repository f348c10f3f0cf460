// pvcoat/sim/rate_divider.hpp — runs a task at an integer fraction of the
// physics rate, from a tick count (no accumulated floating-point drift).
#pragma once

#include <cmath>
#include <cstdint>

#include "pvcoat/core/status.hpp"

namespace pvcoat::sim {

class RateDivider {
 public:
  /// A task at `task_hz` under physics at `physics_hz`. The ratio must be an
  /// integer to within 1e-6 (a 500 Hz loop under a 1 kHz plant: 2).
  template <typename Scalar>
  Status configure(Scalar physics_hz, Scalar task_hz) {
    if (!std::isfinite(physics_hz) || !std::isfinite(task_hz)) return Status::kNonFinite;
    if (!(physics_hz > 0) || !(task_hz > 0) || task_hz > physics_hz) return Status::kInvalidParameter;
    const double ratio = double(physics_hz) / double(task_hz);
    const double n = std::round(ratio);
    if (std::abs(ratio - n) > 1e-6 * n) return Status::kInvalidParameter;
    divisor_ = static_cast<std::uint64_t>(n);
    return Status::kOk;
  }
  /// True on ticks 0, n, 2n, ...
  bool due(std::uint64_t tick) const { return tick % divisor_ == 0; }
  std::uint64_t divisor() const { return divisor_; }

 private:
  std::uint64_t divisor_ = 1;
};

}  // namespace pvcoat::sim
