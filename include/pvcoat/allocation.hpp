// pvcoat/allocation.hpp — the mixer with saturation priority.
#pragma once
#include "pvcoat/allocation/mixer.hpp"
