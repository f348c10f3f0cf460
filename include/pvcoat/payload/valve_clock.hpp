// pvcoat/payload/valve_clock.hpp — the valve-driven time base every mass
// estimator shares: the valve event log (ValveTimer), the time of the last
// input and the cumulative open time Delta t of paper eq. (7) at the last
// update, with the checks each input makes (a valid time stamp, not before
// the last input). The estimators hold one (composition) and add their own
// tank model on top; the clock itself knows nothing about liquid.
//
// Time is a policy, the second template parameter (payload/time_base.hpp):
//   ValveClock<Scalar>                   double seconds whatever Scalar is
//                                        (the default; may be Unix time)
//   ValveClock<Scalar, MicrosecondTime>  std::int64_t microseconds, a flight
//                                        controller's timer (PX4:
//                                        hrt_absolute_time()); stamps, pulses
//                                        and the open time are exact integers
//                                        and a float build has no double in it
//                                        (a Cortex-M4F's FPU is single only).
// Only differences reach Scalar: open_time() is a Duration (Scalar s /
// int64 us), open_time_s() that in Scalar seconds. Bad input (non-finite,
// out of range, before the last input) returns a Status and changes nothing.
#pragma once

#include <cmath>

#include "pvcoat/core/status.hpp"
#include "pvcoat/payload/time_base.hpp"
#include "pvcoat/payload/valve_timer.hpp"

namespace pvcoat::payload {

template <typename Scalar, typename TimePolicy = SecondsTime>
class ValveClock {
 public:
  using Timer = ValveTimer<Scalar, TimePolicy>;
  using Point = typename Timer::Point;
  using Duration = typename Timer::Duration;

  ValveClock() = default;

  /// A fresh log with `latency`, time origin and last input t0, no open
  /// time yet. Unchanged on failure.
  Status configure(const ValveLatency<Scalar>& latency, Point t0 = Point(0)) {
    Timer timer;
    const Status s = timer.configure(latency, t0);
    if (s != Status::kOk) return s;
    timer_ = timer;
    t_ = t0;
    open_ = Duration(0);
    return Status::kOk;
  }

  /// kNonFinite, kOutOfRange (the policy's time range) or kOutOfOrder
  /// unless t is finite, in range and >= the last input time.
  Status check_time(Point t) const {
    const Status ts = Timer::check_time(t);
    if (ts != Status::kOk) return ts;
    if (t < t_) return Status::kOutOfOrder;
    return Status::kOk;
  }

  /// Logs a valve command (true = open) at t (checked), which becomes the
  /// last input time. Unchanged on failure.
  Status command(Point t, bool open) {
    const Status s0 = check_time(t);
    if (s0 != Status::kOk) return s0;
    const Status s = timer_.command(t, open);
    if (s == Status::kOk) t_ = t;
    return s;
  }

  /// Cumulative open time at t (checked); changes nothing, so an estimator
  /// can validate its own step before advance().
  Status open_time_at(Point t, Duration& open) const {
    const Status s = check_time(t);
    if (s != Status::kOk) return s;
    return timer_.open_time(t, open);
  }

  /// Commits an update at t with open = open_time_at(t).
  void advance(Point t, Duration open) {
    t_ = t;
    open_ = open;
  }

  /// open_time_at() and advance() in one, for estimators whose state is the
  /// open time alone (paper eq. (7)). Unchanged on failure.
  Status update(Point t) {
    Duration open;
    const Status s = open_time_at(t, open);
    if (s != Status::kOk) return s;
    advance(t, open);
    return Status::kOk;
  }

  /// Scalar seconds from the last update to t and of open time in it, the
  /// estimators' step: differences first (exact in microseconds), so only a
  /// short interval meets Scalar.
  Scalar seconds_since(Point t) const {
    return TimePolicy::template seconds<Scalar>(TimePolicy::template between<Scalar>(t, t_));
  }
  Scalar open_seconds_since(Duration open) const {
    return TimePolicy::template seconds<Scalar>(open - open_);
  }

  /// Last input time and Delta t at the last update.
  Point time() const { return t_; }
  template <typename P = TimePolicy, if_seconds_time_t<P> = 0>
  double time_s() const {
    return t_;
  }
  Duration open_time() const { return open_; }
  Scalar open_time_s() const { return TimePolicy::template seconds<Scalar>(open_); }
  /// Whether liquid passes at the last input time.
  bool flowing() const { return timer_.flowing(t_); }
  const Timer& timer() const { return timer_; }

 private:
  Timer timer_{};
  Point t_ = Point(0);
  Duration open_ = Duration(0);
};

}  // namespace pvcoat::payload
