// pvcoat/pvcoat.hpp — umbrella header: everything a flight stack includes.
// The simulator (the world around the vehicle) is pvcoat/sim.hpp.
//
// Conventions (stated once here, repeated in each header that uses them):
// SI units; world frame z up, gravity (0, 0, -9.81); body x forward, y left,
// z up; rotors by default 0 front-right, 1 back-right, 2 back-left, 3
// front-left (another airframe, e.g. PX4's quad X: model/airframe.hpp); Eigen
// Hamilton quaternions with q_ab mapping frame-b vectors into frame a. To and
// from NED/FRD, normalised motor commands and the IMU frame: interface/.
#pragma once
#include "pvcoat/aero.hpp"
#include "pvcoat/allocation.hpp"
#include "pvcoat/control.hpp"
#include "pvcoat/core.hpp"
#include "pvcoat/estimation.hpp"
#include "pvcoat/geometry.hpp"
#include "pvcoat/interface.hpp"
#include "pvcoat/mission.hpp"
#include "pvcoat/model.hpp"
#include "pvcoat/payload.hpp"
#include "pvcoat/perception.hpp"
#include "pvcoat/planning.hpp"
