// pvcoat/payload/valve_timer.hpp — the valve event log: cumulative time the
// valve has actually let liquid through, from timestamped open/close commands
// and the valve's latency.
//
// Paper eq. (7) needs Delta t, "the cumulative time the valve was open". A
// solenoid valve starts to pass liquid `open_delay_s` after it is energised and
// stops `close_delay_s` after it is released (armature travel, e.g. 10-30 ms for
// small 12 V valves). A command at t_c therefore opens the flow over
// [t_o + d_o, t_c + d_c]; a pulse shorter than d_o - d_c passes nothing, and a
// re-open before the flow has stopped merges two pulses into one.
//
// The time is integrated from the event times themselves, not by sampling the
// valve state at the estimator's rate, so it is exact however the pulses fall
// between updates. Completed pulses are summed with Kahan's compensated
// summation (Higham, "Accuracy and Stability of Numerical Algorithms", 2002,
// Sec. 4.3), so that thousands of short pulses in float lose no more than a few
// ulp in total.
//
// Clock: a time policy (payload/time_base.hpp), the second template
// parameter. SecondsTime (default): stamps are double seconds whatever Scalar
// is, so a float build does not run a float clock (a float stamp near 1e5 s
// has an ulp of 7.8 ms, most of a 10 ms latency); pulse lengths and the open
// time are Scalar, from differences of nearby doubles; |t| <= 2^42 s.
// MicrosecondTime: stamps, pulse lengths and the open time are std::int64_t
// microseconds, so the Kahan sum is an exact integer sum (its compensation
// stays 0) and a float build needs no double; |t| <= 2^61 us. kOutOfRange
// beyond either range.
#pragma once

#include <cmath>
#include <limits>

#include "pvcoat/core/status.hpp"
#include "pvcoat/payload/time_base.hpp"

namespace pvcoat::payload {

template <typename Scalar>
struct ValveLatency {
  Scalar open_delay_s = Scalar(0);
  Scalar close_delay_s = Scalar(0);

  Status validate() const {
    if (!std::isfinite(open_delay_s) || !std::isfinite(close_delay_s)) return Status::kNonFinite;
    if (open_delay_s < Scalar(0) || close_delay_s < Scalar(0) || open_delay_s > Scalar(1) ||
        close_delay_s > Scalar(1)) {
      return Status::kInvalidParameter;
    }
    return Status::kOk;
  }
};

template <typename Scalar, typename TimePolicy = SecondsTime>
class ValveTimer {
 public:
  using Point = typename TimePolicy::Point;
  using Duration = typename TimePolicy::template Duration<Scalar>;

  /// Largest accepted |t| (time_base.hpp): for SecondsTime, ulp(t) <= 2^-11 s below it.
  static constexpr Point kMaxTime = TimePolicy::kMaxAbs;

  ValveTimer() = default;

  /// kNonFinite, kOutOfRange outside the accepted time range, else kOk.
  static Status check_time(Point t) { return TimePolicy::check(t); }

  /// Adopts the latency and clears the log (time origin t0).
  Status configure(const ValveLatency<Scalar>& latency, Point t0 = Point(0)) {
    const Status s = latency.validate();
    if (s != Status::kOk) return s;
    const Status ts = check_time(t0);
    if (ts != Status::kOk) return ts;
    latency_ = latency;
    // Rounded once here (MicrosecondTime), so every pulse after is integer arithmetic.
    open_delay_ = TimePolicy::from_seconds(latency.open_delay_s);
    close_delay_ = TimePolicy::from_seconds(latency.close_delay_s);
    reset(t0);
    return Status::kOk;
  }

  /// Valve closed, nothing logged, time origin t0.
  void reset(Point t0 = Point(0)) {
    commanded_open_ = false;
    has_pulse_ = false;
    t_last_ = t0;
    t_open_cmd_ = t0;
    t_close_cmd_ = t0;
    sum_ = Duration(0);
    comp_ = Duration(0);
  }

