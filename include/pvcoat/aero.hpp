// pvcoat/aero.hpp — ground effect: model, compensation, calibration.
#pragma once
#include "pvcoat/aero/ground_effect.hpp"
#include "pvcoat/aero/ground_effect_compensation.hpp"
#include "pvcoat/aero/rho_fit.hpp"
#include "pvcoat/aero/thrust_compensation.hpp"
