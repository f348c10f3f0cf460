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
// Satisfies the MassPolicy concept (payload/mass_policy.hpp).
#pragma once

#include <cmath>

#include "pvcoat/core/status.hpp"
#include "pvcoat/payload/blowdown_model.hpp"
#include "pvcoat/payload/mass_policy.hpp"
#include "pvcoat/payload/tank_spec.hpp"
#include "pvcoat/payload/valve_clock.hpp"
#include "pvcoat/payload/valve_timer.hpp"

namespace pvcoat::payload {

template <typename Scalar>
class BlowdownMassEstimator {
 public:
  using State = GasState<Scalar>;

  BlowdownMassEstimator() { configure(TankSpec<Scalar>{}, BlowdownParams<Scalar>{}); }

  /// Adopts the tank, the (identified) blowdown parameters and the valve
  /// latency; restarts full at t0_s. Unchanged on failure.
  Status configure(const TankSpec<Scalar>& tank, const BlowdownParams<Scalar>& params,
                   const ValveLatency<Scalar>& latency = {}, double t0_s = 0.0) {
    BlowdownModel<Scalar> model;
    Status s = model.configure(tank, params);
    if (s != Status::kOk) return s;
    ValveClock<Scalar> clock;
    s = clock.configure(latency, t0_s);
    if (s != Status::kOk) return s;
    model_ = model;
    clock_ = clock;
    x_ = model_.initial_state();
    return Status::kOk;
  }

  /// Valve command (true = open) at t_s >= the last input time.
  Status command_valve(double t_s, bool open) { return clock_.command(t_s, open); }

  /// Brings the tank state to time t_s >= the last input time.
  Status update(double t_s) {
    Scalar open_s;
    const Status s = clock_.open_time_at(t_s, open_s);
    if (s != Status::kOk) return s;
    const State x = model_.advance(x_, open_s - clock_.open_time_s());
    if (!std::isfinite(x.gas_m3) || !std::isfinite(x.pressure_pa)) return Status::kNonFinite;
    x_ = x;
    clock_.advance(t_s, open_s);
    return Status::kOk;
  }

  Scalar mass_kg() const { return model_.tank().mass_with_liquid_kg(model_.liquid_m3(x_)); }
  Scalar remaining_liquid_m3() const { return model_.liquid_m3(x_); }
  bool empty() const { return model_.empty(x_); }
  Scalar gauge_pressure_pa() const { return model_.gauge_pressure_pa(x_); }
  /// Flow and jet force the model predicts if the valve is (or were) open now.
  Scalar flow_m3_s() const { return model_.flow_m3_s(x_); }
  Scalar jet_force_n() const { return model_.jet_force_n(x_); }
  bool flowing() const { return clock_.flowing() && !model_.exhausted(x_); }
  Scalar open_time_s() const { return clock_.open_time_s(); }
  double time_s() const { return clock_.time_s(); }
  const State& gas_state() const { return x_; }
  const BlowdownModel<Scalar>& model() const { return model_; }
  const ValveTimer<Scalar>& valve() const { return clock_.timer(); }

 private:
  BlowdownModel<Scalar> model_{};
  ValveClock<Scalar> clock_{};
  State x_{};
};

static_assert(is_mass_policy_template_v<BlowdownMassEstimator>,
              "BlowdownMassEstimator must provide S mass_kg() const");

}  // namespace pvcoat::payload
