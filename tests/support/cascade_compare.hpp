// tests/support/cascade_compare.hpp — bit-for-bit comparison of two cascade
// outputs: twin controllers fed the same input must agree exactly.
#pragma once

#include "pvcoat/control/cascade.hpp"

namespace pvcoat::testing {

template <typename S>
bool bit_equal(const control::CascadeOutput<S>& a, const control::CascadeOutput<S>& b) {
  return a.omega_rad_s == b.omega_rad_s && a.force_n == b.force_n &&
         a.force_mixer_n == b.force_mixer_n && a.force_ratio == b.force_ratio &&
         a.thrust_n == b.thrust_n && a.torque_b == b.torque_b && a.omega_des_b == b.omega_des_b &&
         a.q_des_wb.coeffs() == b.q_des_wb.coeffs() && a.mass_kg == b.mass_kg &&
         a.mixer_saturation == b.mixer_saturation &&
         a.position_saturation == b.position_saturation && a.stages == b.stages &&
         a.compensation_status == b.compensation_status && a.mass_status == b.mass_status;
}

}  // namespace pvcoat::testing
