// pvcoat/interface.hpp — the boundary a flight stack crosses: frames
// (ENU/FLU <-> NED/FRD), normalised motor commands, the MSCKF's IMU state ->
// the cascade's body state.
#pragma once
#include "pvcoat/interface/imu_to_body.hpp"
#include "pvcoat/interface/motor_command.hpp"
#include "pvcoat/interface/ned_frd.hpp"
