// How the CLI prints results: JSON with lowerCamelCase fields (the names the API uses) and a
// table for people.
#pragma once

#include <string>

#include "core/gci/gci.h"
#include "core/router/router.h"
#include "nlohmann/json.hpp"

namespace wxroute::cli {

// What the route was asked for, for the header of the output.
struct RouteContext {
  std::string polar_name;
  std::string weather;
  double performance_scale = 1.0;
};

nlohmann::json GciToJson(const GciAnalysis& gci);
nlohmann::json RouteResultToJson(const RouteResult& result, const RouteContext& context);

// A FeatureCollection: the path as a LineString, the waypoints as Points with their detail.
nlohmann::json RouteResultToGeoJson(const RouteResult& result, const RouteContext& context);
// GPX 1.1: a route (rtept) and a track (trkpt) with times; TWS, TWA, STW, SOG in extensions.
std::string RouteResultToGpx(const RouteResult& result, const RouteContext& context);
// The hourly table along the route: position and conditions interpolated between waypoints.
std::string RouteResultToCsv(const RouteResult& result);

std::string GciToTable(const GciAnalysis& gci);
std::string RouteResultToTable(const RouteResult& result, const RouteContext& context);

}  // namespace wxroute::cli
