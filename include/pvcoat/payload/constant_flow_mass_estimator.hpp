// pvcoat/payload/constant_flow_mass_estimator.hpp — the paper's mass model:
//   m = m_0 - rho_fluid f Delta t_open                     paper eq. (7)
// with f measured once on the bench at the initial pressure and Delta t_open
// the cumulative valve open time (ValveTimer: exact event integration, valve
// latency). The estimate is clamped at the dry mass: the tank cannot give more
// liquid than it holds.
//
// Satisfies the MassPolicy concept (payload/mass_policy.hpp). TimePolicy
// (payload/time_base.hpp): SecondsTime (double s, default) or MicrosecondTime
// (std::int64_t us, no double in a float build).
//
// Its limit is the constant f. In the paper's sealed 250 ml tank the gas
// (100 ml at 240 kPa gauge) expands to 250 ml as the liquid leaves, so
// (isothermally) the driving pressure ends near 35 kPa and the flow, which
// goes with sqrt(dP), falls to about 38 % of its initial value: eq. (7)
// over-predicts the outflow more and more as the tank empties. The blowdown
// and thrust-corrected estimators follow the falling flow; what each costs in
// altitude while the liquid flows is printed by paper_experiments' E3
// ("while liquid flows" table, examples/paper/README.md).
#pragma once

#include <cmath>

#include "pvcoat/core/status.hpp"
#include "pvcoat/payload/mass_policy.hpp"
#include "pvcoat/payload/tank_spec.hpp"
#include "pvcoat/payload/time_base.hpp"
#include "pvcoat/payload/valve_clock.hpp"
#include "pvcoat/payload/valve_timer.hpp"

namespace pvcoat::payload {

/// Flow of the default nozzle (BlowdownParams) at the paper's 240 kPa:
/// Cd A sqrt(2 dP / rho) = 1.75e-7 m^2 * 21.9 m/s.
template <typename Scalar>
constexpr Scalar kDefaultFlowRateM3PerS = Scalar(3.84e-6);

template <typename Scalar, typename TimePolicy = SecondsTime>
class ConstantFlowMassEstimator {
 public:
  using Clock = ValveClock<Scalar, TimePolicy>;
  using Point = typename Clock::Point;

  ConstantFlowMassEstimator() { configure(TankSpec<Scalar>{}, kDefaultFlowRateM3PerS<Scalar>); }

  /// Adopts the tank, the bench-measured flow f (m^3/s, >= 0) and the valve
  /// latency, and restarts full at time t0. Unchanged on failure.
  Status configure(const TankSpec<Scalar>& tank, Scalar flow_rate_m3_s,
                   const ValveLatency<Scalar>& latency = {}, Point t0 = Point(0)) {
    Status s = tank.validate();
    if (s != Status::kOk) return s;
    if (!std::isfinite(flow_rate_m3_s) || !TimePolicy::finite(t0)) return Status::kNonFinite;
    if (!(flow_rate_m3_s >= Scalar(0))) return Status::kInvalidParameter;
    Clock clock;
    s = clock.configure(latency, t0);
    if (s != Status::kOk) return s;
    tank_ = tank;
    flow_m3_s_ = flow_rate_m3_s;
    clock_ = clock;
    fill_m3_ = tank.initial_liquid_m3;
    open_at_fill_s_ = Scalar(0);
    return Status::kOk;
  }

  /// Valve command (true = open) at t >= the last input time.
  Status command_valve(Point t, bool open) { return clock_.command(t, open); }

  /// Brings the estimate to time t >= the last input time.
  Status update(Point t) { return clock_.update(t); }

  /// The tank refilled at t (>= the last input time) to liquid_m3 in
  /// (0, the TankSpec's fill]: eq. (7) restarts from m_0 = the dry mass plus
  /// that liquid, counting the open time from t (the bench flow f assumes
  /// the pump pressure restored). The clock's Status for a bad time,
  /// kNonFinite / kOutOfRange for the volume, kNotInitialized while the valve
  /// passes liquid at t. Unchanged on failure.
  Status refill(Point t, Scalar liquid_m3) {
    typename Clock::Duration open;
    const Status s = clock_.open_time_at(t, open);
    if (s != Status::kOk) return s;
    if (!std::isfinite(liquid_m3)) return Status::kNonFinite;
    if (!(liquid_m3 > Scalar(0)) || !(liquid_m3 <= tank_.initial_liquid_m3)) return Status::kOutOfRange;
    if (clock_.timer().flowing(t)) return Status::kNotInitialized;
    clock_.advance(t, open);
    fill_m3_ = liquid_m3;
    open_at_fill_s_ = clock_.open_time_s();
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

  /// Paper eq. (7), clamped at the dry mass.
  Scalar mass_kg() const { return tank_.mass_with_liquid_kg(remaining_liquid_m3()); }
  Scalar remaining_liquid_m3() const { return held_liquid_m3(unclamped_liquid_m3()); }
  bool empty() const { return !(unclamped_liquid_m3() > Scalar(0)); }
  /// Delta t of eq. (7) at the last update.
  Scalar open_time_s() const { return clock_.open_time_s(); }
  Point time() const { return clock_.time(); }
  template <typename P = TimePolicy, if_seconds_time_t<P> = 0>
  double time_s() const {
    return clock_.time();
  }
  Scalar flow_rate_m3_s() const { return flow_m3_s_; }
  const TankSpec<Scalar>& tank() const { return tank_; }
  const ValveTimer<Scalar, TimePolicy>& valve() const { return clock_.timer(); }

 private:
  // Eq. (7) from the last fill: the open time since it.
  Scalar unclamped_liquid_m3() const {
    return fill_m3_ - flow_m3_s_ * (clock_.open_time_s() - open_at_fill_s_);
  }

  TankSpec<Scalar> tank_{};
  Scalar flow_m3_s_ = Scalar(0);
  Scalar fill_m3_ = Scalar(0), open_at_fill_s_ = Scalar(0);
  Clock clock_{};
};

static_assert(is_mass_policy_template_v<ConstantFlowMassEstimator>,
              "ConstantFlowMassEstimator must provide S mass_kg() const");

}  // namespace pvcoat::payload
