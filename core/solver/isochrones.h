// Isochrones: the places the earliest-arrival field reaches at given times after departure.
#pragma once

#include <vector>

#include "core/geodesy/great_circle.h"
#include "core/grid/route_grid.h"

namespace wxroute {

struct Isochrone {
  double hours = 0;            // after departure
  std::vector<LatLon> points;  // one per lattice column that reaches it, in column order
};

// Traces a line every `every_hours` (> 0) after departure, up to the latest finite label, from
// the n x m earliest-arrival labels of a solve on `grid` (epoch hours, +inf where not reached;
// SolverScratch::earliest). In each column (node j of every rank) the line crosses between the
// last rank reached before the time and the first reached at or after it, interpolated
// linearly in time between the two nodes (from the start for the first rank). At most
// `max_lines` lines. Pure; longitudes in [-180, 180).
std::vector<Isochrone> TraceIsochrones(const RouteGrid& grid, const std::vector<double>& earliest,
                                       double departure_hours, double every_hours,
                                       int max_lines = 200);

}  // namespace wxroute
