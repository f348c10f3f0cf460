// pvcoat/control.hpp — position, attitude and rate controllers and the cascade.
#pragma once
#include "pvcoat/control/attitude_controller.hpp"
#include "pvcoat/control/cascade.hpp"
#include "pvcoat/control/position_controller.hpp"
#include "pvcoat/control/rate_controller.hpp"
