// pvcoat/payload/blowdown_mass_estimator.hpp — mass from the blowdown model
// (payload/blowdown_model.hpp) driven by the valve event log: the flow falls
// with the tank pressure as the gas expands into the volume the liquid leaves,
// where the paper's eq. (7) keeps it at its initial value.
//
// The tank state changes only while liquid flows, so the model is advanced by
// the increment of cumulative open time between updates (ValveClock). The
// isothermal advance is a closed form, so the result does not depend on how
// the pulses fall between updates; the polytropic RK4 one does to O(h^4).
//
// Satisfies the MassPolicy concept (payload/mass_policy.hpp). TimePolicy
// (payload/time_base.hpp): SecondsTime (double s, default) or MicrosecondTime
// (std::int64_t us, no double in a float build).
#pragma once

#include <cmath>

#include "pvcoat/core/status.hpp"
#include "pvcoat/payload/blowdown_model.hpp"
#include "pvcoat/payload/mass_policy.hpp"
#include "pvcoat/payload/tank_spec.hpp"
#include "pvcoat/payload/time_base.hpp"
#include "pvcoat/payload/valve_clock.hpp"
#include "pvcoat/payload/valve_timer.hpp"

namespace pvcoat::payload {

template <typename Scalar, typename TimePolicy = SecondsTime>
class BlowdownMassEstimator {
 public:
  using Clock = ValveClock<Scalar, TimePolicy>;
  using Point = typename Clock::Point;
  using State = GasState<Scalar>;

  BlowdownMassEstimator() { configure(TankSpec<Scalar>{}, BlowdownParams<Scalar>{}); }

  /// Adopts the tank, the (identified) blowdown parameters and the valve
  /// latency; restarts full at t0. Unchanged on failure.
  Status configure(const TankSpec<Scalar>& tank, const BlowdownParams<Scalar>& params,
                   const ValveLatency<Scalar>& latency = {}, Point t0 = Point(0)) {
    BlowdownModel<Scalar> model;
    Status s = model.configure(tank, params);
    if (s != Status::kOk) return s;
    Clock clock;
    s = clock.configure(latency, t0);
    if (s != Status::kOk) return s;
    model_ = model;
    clock_ = clock;
    x_ = model_.initial_state();
    return Status::kOk;
  }

  /// Valve command (true = open) at t >= the last input time.
  Status command_valve(Point t, bool open) { return clock_.command(t, open); }

  /// Brings the tank state to time t >= the last input time.
  Status update(Point t) {
    typename Clock::Duration open;
    const Status s = clock_.open_time_at(t, open);
    if (s != Status::kOk) return s;
    const State x = model_.advance(x_, clock_.open_seconds_since(open));
    if (!std::isfinite(x.gas_m3) || !std::isfinite(x.pressure_pa)) return Status::kNonFinite;
    x_ = x;
    clock_.advance(t, open);
    return Status::kOk;
  }

  /// The tank refilled at t (>= the last input time) to liquid_m3 in
  /// (0, the TankSpec's fill], pumped to the gas the spec's fill holds: the
  /// state (B2) gives for that liquid, so a full refill is the spec's fill at
  /// its pump pressure (a partial fill pumped to the full pressure lies on
  /// another blowdown curve: another TankSpec, configure()). The valve's log
  /// is kept and its open time so far counts as spent before the refill.
  /// The clock's Status for a bad time, kNonFinite / kOutOfRange for the
  /// volume, kNotInitialized while the valve passes liquid at t (the liquid
  /// in the line would be counted from the new fill). Unchanged on failure.
  Status refill(Point t, Scalar liquid_m3) {
    typename Clock::Duration open;
    const Status s = clock_.open_time_at(t, open);
    if (s != Status::kOk) return s;
    if (!std::isfinite(liquid_m3)) return Status::kNonFinite;
    if (!(liquid_m3 > Scalar(0)) || !(liquid_m3 <= model_.tank().initial_liquid_m3)) return Status::kOutOfRange;
    if (clock_.timer().flowing(t)) return Status::kNotInitialized;
    x_ = model_.state_at_liquid(liquid_m3);
    clock_.advance(t, open);
    return Status::kOk;
  }

  /// A floating-point time for integer stamps (MicrosecondTime) is refused
  /// at compile time, not truncated (time_base.hpp).
  template <typename T, if_float_for_integer_time_t<T, Point> = 0>
  Status command_valve(T, bool) = delete;
  template <typename T, if_float_for_integer_time_t<T, Point> = 0>
  Status update(T) = delete;
  template <typename T, if_float_for_integer_time_t<T, Point> = 0>
  Status refill(T, Scalar) = delete;

  Scalar mass_kg() const { return model_.tank().mass_with_liquid_kg(model_.liquid_m3(x_)); }
  Scalar remaining_liquid_m3() const { return model_.liquid_m3(x_); }
  bool empty() const { return model_.empty(x_); }
  Scalar gauge_pressure_pa() const { return model_.gauge_pressure_pa(x_); }
  /// Flow and jet force the model predicts if the valve is (or were) open now.
  Scalar flow_m3_s() const { return model_.flow_m3_s(x_); }
  Scalar jet_force_n() const { return model_.jet_force_n(x_); }
  bool flowing() const { return clock_.flowing() && !model_.exhausted(x_); }
  Scalar open_time_s() const { return clock_.open_time_s(); }
  Point time() const { return clock_.time(); }
  template <typename P = TimePolicy, if_seconds_time_t<P> = 0>
  double time_s() const {
    return clock_.time();
  }
  const State& gas_state() const { return x_; }
  const BlowdownModel<Scalar>& model() const { return model_; }
  const ValveTimer<Scalar, TimePolicy>& valve() const { return clock_.timer(); }

 private:
  BlowdownModel<Scalar> model_{};
  Clock clock_{};
  State x_{};
};

static_assert(is_mass_policy_template_v<BlowdownMassEstimator>,
              "BlowdownMassEstimator must provide S mass_kg() const");

}  // namespace pvcoat::payload
