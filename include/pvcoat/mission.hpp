// pvcoat/mission.hpp — the flight stage manager (pure state machine).
#pragma once
#include "pvcoat/mission/stage_manager.hpp"
