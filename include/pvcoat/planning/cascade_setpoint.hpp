// pvcoat/planning/cascade_setpoint.hpp — a coverage sample as the position
// loop's setpoint (control::PositionSetpoint, the Setpoint of
// control::Cascade): position, velocity and acceleration feed-forward, yaw.
// The valve state stays with the caller, who sends it to the valve driver.
#pragma once

#include "pvcoat/control/position_controller.hpp"
#include "pvcoat/planning/coverage_path.hpp"

namespace pvcoat::planning {

template <typename Scalar>
inline control::PositionSetpoint<Scalar> to_position_setpoint(const CoverageSample<Scalar>& s) {
  control::PositionSetpoint<Scalar> sp;
  sp.p_w = s.p_w;
  sp.v_w = s.v_w;
  sp.a_w = s.a_w;
  sp.yaw_rad = s.yaw_rad;
  sp.yaw_rate_rad_s = s.yaw_rate_rad_s;
  return sp;
}

}  // namespace pvcoat::planning
