// pvcoat/sim.hpp — the simulated world: plant, effects, multi-rate loop.
#pragma once
#include "pvcoat/sim/mocap.hpp"
#include "pvcoat/sim/ground_effect_calibration.hpp"
#include "pvcoat/sim/multirotor_ground_effect.hpp"
#include "pvcoat/sim/plant.hpp"
#include "pvcoat/sim/random.hpp"
#include "pvcoat/sim/rate_divider.hpp"
#include "pvcoat/sim/wind.hpp"
#include "pvcoat/sim/tank_plant.hpp"
