// pvcoat/payload.hpp — tank, nozzle flow, mass-depletion estimators, nozzle
// layouts and the flight side's spray footprint model.
#pragma once
#include "pvcoat/payload/blowdown_fit.hpp"
#include "pvcoat/payload/blowdown_mass_estimator.hpp"
#include "pvcoat/payload/blowdown_model.hpp"
#include "pvcoat/payload/constant_flow_mass_estimator.hpp"
#include "pvcoat/payload/mass_policy.hpp"
#include "pvcoat/payload/nozzle_layout.hpp"
#include "pvcoat/payload/spray_footprint.hpp"
#include "pvcoat/payload/tank_spec.hpp"
#include "pvcoat/payload/thrust_corrected_mass_estimator.hpp"
#include "pvcoat/payload/time_base.hpp"
#include "pvcoat/payload/valve_clock.hpp"
#include "pvcoat/payload/valve_timer.hpp"
