// How the CLI prints an ensemble route (`wxroute route --ensemble`, docs/ensembles.md): the
// members' times and error bars, the arrival distribution and the uncertainty budget as a table
// for people, the API's JSON, or GeoJSON (each member's route and the corridor). A local solve
// is turned into the API's message first, so both print alike.
#pragma once

#include <string>

#include "nlohmann/json.hpp"
#include "wxroute/v1/routing.pb.h"

namespace wxroute::cli {

std::string EnsembleToTable(const v1::SolveEnsembleResponse& response,
                            const std::string& polar_name);
// The protobuf JSON mapping of the answer (lowerCamelCase, as the REST API).
std::string EnsembleToJson(const v1::SolveEnsembleResponse& response);
// A FeatureCollection: the corridor as a Polygon, each arrived member's route as a LineString
// with its number, label and voyage time.
nlohmann::json EnsembleToGeoJson(const v1::SolveEnsembleResponse& response);

}  // namespace wxroute::cli
