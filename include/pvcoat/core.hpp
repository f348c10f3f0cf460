// pvcoat/core.hpp — scalar traits, Status/Result, finite checks, SO(3).
#pragma once
#include "pvcoat/core/finite.hpp"
#include "pvcoat/core/scalar.hpp"
#include "pvcoat/core/so3.hpp"
#include "pvcoat/core/status.hpp"
#include "pvcoat/core/types.hpp"
