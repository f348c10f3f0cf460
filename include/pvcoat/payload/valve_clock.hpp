// pvcoat/payload/valve_clock.hpp — the valve-driven time base every mass
// estimator shares: the valve event log (ValveTimer), the time of the last
// input and the cumulative open time Delta t of paper eq. (7) at the last
// update, with the checks each input makes (a finite time, not before the
// last input). The estimators hold one (composition) and add their own tank
// model on top; the clock itself knows nothing about liquid. Times are double
// seconds for every Scalar (valve_timer.hpp).
#pragma once

#include <cmath>

#include "pvcoat/core/status.hpp"
#include "pvcoat/payload/valve_timer.hpp"

namespace pvcoat::payload {

template <typename Scalar>
class ValveClock {
 public:
  ValveClock() = default;

  /// A fresh log with `latency`, time origin and last input t0_s, no open
  /// time yet. Unchanged on failure.
  Status configure(const ValveLatency<Scalar>& latency, double t0_s = 0.0) {
    ValveTimer<Scalar> timer;
    const Status s = timer.configure(latency, t0_s);
    if (s != Status::kOk) return s;
    timer_ = timer;
    t_s_ = t0_s;
    open_s_ = Scalar(0);
    return Status::kOk;
  }

  /// kNonFinite, kOutOfRange (valve_timer.hpp's time range) or kOutOfOrder
  /// unless t_s is finite, in range and >= the last input time.
  Status check_time(double t_s) const {
    const Status ts = ValveTimer<Scalar>::check_time(t_s);
    if (ts != Status::kOk) return ts;
    if (t_s < t_s_) return Status::kOutOfOrder;
    return Status::kOk;
  }

  /// Logs a valve command (true = open) at t_s (checked), which becomes the
  /// last input time. Unchanged on failure.
  Status command(double t_s, bool open) {
    const Status s0 = check_time(t_s);
    if (s0 != Status::kOk) return s0;
    const Status s = timer_.command(t_s, open);
    if (s == Status::kOk) t_s_ = t_s;
    return s;
  }

  /// Cumulative open time at t_s (checked); changes nothing, so an estimator
  /// can validate its own step before advance().
  Status open_time_at(double t_s, Scalar& open_s) const {
    const Status s = check_time(t_s);
    if (s != Status::kOk) return s;
    return timer_.open_time_s(t_s, open_s);
  }

  /// Commits an update at t_s with open_s = open_time_at(t_s).
  void advance(double t_s, Scalar open_s) {
    t_s_ = t_s;
    open_s_ = open_s;
  }

  /// open_time_at() and advance() in one, for estimators whose state is the
  /// open time alone (paper eq. (7)). Unchanged on failure.
  Status update(double t_s) {
    Scalar open_s;
    const Status s = open_time_at(t_s, open_s);
    if (s != Status::kOk) return s;
    advance(t_s, open_s);
    return Status::kOk;
  }

  /// Last input time and Delta t at the last update.
  double time_s() const { return t_s_; }
  Scalar open_time_s() const { return open_s_; }
  /// Whether liquid passes at the last input time.
  bool flowing() const { return timer_.flowing(t_s_); }
  const ValveTimer<Scalar>& timer() const { return timer_; }

 private:
  ValveTimer<Scalar> timer_{};
  double t_s_ = 0.0;
  Scalar open_s_ = Scalar(0);
};

}  // namespace pvcoat::payload
