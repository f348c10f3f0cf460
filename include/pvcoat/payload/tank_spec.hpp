// pvcoat/payload/tank_spec.hpp — what the user knows about the dispersion
// system: container, fill, pump pressure, liquid, and the vehicle's dry mass.
//
// Defaults are the paper's system (Sec. II-B): a 250 ml container filled with
// 150 ml of liquid of density 1.0 g/cm^3, pressurised to 240 kPa (gauge, i.e.
// above ambient); take-off mass 1.56 kg including the liquid (Sec. II-A), so the
// vehicle with the empty dispersion system weighs 1.56 - 0.15 = 1.41 kg.
#pragma once

#include <cmath>

#include "pvcoat/core/status.hpp"

namespace pvcoat::payload {

/// A liquid volume is never negative: a tank cannot give more liquid than it
/// holds, so no estimate of the mass falls below the dry mass.
template <typename Scalar>
constexpr Scalar held_liquid_m3(Scalar liquid_m3) {
  return liquid_m3 > Scalar(0) ? liquid_m3 : Scalar(0);
}

template <typename Scalar>
struct TankSpec {
  Scalar container_volume_m3 = Scalar(250e-6);
  Scalar initial_liquid_m3 = Scalar(150e-6);
  /// Pressure above ambient after pumping (Schrader valve, paper Sec. II-B).
  Scalar initial_gauge_pressure_pa = Scalar(240e3);
  /// ICAO standard atmosphere at sea level.
  Scalar ambient_pressure_pa = Scalar(101325);
  Scalar fluid_density_kg_m3 = Scalar(1000);
  /// Vehicle incl. the empty dispersion system (150 g of it, paper Sec. II-B).
  Scalar dry_mass_kg = Scalar(1.41);

  Scalar initial_liquid_mass_kg() const { return fluid_density_kg_m3 * initial_liquid_m3; }
  /// m_0 of paper eq. (7).
  Scalar initial_mass_kg() const { return dry_mass_kg + initial_liquid_mass_kg(); }
  Scalar initial_gas_m3() const { return container_volume_m3 - initial_liquid_m3; }
  /// Total mass holding `liquid_m3` of liquid (clamped: >= the dry mass).
  Scalar mass_with_liquid_kg(Scalar liquid_m3) const {
    return dry_mass_kg + fluid_density_kg_m3 * held_liquid_m3(liquid_m3);
  }

  Status validate() const {
    if (!std::isfinite(container_volume_m3) || !std::isfinite(initial_liquid_m3) ||
        !std::isfinite(initial_gauge_pressure_pa) || !std::isfinite(ambient_pressure_pa) ||
        !std::isfinite(fluid_density_kg_m3) || !std::isfinite(dry_mass_kg)) {
      return Status::kNonFinite;
    }
    // A tank needs gas above the liquid to push it out, and overpressure to do so.
    if (!(container_volume_m3 > Scalar(0)) || !(initial_liquid_m3 >= Scalar(0)) ||
        !(initial_liquid_m3 < container_volume_m3) || !(initial_gauge_pressure_pa >= Scalar(0)) ||
        !(ambient_pressure_pa > Scalar(0)) || !(fluid_density_kg_m3 > Scalar(0)) ||
        !(dry_mass_kg > Scalar(0))) {
      return Status::kInvalidParameter;
    }
    // Physical ranges: a container of 1e-7 to 1 m^3 (0.1 ml to 1000 l), liquids from 10 to
    // 2e4 kg/m^3 (every liquid; mercury is 1.35e4), ambient pressure from 100 Pa
    // to 10 MPa and up to 10 MPa of overpressure, a dry mass of 1 g to 1 t (the
    // vehicle range, model/quadrotor_params.hpp). Within them every derived
    // quantity is finite in float (mass <= 2.1e4 kg, p0 u0 / p_amb <= 2e5 m^3);
    // positivity alone let a 1.8e308 m^3 container give an infinite mass, and a
    // denormal one a NaN open time (blowdown_model.hpp).
    if (!(container_volume_m3 >= Scalar(1e-7)) || !(container_volume_m3 <= Scalar(1)) || !(fluid_density_kg_m3 >= Scalar(10)) ||
        !(fluid_density_kg_m3 <= Scalar(2e4)) || !(ambient_pressure_pa >= Scalar(100)) ||
        !(ambient_pressure_pa <= Scalar(1e7)) || !(initial_gauge_pressure_pa <= Scalar(1e7)) ||
        !(dry_mass_kg >= Scalar(1e-3)) || !(dry_mass_kg <= Scalar(1e3))) {
      return Status::kInvalidParameter;
    }
    return Status::kOk;
  }
};

}  // namespace pvcoat::payload
