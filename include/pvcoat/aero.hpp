// pvcoat/aero.hpp — ground effect: model, compensation, calibration.
#pragma once
#include "pvcoat/aero/thrust_compensation.hpp"
