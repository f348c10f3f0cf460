// pvcoat/geometry.hpp — planes, convex polygons, disc/polygon overlap, and the
// Panel / PanelArray surfaces that aero, perception, planning and sim share.
#pragma once
#include "pvcoat/geometry/convex_hull.hpp"
#include "pvcoat/geometry/convex_polygon.hpp"
#include "pvcoat/geometry/disc_polygon_overlap.hpp"
#include "pvcoat/geometry/panel.hpp"
#include "pvcoat/geometry/panel_array.hpp"
#include "pvcoat/geometry/plane.hpp"
#include "pvcoat/geometry/surface.hpp"
