// pvcoat/planning.hpp — the coating flight over a panel: sweep spacing for a
// target CV, boustrophedon sweeps,
// trapezoidal time parametrisation, valve schedule, and the cascade setpoint.
#pragma once
#include "pvcoat/planning/cascade_setpoint.hpp"
#include "pvcoat/planning/coverage_path.hpp"
#include "pvcoat/planning/fleet.hpp"
#include "pvcoat/planning/liquid_budget.hpp"
#include "pvcoat/planning/sweep_spacing.hpp"
#include "pvcoat/planning/trapezoidal_profile.hpp"
