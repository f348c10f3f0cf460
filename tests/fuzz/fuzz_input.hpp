// tests/fuzz/fuzz_input.hpp — turns libFuzzer's bytes into the numbers a
// harness feeds to the library, and the invariant check every harness uses.
//
// Each number costs one selector byte and, for some selectors, eight more: the
// selector picks an IEEE-754 special (NaN, +-Inf, +-0, the smallest denormal,
// the largest double, ...), a value in the range the caller names, or raw bits
// (any double at all). Ranged values make the fuzzer reach deep code quickly;
// specials and raw bits are the hostile inputs a flight stack can pass on. When
// the bytes run out every read returns the range's lower end, so a short input
// is still a complete call sequence.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>

#include <Eigen/Core>

namespace pvcoat::fuzz {

class Input {
 public:
  Input(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}

  bool empty() const { return pos_ >= size_; }
  std::size_t remaining() const { return size_ - pos_; }

  std::uint8_t byte() { return empty() ? 0 : data_[pos_++]; }

  /// An integer in [lo, hi] (one or two bytes).
  int integer(int lo, int hi) {
    const unsigned span = static_cast<unsigned>(hi - lo) + 1u;
    unsigned v = byte();
    if (span > 256u) v = (v << 8) | byte();
    return lo + static_cast<int>(v % span);
  }

  bool flag() { return (byte() & 1u) != 0; }

  /// A double: mostly inside [lo, hi], sometimes anything at all.
  double number(double lo, double hi) {
    const std::uint8_t sel = byte();
    if (sel < 160) return lo + (hi - lo) * unit();  // ranged
    if (sel < 240) return special(sel - 160);
    std::uint64_t bits = 0;                          // raw
    for (int i = 0; i < 8; ++i) bits = (bits << 8) | byte();
    double d;
    std::memcpy(&d, &bits, sizeof d);
    return d;
  }

  /// A double inside [lo, hi] only (for counts, sizes and indices the harness needs sane).
  double in_range(double lo, double hi) { return lo + (hi - lo) * unit(); }

 private:
  double unit() {
    const unsigned v = (static_cast<unsigned>(byte()) << 8) | byte();
    return static_cast<double>(v) / 65535.0;
  }
  static double special(int k) {
    constexpr double kSpecials[] = {
        std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
        -std::numeric_limits<double>::infinity(), 0.0, -0.0,
        std::numeric_limits<double>::denorm_min(), -std::numeric_limits<double>::denorm_min(),
        std::numeric_limits<double>::min(), std::numeric_limits<double>::max(),
        -std::numeric_limits<double>::max(), std::numeric_limits<double>::epsilon(),
        1.4e-45,  // float's smallest denormal
        3.4e38, -3.4e38, 1e-300, 1e300, 1e-12, 1e-6, 1e-5, 0.1, 1.0, -1.0, 1e6, -1e6};
    constexpr int n = static_cast<int>(sizeof kSpecials / sizeof kSpecials[0]);
    return kSpecials[k % n];
  }

  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t pos_ = 0;
};

/// A broken invariant: print what and where, then abort so libFuzzer keeps the input.
[[noreturn]] inline void fail(const char* what, const char* file, int line) {
  std::fprintf(stderr, "invariant broken: %s (%s:%d)\n", what, file, line);
  std::abort();
}


/// A double as Scalar: out-of-range doubles become +-inf, as IEEE rounding
/// does (a plain static_cast of 1e300 to float is undefined behaviour).
template <typename Scalar>
Scalar as(double d) {
  const double m = static_cast<double>(std::numeric_limits<Scalar>::max());
  if (d > m) return std::numeric_limits<Scalar>::infinity();
  if (d < -m) return -std::numeric_limits<Scalar>::infinity();
  return static_cast<Scalar>(d);
}

/// Input::number() in Scalar.
template <typename Scalar>
Scalar num(Input& in, double lo, double hi) {
  return as<Scalar>(in.number(lo, hi));
}

/// Three numbers, drawn x, y, z in that order (an Eigen constructor's
/// arguments are evaluated in an order the compiler chooses).
template <typename Scalar>
Eigen::Matrix<Scalar, 3, 1> vec3(Input& in, double lo, double hi) {
  const Scalar x = num<Scalar>(in, lo, hi);
  const Scalar y = num<Scalar>(in, lo, hi);
  const Scalar z = num<Scalar>(in, lo, hi);
  return Eigen::Matrix<Scalar, 3, 1>(x, y, z);
}

template <typename Scalar>
constexpr Scalar eps() {
  return std::numeric_limits<Scalar>::epsilon();
}

template <typename Scalar>
bool finite(Scalar x) {
  return std::isfinite(x);
}

/// Bitwise equality (a NaN equals the same NaN): "unchanged" means unchanged.
template <typename T>
bool same_bits(const T& a, const T& b) {
  return std::memcmp(&a, &b, sizeof(T)) == 0;
}

/// An object's bytes, to check later that a rejected call left it as it was.
template <typename T>
struct Snapshot {
  unsigned char bytes[sizeof(T)];
  explicit Snapshot(const T& x) { std::memcpy(bytes, &x, sizeof(T)); }
  bool same(const T& x) const { return std::memcmp(bytes, &x, sizeof(T)) == 0; }
};

/// Bitwise equality of two Eigen expressions' coefficients.
template <typename Derived>
bool same_coeffs(const Eigen::DenseBase<Derived>& a, const Eigen::DenseBase<Derived>& b) {
  using S = typename Derived::Scalar;
  typename Derived::PlainObject pa = a, pb = b;
  return std::memcmp(pa.data(), pb.data(), sizeof(S) * static_cast<std::size_t>(pa.size())) == 0;
}

}  // namespace pvcoat::fuzz

#define PVCOAT_FUZZ_CHECK(cond) \
  ((cond) ? static_cast<void>(0) : ::pvcoat::fuzz::fail(#cond, __FILE__, __LINE__))
