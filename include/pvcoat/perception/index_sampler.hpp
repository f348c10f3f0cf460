// pvcoat/perception/index_sampler.hpp — where RANSAC draws its minimal
// samples from: a policy, so that a fit is reproducible given a seed and a
// flight stack can plug in its own generator.
//
// IndexSampler concept (checked by is_index_sampler_v):
//   int index(int n);   // an index in [0, n) for n >= 1
//   void reseed(std::uint64_t seed);
//
// XorshiftSampler is the real one (pseudo-random). SequenceSampler is the
// "none" policy: no randomness at all, a low-discrepancy additive recurrence
// (golden ratio, Weyl sequence; Kuipers & Niederreiter, "Uniform distribution
// of sequences", 1974, ch. 1) whose draws cover the index range evenly and are
// the same on every platform without any state beyond a counter.
#pragma once

#include <cstdint>
#include <type_traits>
#include <utility>

namespace pvcoat::perception {

/// xorshift64* (Vigna, "An experimental exploration of Marsaglia's xorshift
/// generators, scrambled", ACM TOMS 42(4), 2016). Index by Lemire's multiply-
/// shift reduction (Lemire, "Fast random integer generation in an interval",
/// ACM TOMACS 2019), whose bias for n < 2^16 is below 2^-16: irrelevant for
/// choosing RANSAC samples.
class XorshiftSampler {
 public:
  explicit XorshiftSampler(std::uint64_t seed = 1) { reseed(seed); }
  void reseed(std::uint64_t seed) {
    // splitmix64 scramble so that seeds 0, 1, 2 ... give unrelated streams and never 0.
    std::uint64_t z = seed + 0x9e3779b97f4a7c15ULL;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    z ^= z >> 31;
    state_ = z != 0 ? z : 0x2545f4914f6cdd1dULL;
  }
  int index(int n) {
    state_ ^= state_ >> 12;
    state_ ^= state_ << 25;
    state_ ^= state_ >> 27;
    const std::uint64_t r = (state_ * 0x2545f4914f6cdd1dULL) >> 32;  // 32 random bits
    return static_cast<int>((r * static_cast<std::uint64_t>(n)) >> 32);
  }

 private:
  std::uint64_t state_ = 1;
};

/// The "none" policy: a deterministic Weyl sequence frac(k * phi) scaled to n.
class SequenceSampler {
 public:
  explicit SequenceSampler(std::uint64_t seed = 0) { reseed(seed); }
  void reseed(std::uint64_t seed) { k_ = seed; }
  int index(int n) {
    // 2^64 / phi, odd: k * c mod 2^64 is frac(k / phi) in 64-bit fixed point.
    const std::uint64_t x = (++k_) * 0x9e3779b97f4a7c15ULL;
    return static_cast<int>(((x >> 32) * static_cast<std::uint64_t>(n)) >> 32);
  }

 private:
  std::uint64_t k_ = 0;
};

template <typename T, typename = void>
struct is_index_sampler : std::false_type {};
template <typename T>
struct is_index_sampler<
    T, std::void_t<decltype(std::declval<T&>().index(1)),
                   decltype(std::declval<T&>().reseed(std::uint64_t{1}))>>
    : std::is_convertible<decltype(std::declval<T&>().index(1)), int> {};
template <typename T>
inline constexpr bool is_index_sampler_v = is_index_sampler<T>::value;

}  // namespace pvcoat::perception
