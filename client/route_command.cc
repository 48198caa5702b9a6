// `wxroute route`: solve one route with its error bar.
#include <iostream>

#include "client/cli_common.h"
#include "client/commands.h"
#include "client/route_output.h"
#include "core/common/data_dir.h"
#include "core/common/time_utc.h"
#include "core/polar/polar_catalog.h"
#include "core/router/router.h"
#include "core/weather/dataset.h"
#include "core/weather/weather_spec.h"

namespace wxroute::cli {

struct RouteArgs {
  CLI::App* command = nullptr;
  bool local = false;
  std::string from, to, depart, polar = "boeck-v2", weather = "synthetic:seed=1";
  std::string data_dir;
  std::string land = "i";
  double max_snap_nm = 10;
  double dn_nm = 10;
  double perf = 1.0;
  std::optional<double> half_width_nm;
  bool no_error_bars = false;
  std::string ladder = "1.5,2";
  std::string time_interp = "linear";
  bool no_waves = false, no_currents = false;
  int threads = 1;
  int64_t max_arcs = kDefaultMaxArcs;
  std::string format = "table";
};

std::shared_ptr<RouteArgs> AddRouteCommand(CLI::App& app) {
  auto a = std::make_shared<RouteArgs>();
  CLI::App* c = app.add_subcommand("route", "Solve the minimum-time route with its error bar");
  a->command = c;
  c->add_flag("--local", a->local,
              "Solve in this process (this build always does; a later build talks to "
              "wxroute-server by default)");
  c->add_option("--from", a->from, "Start LAT,LON in decimal degrees")->required();
  c->add_option("--to", a->to, "Finish LAT,LON in decimal degrees")->required();
  c->add_option("--depart", a->depart, "Departure time, ISO-8601 UTC (2000-07-01T00:00Z)")
      ->required();
  c->add_option("--dn", a->dn_nm, "Grid spacing d_n in nautical miles (> 0)")
      ->capture_default_str();
  c->add_option("--perf", a->perf, "Performance scale P applied to the polar (> 0)")
      ->capture_default_str();
  c->add_option("--polar", a->polar,
                "Polar id (see `wxroute polars`) or file (grid CSV family or Expedition)")
      ->capture_default_str();
  c->add_option("--weather", a->weather,
                "Dataset id (see `wxroute datasets`), a manifest (.json), weather files "
                "(GRIB or NetCDF, comma-separated), uniform:tws=KN,twd=DEG[,hs=M][,cu=KN,cv=KN] "
                "or synthetic:seed=N[,step=H][,res=DEG][,days=D]")
      ->capture_default_str();
  c->add_option("--data-dir", a->data_dir, "Data directory (default: the built-in one)");
  c->add_option("--land", a->land,
                "Land avoidance with GSHHG coastlines: c, l, i (default), h, f, or off")
      ->capture_default_str();
  c->add_option("--max-snap", a->max_snap_nm,
                "A start or finish on land moves to the nearest sea within this many nm")
      ->capture_default_str();
  c->add_option("--half-width", a->half_width_nm,
                "Half-width of the grid across the track in nm (default: as wide as the "
                "route is long)");
  c->add_flag("--no-error-bars", a->no_error_bars, "Solve the fine grid only");
  c->add_option("--ladder", a->ladder, "Coarser grids as ratios of d_n")->capture_default_str();
  c->add_option("--time-interp", a->time_interp, "Weather in time: linear or nearest")
      ->capture_default_str()
      ->check(CLI::IsMember({"linear", "nearest"}));
  c->add_flag("--no-waves", a->no_waves, "Ignore wave height");
  c->add_flag("--no-currents", a->no_currents, "Ignore currents");
  c->add_option("--threads", a->threads, "Threads within one solve (1-64)")->capture_default_str();
  c->add_option("--max-arcs", a->max_arcs, "Arc budget per grid")->capture_default_str();
  c->add_option("--format", a->format, "Output: table or json")
      ->capture_default_str()
      ->check(CLI::IsMember({"table", "json"}));
  return a;
}

int RunRoute(const RouteArgs& a) {
  const std::string cmd = "route";
  RouteRequest request;
  auto from = ParseLatLon(a.from, "--from");
  if (!from.ok()) return ReportError(cmd, from.status());
  auto to = ParseLatLon(a.to, "--to");
  if (!to.ok()) return ReportError(cmd, to.status());
  auto depart = ParseUtcHours(a.depart);
  if (!depart.ok()) return ReportError(cmd, depart.status());
  request.start = *from;
  request.finish = *to;
  request.departure_hours = *depart;
  request.dn_nm = a.dn_nm;
  request.half_width_nm = a.half_width_nm;
  request.solve.performance_scale = a.perf;
  request.solve.time_interpolation =
      a.time_interp == "nearest" ? TimeInterpolation::kNearest : TimeInterpolation::kLinear;
  request.solve.use_waves = !a.no_waves;
  request.solve.use_currents = !a.no_currents;
  request.solve.threads = a.threads;
  request.error_bars = !a.no_error_bars;
  request.max_arcs = a.max_arcs;
  request.max_snap_nm = a.max_snap_nm;
  if (a.land == "off" || a.land == "none") {
    request.land.reset();
  } else {
    auto resolution = ParseCoastResolution(a.land);
    if (!resolution.ok()) return ReportError(cmd, resolution.status());
    request.land = *resolution;
  }
  auto ladder = ParseNumberList(a.ladder, "--ladder");
  if (!ladder.ok()) return ReportError(cmd, ladder.status());
  request.ladder_ratios = *ladder;

  const std::string data_dir = a.data_dir.empty() ? DefaultDataDir() : a.data_dir;
  auto polar = LoadPolar(a.polar, data_dir);
  if (!polar.ok()) return ReportError(cmd, polar.status());
  Router router;
  auto region = router.Region(request);
  if (!region.ok()) return ReportError(cmd, region.status());
  std::shared_ptr<const WeatherSource> weather;
  if (IsGeneratedWeatherSpec(a.weather)) {
    auto generated = MakeWeatherFromSpec(a.weather, *region, request.departure_hours);
    if (!generated.ok()) return ReportError(cmd, generated.status());
    weather = *generated;
  } else {
    auto dataset = LoadDataset(a.weather, data_dir);
    if (!dataset.ok()) return ReportError(cmd, dataset.status());
    weather = (*dataset)->weather();
  }

  auto result = router.Solve(request, *polar, *weather);
  if (!result.ok()) return ReportError(cmd, result.status());
  const RouteContext context{polar->name(), weather->Describe(), a.perf};
  if (a.format == "json") {
    std::cout << RouteResultToJson(*result, context).dump(2) << "\n";
  } else {
    std::cout << RouteResultToTable(*result, context);
  }
  if (!result->route.reachable) {
    if (a.format == "json") {
      std::cerr << "wxroute route: no route: the finish cannot be reached ("
                << result->route.stats.infeasible.no_speed << " arcs without speed, "
                << result->route.stats.infeasible.no_data << " without weather data)\n";
    }
    return kExitNoRoute;
  }
  return kExitOk;
}

}  // namespace wxroute::cli
