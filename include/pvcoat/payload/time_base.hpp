// pvcoat/payload/time_base.hpp — the clock the valve log and the mass
// estimators read, as a policy (their second template parameter):
//
//   SecondsTime      double seconds (the default; may be Unix time)
//   MicrosecondTime  std::int64_t microseconds (a flight controller's timer,
//                    e.g. PX4's hrt_absolute_time())
//
//   payload::ThrustCorrectedMassEstimator<float>                   update(t_s, z)
//   payload::ThrustCorrectedMassEstimator<float, MicrosecondTime>  update(t_us, z)
//
// Why two: a float build cannot keep absolute time in float (near 1e5 s its
// ulp is 7.8 ms, most of a 10 ms valve latency), so SecondsTime keeps double
// stamps whatever Scalar is, and a Cortex-M4F, whose FPU has no double, pays
// for each of those in software. MicrosecondTime keeps stamps, pulse lengths
// and the cumulative open time as exact integers; only a difference (an
// interval, an open-time increment) becomes Scalar seconds, so the float path
// has no double in it.
//
// A time policy provides
//   Point                   a time stamp (double s / std::int64_t us)
//   Duration<Scalar>        a difference of stamps (Scalar s / std::int64_t us)
//   kMaxAbs                 the accepted |t|
//   finite(t), check(t)     the input checks (kNonFinite, kOutOfRange)
//   between<Scalar>(b, a)   b - a as a Duration
//   shifted<Scalar>(t, d)   t + d as a Point
//   from_seconds(s)         a latency in Scalar seconds, [0, 1] s, as a Duration
//   seconds<Scalar>(d)      a Duration in Scalar seconds
// The valve log does all its time arithmetic through these, so that one
// code is the double-seconds log of before bit for bit (each function is
// the expression it replaces) and an exact integer log in microseconds.
#pragma once

#include <cmath>
#include <cstdint>
#include <type_traits>

#include "pvcoat/core/status.hpp"

namespace pvcoat::payload {

/// Stamps in double seconds for every Scalar; durations in Scalar seconds,
/// each from one difference of nearby stamps. Accepted |t_s| <= 2^42 s
/// (139 000 years; Unix time fits), where ulp(t_s) <= 2^-11 s = 0.5 ms, a
/// twentieth of a 10 ms valve latency.
struct SecondsTime {
  using Point = double;
  template <typename Scalar>
  using Duration = Scalar;

  static constexpr Point kMaxAbs = 4398046511104.0;  // 2^42 s

  static bool finite(Point t_s) { return std::isfinite(t_s); }
  /// kNonFinite, kOutOfRange beyond kMaxAbs, else kOk.
  static Status check(Point t_s) {
    if (!std::isfinite(t_s)) return Status::kNonFinite;
    if (!(std::abs(t_s) <= kMaxAbs)) return Status::kOutOfRange;
    return Status::kOk;
  }
  template <typename Scalar>
  static Scalar between(Point later_s, Point earlier_s) {
    return Scalar(later_s - earlier_s);
  }
  template <typename Scalar>
  static Point shifted(Point t_s, Scalar d_s) {
    return t_s + double(d_s);
  }
  template <typename Scalar>
  static Scalar from_seconds(Scalar d_s) {
    return d_s;
  }
  template <typename Scalar>
  static Scalar seconds(Scalar d_s) {
    return d_s;
  }
};

/// Stamps and durations in integer microseconds, so pulse lengths and their
/// sum are exact; Scalar seconds only for a duration, Scalar(d_us) / 1e6.
/// Accepted |t_us| <= 2^61 us (73 000 years; Unix time in us fits), so that
/// a difference of two accepted stamps plus a latency (<= 1 s), and the sum
/// of all open time (<= the time spanned), stay inside std::int64_t. Every
/// stamp is finite. Latencies are rounded to whole microseconds once, at
/// configure() (a 0.5 us error against 10-30 ms of armature travel).
struct MicrosecondTime {
  using Point = std::int64_t;
  template <typename Scalar>
  using Duration = std::int64_t;

  static constexpr Point kMaxAbs = Point(1) << 61;  // us
  static constexpr Point kTicksPerSecond = 1000000;

  static constexpr bool finite(Point) { return true; }
  /// kOutOfRange beyond kMaxAbs, else kOk.
  static constexpr Status check(Point t_us) {
    return (t_us < -kMaxAbs || t_us > kMaxAbs) ? Status::kOutOfRange : Status::kOk;
  }
  template <typename Scalar>
  static constexpr Point between(Point later_us, Point earlier_us) {
    return later_us - earlier_us;
  }
  template <typename Scalar>
  static constexpr Point shifted(Point t_us, Point d_us) {
    return t_us + d_us;
  }
  /// d_s in [0, 1] s (ValveLatency::validate()), so the product fits an
  /// int32, which the FPU converts (VCVT) where an int64 is a library call;
  /// + 0.5 then truncation rounds to nearest for d_s >= 0 (lround is a libm
  /// call).
  template <typename Scalar>
  static Point from_seconds(Scalar d_s) {
    return Point(static_cast<std::int32_t>(d_s * Scalar(kTicksPerSecond) + Scalar(0.5)));
  }
  /// d_us / 1e6 in Scalar, for every d_us. Converting an int64 to float is a
  /// library call on a Cortex-M4 (__aeabi_l2f), an int32 one instruction, so
  /// |d_us| < 2^31 (35.8 min: every step of a running loop) goes through
  /// int32, correctly rounded while d_us is exact in Scalar (float: below
  /// 2^24 us = 16.8 s; else within 1 ulp). A longer gap (a first update long
  /// after configure()) is split into its high and low 32 bits, each converted
  /// exactly-or-rounded by the FPU: within 2 ulp, and no Status is needed, so
  /// an estimator configured at boot cannot be stuck on a gap it cannot
  /// convert. >> of a negative int64 is arithmetic on GCC and Clang (and in
  /// C++20).
  template <typename Scalar>
  static Scalar seconds(Point d_us) {
    constexpr Point kInt32Max = 2147483647;
    if (d_us >= -kInt32Max && d_us <= kInt32Max) {
      return Scalar(static_cast<std::int32_t>(d_us)) / Scalar(kTicksPerSecond);
    }
    const auto hi = static_cast<std::int32_t>(d_us >> 32);
    const auto lo = static_cast<std::uint32_t>(d_us & Point(0xffffffff));
    return (Scalar(hi) * Scalar(4294967296.0) + Scalar(lo)) / Scalar(kTicksPerSecond);
  }
};

/// Enables the double-seconds accessors (time_s(), last_command_time_s())
/// for SecondsTime only: a microsecond build has no double to return.
template <typename TimePolicy>
using if_seconds_time_t = std::enable_if_t<std::is_same<TimePolicy, SecondsTime>::value, int>;

/// Enables a deleted overload that takes a floating-point time where the
/// policy's stamps are integers: seconds passed as microseconds would else
/// convert implicitly (1.5 s -> 1 us) and be accepted.
template <typename T, typename Point>
using if_float_for_integer_time_t =
    std::enable_if_t<std::is_floating_point<T>::value && std::is_integral<Point>::value, int>;

}  // namespace pvcoat::payload
