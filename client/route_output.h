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

std::string GciToTable(const GciAnalysis& gci);
std::string RouteResultToTable(const RouteResult& result, const RouteContext& context);

}  // namespace wxroute::cli
