// The wxroute commands. Each Add*Command registers a subcommand; Run* executes it after
// parsing and returns the process exit code (see cli_common.h).
#pragma once

#include <memory>
#include <string>

#include "CLI/CLI.hpp"

namespace wxroute::cli {

struct RouteArgs;
struct GciArgs;
struct PolarArgs;
struct WeatherArgs;
struct RunsArgs;
struct StudyArgs;

// Registers `route`; the returned state is filled in by CLI11 and read by RunRoute.
std::shared_ptr<RouteArgs> AddRouteCommand(CLI::App& app);
int RunRoute(const RouteArgs& args);

std::shared_ptr<GciArgs> AddGciCommand(CLI::App& app);
int RunGci(const GciArgs& args);

// `polar lint`, `polar show` and `polars`.
std::shared_ptr<PolarArgs> AddPolarCommands(CLI::App& app);
bool PolarCommandParsed(const PolarArgs& args);
int RunPolar(const PolarArgs& args);

// `datasets` and `weather synth`.
std::shared_ptr<WeatherArgs> AddWeatherCommands(CLI::App& app);
bool WeatherCommandParsed(const WeatherArgs& args);
int RunWeather(const WeatherArgs& args);

// `runs list` and `runs show ID` (through the server).
std::shared_ptr<RunsArgs> AddRunsCommands(CLI::App& app);
bool RunsCommandParsed(const RunsArgs& args);
int RunRuns(const RunsArgs& args);

// `study`, `study resume ID`, `study show ID`.
std::shared_ptr<StudyArgs> AddStudyCommands(CLI::App& app);
bool StudyCommandParsed(const StudyArgs& args);
int RunStudy(const StudyArgs& args);

}  // namespace wxroute::cli
