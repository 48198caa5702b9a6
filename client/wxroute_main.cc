// wxroute: the command-line client. Parsing and dispatch only; the work is in the commands.
#include <iostream>

#include "CLI/CLI.hpp"
#include "client/cli_common.h"
#include "client/commands.h"

int main(int argc, char** argv) {
  using namespace wxroute::cli;
  CLI::App app{"wxroute: marine weather routing with numerical error bars", "wxroute"};
  app.require_subcommand(1);
  app.set_version_flag("--version", WXROUTE_VERSION);
  auto route = AddRouteCommand(app);
  auto gci = AddGciCommand(app);
  auto polar = AddPolarCommands(app);
  auto weather = AddWeatherCommands(app);
  auto runs = AddRunsCommands(app);
  auto study = AddStudyCommands(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return kExitBadInput;
  }
  try {
    if (app.got_subcommand("route")) return RunRoute(*route);
    if (app.got_subcommand("gci")) return RunGci(*gci);
    if (PolarCommandParsed(*polar)) return RunPolar(*polar);
    if (WeatherCommandParsed(*weather)) return RunWeather(*weather);
    if (RunsCommandParsed(*runs)) return RunRuns(*runs);
    if (StudyCommandParsed(*study)) return RunStudy(*study);
  } catch (const std::exception& e) {
    std::cerr << "wxroute: internal error: " << e.what() << "\n";
    return kExitInternal;
  }
  return kExitBadInput;
}
