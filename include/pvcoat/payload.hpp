// pvcoat/payload.hpp — tank, nozzle flow, mass-depletion estimators.
#pragma once
#include "pvcoat/payload/mass_policy.hpp"
