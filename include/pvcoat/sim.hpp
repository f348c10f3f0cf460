// pvcoat/sim.hpp — the simulated world: plant, effects, multi-rate loop.
#pragma once
#include "pvcoat/sim/plant.hpp"
#include "pvcoat/sim/rate_divider.hpp"
#include "pvcoat/sim/tank_plant.hpp"
