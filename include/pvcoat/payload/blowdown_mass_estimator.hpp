// pvcoat/payload/blowdown_mass_estimator.hpp — mass from the blowdown model
// (payload/blowdown_model.hpp) driven by the valve event log: the flow falls
// with the tank pressure as the gas expands into the volume the liquid leaves,
// where the paper's eq. (7) keeps it at its initial value.
//
// The tank state changes only while liquid flows, so the model is advanced by
// the increment of cumulative open time between updates (ValveTimer). The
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
                   const ValveLatency<Scalar>& latency = {}, Scalar t0_s = Scalar(0)) {
    BlowdownModel<Scalar> model;
    Status s = model.configure(tank, params);
    if (s != Status::kOk) return s;
    ValveTimer<Scalar> timer;
    s = timer.configure(latency, t0_s);
    if (s != Status::kOk) return s;
    model_ = model;
    timer_ = timer;
    x_ = model_.initial_state();
    t_s_ = t0_s;
    open_s_ = Scalar(0);
    return Status::kOk;
  }

  /// Valve command (true = open) at t_s >= the last input time.
  Status command_valve(Scalar t_s, bool open) {
    if (!std::isfinite(t_s)) return Status::kNonFinite;
    if (t_s < t_s_) return Status::kOutOfOrder;
    const Status s = timer_.command(t_s, open);
    if (s == Status::kOk) t_s_ = t_s;
    return s;
  }

  /// Brings the tank state to time t_s >= the last input time.
  Status update(Scalar t_s) {
    if (!std::isfinite(t_s)) return Status::kNonFinite;
    if (t_s < t_s_) return Status::kOutOfOrder;
    Scalar open_s;
    const Status s = timer_.open_time_s(t_s, open_s);
    if (s != Status::kOk) return s;
    const State x = model_.advance(x_, open_s - open_s_);
    if (!std::isfinite(x.gas_m3) || !std::isfinite(x.pressure_pa)) return Status::kNonFinite;
    x_ = x;
    open_s_ = open_s;
    t_s_ = t_s;
    return Status::kOk;
  }

  Scalar mass_kg() const {
    return model_.tank().dry_mass_kg + model_.tank().fluid_density_kg_m3 * model_.liquid_m3(x_);
  }
  Scalar remaining_liquid_m3() const { return model_.liquid_m3(x_); }
  bool empty() const { return model_.empty(x_); }
  Scalar gauge_pressure_pa() const { return model_.gauge_pressure_pa(x_); }
  /// Flow and jet force the model predicts if the valve is (or were) open now.
  Scalar flow_m3_s() const { return model_.flow_m3_s(x_); }
  Scalar jet_force_n() const { return model_.jet_force_n(x_); }
  bool flowing() const { return timer_.flowing(t_s_) && !model_.exhausted(x_); }
  Scalar open_time_s() const { return open_s_; }
  Scalar time_s() const { return t_s_; }
  const State& gas_state() const { return x_; }
  const BlowdownModel<Scalar>& model() const { return model_; }
  const ValveTimer<Scalar>& valve() const { return timer_; }

 private:
  BlowdownModel<Scalar> model_{};
  ValveTimer<Scalar> timer_{};
  State x_{};
  Scalar t_s_ = Scalar(0);
  Scalar open_s_ = Scalar(0);
};

static_assert(is_mass_policy_v<BlowdownMassEstimator<float>, float>,
              "BlowdownMassEstimator must provide S mass_kg() const");
static_assert(is_mass_policy_v<BlowdownMassEstimator<double>, double>,
              "BlowdownMassEstimator must provide S mass_kg() const");

}  // namespace pvcoat::payload
