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
// Clock: timestamps are double seconds whatever Scalar is, so a float build
// does not run a float clock (a float timestamp near 1e5 s has an ulp of
// 7.8 ms, most of a 10 ms latency); pulse lengths and the open time are
// Scalar, computed from differences of nearby doubles. Accepted time range:
// |t| <= 2^42 s (139 000 years; Unix time fits), where ulp(t) <= 2^-11 s =
// 0.5 ms, a twentieth of a 10 ms latency; kOutOfRange beyond.
#pragma once

#include <cmath>
#include <limits>

#include "pvcoat/core/status.hpp"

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

template <typename Scalar>
class ValveTimer {
 public:
  /// Largest accepted |t| (header comment): ulp(t) <= 2^-11 s below it.
  static constexpr double kMaxTime = 4398046511104.0;  // 2^42

  ValveTimer() = default;

  /// kNonFinite, kOutOfRange outside the accepted time range, else kOk.
  static Status check_time(double t_s) {
    if (!std::isfinite(t_s)) return Status::kNonFinite;
    if (!(std::abs(t_s) <= kMaxTime)) return Status::kOutOfRange;
    return Status::kOk;
  }

  /// Adopts the latency and clears the log (time origin t0_s).
  Status configure(const ValveLatency<Scalar>& latency, double t0_s = 0.0) {
    const Status s = latency.validate();
    if (s != Status::kOk) return s;
    const Status ts = check_time(t0_s);
    if (ts != Status::kOk) return ts;
    latency_ = latency;
    reset(t0_s);
    return Status::kOk;
  }

  /// Valve closed, nothing logged, time origin t0_s.
  void reset(double t0_s = 0.0) {
    commanded_open_ = false;
    has_pulse_ = false;
    t_last_s_ = t0_s;
    t_open_cmd_s_ = t0_s;
    t_close_cmd_s_ = t0_s;
    sum_s_ = Scalar(0);
    comp_s_ = Scalar(0);
  }

  /// Logs an open (true) or close (false) command issued at t_s. Times must
  /// not decrease; a repeated command is accepted and changes nothing.
  Status command(double t_s, bool open) {
    const Status ts = check_time(t_s);
    if (ts != Status::kOk) return ts;
    if (t_s < t_last_s_) return Status::kOutOfOrder;
    t_last_s_ = t_s;
    if (open == commanded_open_) return Status::kOk;
    if (open) {
      const bool still_flowing = has_pulse_ && t_s + double(latency_.open_delay_s) <
                                                   t_close_cmd_s_ + double(latency_.close_delay_s);
      if (!still_flowing) {
        if (has_pulse_) commit(closed_pulse_length());
        t_open_cmd_s_ = t_s;
        has_pulse_ = true;
      }
      // else: the flow never stopped; the current pulse continues from its start.
    } else {
      t_close_cmd_s_ = t_s;
    }
    commanded_open_ = open;
    return Status::kOk;
  }

  /// Cumulative effective open time (s) at t_s >= the last command time.
  Status open_time_s(double t_s, Scalar& out) const {
    const Status ts = check_time(t_s);
    if (ts != Status::kOk) return ts;
    if (t_s < t_last_s_) return Status::kOutOfOrder;
    out = (sum_s_ - comp_s_) + pulse_length(t_s);
    return Status::kOk;
  }

  /// Whether liquid passes at t_s (>= last command time; false before it).
  bool flowing(double t_s) const {
    if (!has_pulse_) return false;
    const Scalar e = Scalar(t_s - t_open_cmd_s_) - latency_.open_delay_s;
    if (!(e >= Scalar(0))) return false;
    return commanded_open_ || e < closed_pulse_length();
  }

  bool commanded_open() const { return commanded_open_; }
  double last_command_time_s() const { return t_last_s_; }
  const ValveLatency<Scalar>& latency() const { return latency_; }

 private:
  /// Effective length of the current pulse once closed: (t_c + d_c) - (t_o + d_o),
  /// written as differences of nearby numbers so that only durations meet Scalar.
  Scalar closed_pulse_length() const {
    const Scalar len =
        Scalar(t_close_cmd_s_ - t_open_cmd_s_) + (latency_.close_delay_s - latency_.open_delay_s);
    return len > Scalar(0) ? len : Scalar(0);
  }

  Scalar pulse_length(double t_s) const {
    if (!has_pulse_) return Scalar(0);
    Scalar e = Scalar(t_s - t_open_cmd_s_) - latency_.open_delay_s;
    if (!(e > Scalar(0))) return Scalar(0);
    if (!commanded_open_) {
      const Scalar len = closed_pulse_length();
      if (e > len) e = len;
    }
    return e;
  }

  /// Kahan summation (Higham 2002, Alg. 4.2).
  void commit(Scalar x) {
    const Scalar y = x - comp_s_;
    const Scalar t = sum_s_ + y;
    comp_s_ = (t - sum_s_) - y;
    sum_s_ = t;
  }

  ValveLatency<Scalar> latency_{};
  bool commanded_open_ = false;
  bool has_pulse_ = false;
  double t_last_s_ = 0.0;
  double t_open_cmd_s_ = 0.0;
  double t_close_cmd_s_ = 0.0;
  Scalar sum_s_ = Scalar(0);
  Scalar comp_s_ = Scalar(0);
};

}  // namespace pvcoat::payload