  /// Logs an open (true) or close (false) command issued at t. Times must
  /// not decrease; a repeated command is accepted and changes nothing.
  Status command(Point t, bool open) {
    const Status ts = check_time(t);
    if (ts != Status::kOk) return ts;
    if (t < t_last_) return Status::kOutOfOrder;
    t_last_ = t;
    if (open == commanded_open_) return Status::kOk;
    if (open) {
      // Compared as stamps (not as a Scalar difference): the SecondsTime
      // expression of before, and exact in integer microseconds.
      const bool still_flowing =
          has_pulse_ && TimePolicy::template shifted<Scalar>(t, open_delay_) <
                            TimePolicy::template shifted<Scalar>(t_close_cmd_, close_delay_);
      if (!still_flowing) {
        if (has_pulse_) commit(closed_pulse_length());
        t_open_cmd_ = t;
        has_pulse_ = true;
      }
      // else: the flow never stopped; the current pulse continues from its start.
    } else {
      t_close_cmd_ = t;
    }
    commanded_open_ = open;
    return Status::kOk;
  }

  /// Cumulative effective open time (a Duration: Scalar s / int64 us) at
  /// t >= the last command time.
  Status open_time(Point t, Duration& out) const {
    const Status ts = check_time(t);
    if (ts != Status::kOk) return ts;
    if (t < t_last_) return Status::kOutOfOrder;
    out = (sum_ - comp_) + pulse_length(t);
    return Status::kOk;
  }

  /// open_time() in Scalar seconds.
  Status open_time_s(Point t, Scalar& out) const {
    Duration d;
    const Status s = open_time(t, d);
    if (s == Status::kOk) out = TimePolicy::template seconds<Scalar>(d);
    return s;
  }

  /// Whether liquid passes at t (>= last command time; false before it).
  bool flowing(Point t) const {
    if (!has_pulse_) return false;
    const Duration e = TimePolicy::template between<Scalar>(t, t_open_cmd_) - open_delay_;
    if (!(e >= Duration(0))) return false;
    return commanded_open_ || e < closed_pulse_length();
  }

  bool commanded_open() const { return commanded_open_; }
  Point last_command_time() const { return t_last_; }
  template <typename P = TimePolicy, if_seconds_time_t<P> = 0>
  double last_command_time_s() const {
    return t_last_;
  }
  const ValveLatency<Scalar>& latency() const { return latency_; }

 private:
  /// Effective length of the current pulse once closed: (t_c + d_c) - (t_o + d_o),
  /// written as differences of nearby numbers so that only durations meet Scalar.
  Duration closed_pulse_length() const {
    const Duration len =
        TimePolicy::template between<Scalar>(t_close_cmd_, t_open_cmd_) + (close_delay_ - open_delay_);
    return len > Duration(0) ? len : Duration(0);
  }

  Duration pulse_length(Point t) const {
    if (!has_pulse_) return Duration(0);
    Duration e = TimePolicy::template between<Scalar>(t, t_open_cmd_) - open_delay_;
    if (!(e > Duration(0))) return Duration(0);
    if (!commanded_open_) {
      const Duration len = closed_pulse_length();
      if (e > len) e = len;
    }
    return e;
  }

  /// Kahan summation (Higham 2002, Alg. 4.2); on integers comp_ stays 0 and
  /// the sum is exact.
  void commit(Duration x) {
    const Duration y = x - comp_;
    const Duration t = sum_ + y;
    comp_ = (t - sum_) - y;
    sum_ = t;
  }

  ValveLatency<Scalar> latency_{};
  Duration open_delay_ = Duration(0);
  Duration close_delay_ = Duration(0);
  bool commanded_open_ = false;
  bool has_pulse_ = false;
  Point t_last_ = Point(0);
  Point t_open_cmd_ = Point(0);
  Point t_close_cmd_ = Point(0);
  Duration sum_ = Duration(0);
  Duration comp_ = Duration(0);
};

}  // namespace pvcoat::payload
