// pvcoat/planning/fleet.hpp — how many panels one vehicle keeps coated, from
// a plan's own duration and liquid: the arithmetic of the paper's conclusion
// (Sec. VI: about 3 min per panel, about 40 % up-time over daylight, a
// coating that lasts about 8 years -> on the order of 10^5 panels per UAV).
//
// Time one panel costs the vehicle (s):
//   T = T_plan + T_transit + n_loads T_refill + (T_plan + T_transit) / T_battery * T_swap,
//   n_loads = V_panel / V_tank (a fraction: refills are shared between panels),
// the battery swapped every T_battery of flight. Over one recoat interval of
// Y years the vehicle works D daylight hours a day at up-time u (weather,
// maintenance, charging beyond the swaps), so it keeps
//   N = 365.25 Y D 3600 u / T                                           (F1)
// panels coated, coating N / (365.25 Y) a day.
#pragma once

#include "pvcoat/core/finite.hpp"
#include "pvcoat/core/status.hpp"

namespace pvcoat::planning {

template <typename Scalar>
struct FleetOptions {
  Scalar transit_s = Scalar(30);            // from one panel to the next, per panel
  Scalar refill_s = Scalar(60);             // refill and re-pressurise one tank load
  Scalar battery_flight_s = Scalar(900);    // flight per battery (the paper's 5000 mAh 3S: ~15 min)
  Scalar battery_swap_s = Scalar(120);
  Scalar daylight_h_per_day = Scalar(10);   // yearly mean of usable daylight
  Scalar uptime_fraction = Scalar(0.4);     // paper Sec. VI
  Scalar recoat_interval_years = Scalar(8); // paper Sec. VI

  Status validate() const {
    const Scalar v[] = {transit_s, refill_s, battery_flight_s, battery_swap_s, daylight_h_per_day,
                        uptime_fraction, recoat_interval_years};
    for (Scalar x : v) {
      if (!is_finite(x)) return Status::kNonFinite;
    }
    if (transit_s < Scalar(0) || refill_s < Scalar(0) || !(battery_flight_s > Scalar(0)) ||
        battery_swap_s < Scalar(0) || !within(daylight_h_per_day, Scalar(0), Scalar(24)) ||
        !(daylight_h_per_day > Scalar(0)) || !(uptime_fraction > Scalar(0)) || !(uptime_fraction <= Scalar(1)) ||
        !(recoat_interval_years > Scalar(0)) || !(recoat_interval_years <= Scalar(100))) {
      return Status::kInvalidParameter;
    }
    return Status::kOk;
  }
};

template <typename Scalar>
struct FleetEstimate {
  Scalar time_per_panel_s = Scalar(0);  // T
  Scalar panels_per_day = Scalar(0);
  Scalar panels_per_vehicle = Scalar(0);  // N of (F1)
};

/// (F1) for a plan of `plan_duration_s` that releases `liquid_per_panel_m3`
/// from a tank load of `tank_liquid_m3`. kNonFinite; kInvalidParameter for a
/// non-positive duration or tank load, negative liquid, or bad options.
/// `out` is written only on kOk.
template <typename Scalar>
Status fleet_estimate(Scalar plan_duration_s, Scalar liquid_per_panel_m3, Scalar tank_liquid_m3,
                      const FleetOptions<Scalar>& opt, FleetEstimate<Scalar>& out) {
  if (!is_finite(plan_duration_s) || !is_finite(liquid_per_panel_m3) || !is_finite(tank_liquid_m3)) {
    return Status::kNonFinite;
  }
  const Status s = opt.validate();
  if (s != Status::kOk) return s;
  if (!(plan_duration_s > Scalar(0)) || liquid_per_panel_m3 < Scalar(0) || !(tank_liquid_m3 > Scalar(0))) {
    return Status::kInvalidParameter;
  }
  const Scalar flight = plan_duration_s + opt.transit_s;
  FleetEstimate<Scalar> e;
  e.time_per_panel_s = flight + opt.refill_s * liquid_per_panel_m3 / tank_liquid_m3 +
                       flight / opt.battery_flight_s * opt.battery_swap_s;
  const Scalar days = Scalar(365.25) * opt.recoat_interval_years;
  const Scalar work_s_per_day = opt.daylight_h_per_day * Scalar(3600) * opt.uptime_fraction;
  e.panels_per_day = work_s_per_day / e.time_per_panel_s;
  e.panels_per_vehicle = days * e.panels_per_day;
  out = e;
  return Status::kOk;
}

}  // namespace pvcoat::planning
