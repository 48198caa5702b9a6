// Shared pieces of the CLI's commands: exit codes, status reporting, argument parsing.
#pragma once

#include <string>
#include <vector>

#include "core/common/status.h"
#include "core/geodesy/great_circle.h"

namespace wxroute::cli {

// Exit codes of every wxroute command.
inline constexpr int kExitOk = 0;
inline constexpr int kExitInternal = 1;
inline constexpr int kExitBadInput = 2;
inline constexpr int kExitNoRoute = 3;
inline constexpr int kExitCancelled = 130;

// Prints "wxroute <command>: <message>" to stderr and returns the exit code for the status.
int ReportError(const std::string& command, const Status& status);

// "LAT,LON" in decimal degrees.
StatusOr<LatLon> ParseLatLon(const std::string& text, const char* what);

// "V1,V2,..." numbers.
StatusOr<std::vector<double>> ParseNumberList(const std::string& text, const char* what);

}  // namespace wxroute::cli
