// How the CLI prints routes: GeoJSON and a table for people, GPX and CSV (its JSON is the API's
// SolveRouteResponse, printed by api::ProtoToJson).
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

// A FeatureCollection: the path as a LineString (the route's summary in its properties), the
// waypoints as Points with their detail. (`--format json` prints the API's SolveRouteResponse,
// api/json.h.)
nlohmann::json RouteResultToGeoJson(const RouteResult& result, const RouteContext& context);
// GPX 1.1: a route (rtept) and a track (trkpt) with times; TWS, TWA, STW, SOG in extensions.
// Every point where a leg starts also carries the leg's second heading in the extensions
// wxroute:heading2_deg, twa2_deg, stw2_kn and share1 (the share of the leg's time on
// heading_deg; 1 with heading2 = heading on a single heading), and a leg that tacks or gybes
// says so in the point's <desc>: "tack: 62% on 045 deg, 38% on 135 deg" (TackText).
std::string RouteResultToGpx(const RouteResult& result, const RouteContext& context);
// The hourly table along the route: position and conditions interpolated between waypoints,
// columns time_utc,lat,lon,heading_deg,cog_deg,sog_kn,stw_kn,tws_kn,twd_deg,twa_deg,hs_m,
// current_kn,heading2_deg,twa2_deg,stw2_kn,share1 (the leg under way's second heading, as in
// the GPX; empty where the server did not send it).
std::string RouteResultToCsv(const RouteResult& result);
// "tack: P% on HHH deg, Q% on HHH deg" for a leg that mixes two headings (share1 strictly
// between 0 and 1 - kSingleHeadingShare), headings rounded to whole degrees in [0, 360);
// "" for a single heading or missing values.
inline constexpr double kSingleHeadingShare = 0.005;
std::string TackText(const Waypoint& leg);

std::string GciToTable(const GciAnalysis& gci);
std::string RouteResultToTable(const RouteResult& result, const RouteContext& context);

}  // namespace wxroute::cli
