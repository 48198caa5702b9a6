// Shorelines for drawing: the loaded GSHHG pieces of a Coastline as point lists.
#pragma once

#include <vector>

#include "core/land/coastline.h"

namespace wxroute {

struct ShorelinePiece {
  int level = 1;  // GSHHG level: 1 land, 2 lake, 3 island in a lake, 4 pond
  // True for a closed polygon (an island inside one bin, or a bin that is land throughout);
  // false for a piece of a larger polygon that runs from one bin side to another.
  bool closed = false;
  std::vector<LatLon> points;  // longitudes in [-180, 180) unless the piece crosses 180
};

// The pieces with at least one vertex inside `box` (unwrapped longitudes as BoundingBox), of
// level <= max_level, each thinned so that consecutive points are at least `min_step_deg` apart
// (0 keeps every vertex). Longitudes of a piece are continuous (a piece across the antimeridian
// keeps going past 180 rather than jumping). Pure.
std::vector<ShorelinePiece> ShorelinePieces(const Coastline& coast, const BoundingBox& box,
                                            int max_level = 2, double min_step_deg = 0);

}  // namespace wxroute
