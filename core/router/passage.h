// Departure and arrival legs: a polyline sailed with the polar and the weather, with the arc
// cost of the lattice (docs/land.md, "Departure and arrival legs").
#pragma once

#include <string_view>
#include <vector>

#include "core/geodesy/great_circle.h"
#include "core/polar/polar.h"
#include "core/solver/earliest_arrival.h"
#include "core/weather/weather.h"

namespace wxroute {

// "lattice", "departure_leg", "arrival_leg" (the API's names), and back (kLattice for any other
// text).
const char* PathPartName(PathPart part);
PathPart PathPartFromName(std::string_view name);

struct SailedLeg {
  bool feasible = false;  // every piece has weather and a positive speed over ground
  double hours = 0;
  double distance_nm = 0;
  // One per piece, at its start, describing the piece (the polyline's last point is not one).
  std::vector<Waypoint> waypoints;
};

// Sails points[0] -> points[1] -> ... from epoch hour t0, each stretch cut into equal pieces no
// longer than max_piece_nm; each piece is a great-circle arc sailed like a lattice arc
// (SolveOptions' arc model and arc weather: the convex hull or one heading, the weather at both
// ends or at the start). Waypoints get `part`.
SailedLeg SailPolyline(const std::vector<LatLon>& points, double t0, double max_piece_nm,
                       const Polar& polar, const WeatherSource& weather,
                       const SolveOptions& options, PathPart part);

// The last point of a route: position and time, the conditions there, the sailing fields NaN
// (as SolveOnGrid's finish).
Waypoint FinishWaypoint(const LatLon& p, double t, const WeatherSource& weather,
                        const SolveOptions& options, PathPart part);

}  // namespace wxroute
