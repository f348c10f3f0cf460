// pvcoat/core/status.hpp — error reporting without exceptions.
//
// Every call that can meet bad input returns a Status. On anything but kOk the
// callee has left its own state and its output arguments unchanged, so a
// flight stack can keep flying on the last valid value.
#pragma once

#include <cstdint>

namespace pvcoat {

enum class Status : std::uint8_t {
  kOk = 0,
  kNonFinite,          // a NaN or Inf in an input
  kNonPositiveStep,    // dt <= 0 (or not finite)
  kInvalidParameter,   // a parameter outside its physical domain (mass <= 0, r <= 0, ...)
  kOutOfRange,         // an input outside the range the component accepts
  kOutOfOrder,         // timestamps not strictly increasing
  kDegenerate,         // the data cannot determine the result (collinear, too few, ...)
  kNotConverged,       // an iterative solve gave up
  kCapacityFull,       // a bounded container has no room left
  kNotInitialized,     // the component was used before it was set up
};

/// Short stable name, for logs the caller writes (pvcoat itself does no I/O).
constexpr const char* to_string(Status s) {
  switch (s) {
    case Status::kOk: return "ok";
    case Status::kNonFinite: return "non_finite";
    case Status::kNonPositiveStep: return "non_positive_step";
    case Status::kInvalidParameter: return "invalid_parameter";
    case Status::kOutOfRange: return "out_of_range";
    case Status::kOutOfOrder: return "out_of_order";
    case Status::kDegenerate: return "degenerate";
    case Status::kNotConverged: return "not_converged";
    case Status::kCapacityFull: return "capacity_full";
    case Status::kNotInitialized: return "not_initialized";
  }
  return "unknown";
}

constexpr bool ok(Status s) { return s == Status::kOk; }

/// A value together with the Status that produced it. `value` is meaningful only
/// when `status == Status::kOk`; otherwise it holds the default-constructed value.
template <typename T>
struct Result {
  T value{};
  Status status = Status::kNotInitialized;

  constexpr bool ok() const { return status == Status::kOk; }
  static constexpr Result success(const T& v) { return Result{v, Status::kOk}; }
  static constexpr Result failure(Status s) { return Result{T{}, s}; }
};

}  // namespace pvcoat
