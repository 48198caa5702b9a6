// How the CLI prints an ensemble route (`wxroute route --ensemble`, docs/ensembles.md): the
// members' times and error bars, the arrival distribution and the uncertainty budget as a table
// for people or GeoJSON (each member's route and the corridor); `--format json` is the API's
// SolveEnsembleResponse (api::ProtoToJson). A local solve answers the API's message too, so
// both print alike.
#pragma once

#include <string>

#include "nlohmann/json.hpp"
#include "wxroute/v1/routing.pb.h"

namespace wxroute::cli {

std::string EnsembleToTable(const v1::SolveEnsembleResponse& response,
                            const std::string& polar_name);
// A FeatureCollection: the corridor as a Polygon, each arrived member's route as a LineString
// with its number, label and voyage time.
nlohmann::json EnsembleToGeoJson(const v1::SolveEnsembleResponse& response);

}  // namespace wxroute::cli
