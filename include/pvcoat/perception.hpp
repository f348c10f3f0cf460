// pvcoat/perception.hpp — the panel from depth: RANSAC plane fit, corner
// extraction (minimum-area rectangle), multi-view fusion, and the estimator
// that chains them per detection.
#pragma once
#include "pvcoat/perception/index_sampler.hpp"
#include "pvcoat/perception/min_area_rectangle.hpp"
#include "pvcoat/perception/panel_corners.hpp"
#include "pvcoat/perception/panel_estimator.hpp"
#include "pvcoat/perception/panel_fusion.hpp"
#include "pvcoat/perception/ransac_plane.hpp"
