// `wxroute route`: solve one route with its error bar.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>

#include "api/json.h"
#include "api/route_api.h"
#include "api/route_convert.h"
#include "api/timestamps.h"
#include "client/cli_common.h"
#include "client/commands.h"
#include "client/ensemble_output.h"
#include "client/route_output.h"
#include "client/server_client.h"
#include "core/common/data_dir.h"
#include "core/common/time_utc.h"
#include "core/polar/polar_io.h"
#include "core/router/local_data_resolver.h"
#include "core/router/router.h"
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
  std::string ladder;     // empty: the estimator's default ladder
  std::string estimator;  // empty: least_squares, or gci3 with --lattice paper
  std::string lattice = "converging";
  std::string time_interp = "linear";
  std::string arcs;         // empty: hull, or paper with --lattice paper
  std::string arc_weather;  // empty: trapezoid, or start with --lattice paper
  bool no_waves = false, no_currents = false;
  bool hold_weather = false;
  double beat_angle_deg = 0, run_angle_deg = 0;  // 0: the polar's own
  int threads = 1;
  int64_t max_arcs = kDefaultMaxArcs;
  std::string format = "table";
  std::string server = "localhost:50051";
  std::string token;
  std::string geojson_out, gpx_out, csv_out;
  std::vector<std::string> via;  // LAT,LON each, in order
  bool ensemble = false;
  std::string members;  // N,M,...: the ensemble members to solve (default all)
  double perf_fraction = 0.05;
  std::optional<double> isochrone_hours;
};

std::shared_ptr<RouteArgs> AddRouteCommand(CLI::App& app) {
  auto a = std::make_shared<RouteArgs>();
  CLI::App* c = app.add_subcommand("route", "Solve the minimum-time route with its error bar");
  a->command = c;
  c->add_flag("--local", a->local, "Solve in this process instead of asking the server");
  c->add_option("--server", a->server, "wxroute-server gRPC address")->capture_default_str();
  c->add_option("--token", a->token, "Bearer token, when the server needs one");
  c->add_option("--from", a->from, "Start LAT,LON in decimal degrees")->required();
  c->add_option("--to", a->to, "Finish LAT,LON in decimal degrees")->required();
  c->add_option("--via", a->via,
                "A point LAT,LON to sail through on the way (repeat for several, in order; at "
                "most 16)")
      ->allow_extra_args(false);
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
  c->add_option("--ladder", a->ladder,
                "Coarser grids as ratios of d_n (default 1.25,1.5,1.75,2 for least_squares, "
                "1.5,2 for gci3)");
  c->add_option("--estimator", a->estimator,
                "Error-bar estimator: least_squares (Eca & Hoekstra over 4+ grids, the default) "
                "or gci3 (Celik's three-grid GCI, the default with --lattice paper)");
  c->add_option("--lattice", a->lattice,
                "converging (positions and headings refine together, docs/lattice.md) or paper "
                "(the paper's lattice, single-heading arcs and three-grid GCI)")
      ->capture_default_str();
  c->add_option("--time-interp", a->time_interp, "Weather in time: linear or nearest")
      ->capture_default_str()
      ->check(CLI::IsMember({"linear", "nearest"}));
  c->add_option("--arcs", a->arcs,
                "Time along an arc: hull (tack or gybe within the arc where faster) or paper "
                "(one heading per arc, the paper's method)")
      ->capture_default_str()
      ->check(CLI::IsMember({"hull", "paper"}));
  c->add_option("--arc-weather", a->arc_weather,
                "Weather along an arc: trapezoid (at both ends, second order; the default) or "
                "start (at its start node only, the paper's; the default with --lattice paper)")
      ->check(CLI::IsMember({"trapezoid", "start"}));
  c->add_flag("--no-waves", a->no_waves, "Ignore wave height");
  c->add_flag("--no-currents", a->no_currents, "Ignore currents");
  c->add_flag("--hold-weather", a->hold_weather,
              "Keep the weather's last time step beyond the end of the data (to route on one "
              "analysis on purpose); the answer says from when and for how many hours");
  c->add_option("--beat-angle", a->beat_angle_deg,
                "Beat angle in degrees (20-90) for every TWS, in place of the polar's: nothing "
                "closer to the wind is sailed (default: the polar's own)");
  c->add_option("--run-angle", a->run_angle_deg,
                "Run angle in degrees (90-180, above the beat angle) for every TWS, in place of "
                "the polar's (default: the polar's own)");
  c->add_flag("--ensemble", a->ensemble,
              "Solve the route on every member of an ensemble dataset (--weather): member times "
              "with error bars, arrival distribution, corridor and the uncertainty budget "
              "(docs/ensembles.md)");
  c->add_option("--members", a->members,
                "With --ensemble: the member numbers to solve, N,M,... (default: all, at most "
                "100)");
  c->add_option("--perf-fraction", a->perf_fraction,
                "With --ensemble: the budget's performance term solves the control at P x (1 -+ "
                "F), F from 0 to 0.5 (0 leaves it out)")
      ->capture_default_str();
  c->add_option("--isochrones", a->isochrone_hours,
                "A line of the places reached every this many hours (above 0, at most 1000), "
                "in the json output");
  c->add_option("--threads", a->threads, "Threads within one solve (1-64)")->capture_default_str();
  c->add_option("--max-arcs", a->max_arcs, "Arc budget per grid")->capture_default_str();
  c->add_option("--format", a->format,
                "Output: table, json, geojson, gpx or csv (hourly); table, json or geojson with "
                "--ensemble")
      ->capture_default_str()
      ->check(CLI::IsMember({"table", "json", "geojson", "gpx", "csv"}));
  c->add_option("--geojson", a->geojson_out, "Also write the route as GeoJSON to this file");
  c->add_option("--gpx", a->gpx_out, "Also write the route as GPX to this file");
  c->add_option("--csv", a->csv_out, "Also write the hourly table as CSV to this file");
  return a;
}

namespace {

// The one wire request of `wxroute route`, for the server and for --local alike: the options
// as they are (the API layer checks and bounds them), a polar file inline as a table.
StatusOr<v1::SolveRouteRequest> BuildRequest(const RouteArgs& a) {
  v1::SolveRouteRequest out;
  auto point = [](const std::string& text, const char* what, v1::LatLon* to) -> Status {
    auto p = ParseLatLon(text, what);
    if (!p.ok()) return p.status();
    to->set_lat(p->lat_deg);
    to->set_lon(p->lon_deg);
    return absl::OkStatus();
  };
  if (Status s = point(a.from, "--from", out.mutable_start()); !s.ok()) return s;
  if (Status s = point(a.to, "--to", out.mutable_finish()); !s.ok()) return s;
  for (const std::string& v : a.via) {
    if (Status s = point(v, "--via", out.add_via()); !s.ok()) return s;
  }
  auto depart = ParseUtcHours(a.depart);
  if (!depart.ok()) return depart.status();
  *out.mutable_departure() = api::ToTimestamp(*depart);
  if (a.threads < 1 || a.threads > 64) {
    return InvalidArgument("--threads %d is not allowed; use 1 to 64 threads within one solve",
                           a.threads);
  }
  // 0 on the wire is the default; on the command line it is a mistake.
  if (!(a.dn_nm > 0)) {
    return InvalidArgument("--dn %g is not allowed: the grid spacing must be a number > 0 nm",
                           a.dn_nm);
  }
  if (!(a.perf > 0)) {
    return InvalidArgument(
        "--perf %g is not allowed: the performance scale must be a number above 0 (1: the "
        "polar as it is)",
        a.perf);
  }
  out.set_dn_nm(a.dn_nm);
  out.set_performance_scale(a.perf);
  out.set_dataset_id(a.weather);
  std::error_code ec;
  if (std::filesystem::is_regular_file(a.polar, ec)) {
    auto polar = ReadPolarFile(a.polar);
    if (!polar.ok()) return polar.status();
    v1::PolarTable* t = out.mutable_polar_table();
    t->set_name(polar->name());
    for (double v : polar->twa_deg()) t->add_twa_deg(v);
    for (double v : polar->tws_kn()) t->add_tws_kn(v);
    for (double v : polar->speed_kn()) t->add_speeds_kn(v);
  } else {
    out.set_polar_id(a.polar);
  }
  v1::ErrorBarOptions* bars = out.mutable_error_bars();
  bars->set_disabled(a.no_error_bars);
  bars->set_estimator(a.estimator);
  if (!a.ladder.empty()) {
    auto ladder = ParseNumberList(a.ladder, "--ladder");
    if (!ladder.ok()) return ladder.status();
    for (double r : *ladder) bars->add_ladder_ratios(r);
  }
  v1::RouteOptions* o = out.mutable_options();
  o->set_lattice(a.lattice);
  if (a.half_width_nm) o->set_half_width_nm(*a.half_width_nm);
  o->set_time_interpolation(a.time_interp == "nearest" ? v1::TIME_INTERPOLATION_NEAREST
                                                       : v1::TIME_INTERPOLATION_LINEAR);
  o->set_land_resolution(a.land == "none" ? std::string("off") : a.land);
  o->set_no_waves(a.no_waves);
  o->set_no_currents(a.no_currents);
  o->set_max_snap_nm(a.max_snap_nm);
  if (!a.arcs.empty()) {
    o->set_arc_model(a.arcs == "paper" ? v1::ARC_MODEL_PAPER : v1::ARC_MODEL_HULL);
  }
  o->set_arc_weather(a.arc_weather);
  o->set_hold_weather(a.hold_weather);
  o->set_beat_angle_deg(a.beat_angle_deg);
  o->set_run_angle_deg(a.run_angle_deg);
  if (a.isochrone_hours) out.mutable_isochrones()->set_every_hours(*a.isochrone_hours);
  return out;
}

// The server routes on its own datasets only.
Status CheckServedWeather(const RouteArgs& a) {
  std::error_code ec;
  if (!IsGeneratedWeatherSpec(a.weather) && std::filesystem::exists(a.weather, ec)) {
    return InvalidArgument(
        "--weather %s is a local file: the server routes on its own datasets (see `wxroute "
        "datasets`); use --local for local files",
        a.weather);
  }
  return absl::OkStatus();
}

// The API layer over the data directory, as --local solves (`threads` within one solve).
struct LocalApi {
  LocalApi(const RouteArgs& a, int threads)
      : resolver(a.data_dir.empty() ? DefaultDataDir() : a.data_dir),
        api(resolver, router, api::RequestLimits{.max_arcs_per_grid = a.max_arcs}, threads) {}
  LocalDataResolver resolver;
  Router router;
  api::RouteApi api;
};

// `wxroute route --ensemble`: every member of the dataset, on the server or here.
int RunEnsembleRoute(const RouteArgs& a, const v1::SolveRouteRequest& route) {
  const std::string cmd = "route";
  if (a.format != "table" && a.format != "json" && a.format != "geojson") {
    return ReportError(cmd, InvalidArgument("--format %s is not available with --ensemble; use "
                                            "table, json or geojson",
                                            a.format));
  }
  if (!a.gpx_out.empty() || !a.csv_out.empty()) {
    return ReportError(cmd, InvalidArgument("--gpx and --csv are not available with --ensemble; "
                                            "use --geojson for the members' routes"));
  }
  v1::SolveEnsembleRequest message;
  *message.mutable_route() = route;
  if (!a.members.empty()) {
    auto list = ParseNumberList(a.members, "--members");
    if (!list.ok()) return ReportError(cmd, list.status());
    for (double v : *list) {
      if (v != std::floor(v) || v < 0 || v > 999) {
        return ReportError(cmd, InvalidArgument("--members %s: %g is not a member number; use "
                                                "whole numbers 0 (the control) to 999",
                                                a.members, v));
      }
      message.add_members(int(v));
    }
  }
  message.set_performance_fraction(a.perf_fraction);
  v1::SolveEnsembleResponse response;
  std::string polar_name;
  if (a.local) {
    LocalApi local(a, 1);  // each member on one thread, --threads members side by side
    api::RunFacts facts;
    if (Status s = local.api.SolveEnsemble(message, a.threads, &response, &facts); !s.ok()) {
      return ReportError(cmd, s);
    }
    polar_name = facts.polar_name;
  } else {
    if (Status s = CheckServedWeather(a); !s.ok()) return ReportError(cmd, s);
    ServerClient client(a.server, a.token);
    auto answer = client.SolveEnsemble(message);
    if (!answer.ok()) return ReportError(cmd, answer.status());
    response = *std::move(answer);
    polar_name = response.provenance().polar_id();
  }
  if (!a.geojson_out.empty()) {
    std::ofstream f(a.geojson_out);
    f << EnsembleToGeoJson(response).dump(1) << "\n";
    if (!f) {
      return ReportError(cmd, InvalidArgument("cannot write geojson to \"%s\"", a.geojson_out));
    }
  }
  if (a.format == "json") {
    std::cout << api::ProtoToJson(response) << "\n";
  } else if (a.format == "geojson") {
    std::cout << EnsembleToGeoJson(response).dump(1) << "\n";
  } else {
    std::cout << EnsembleToTable(response, polar_name);
  }
  return response.arrival().arrived() > 0 ? kExitOk : kExitNoRoute;
}

// The route in the format asked for, and the files asked for.
int PrintRoute(const RouteArgs& a, const v1::SolveRouteResponse& response,
               const RouteResult& result, const RouteContext& context) {
  const std::string cmd = "route";
  for (const auto& [path, kind] : {std::pair{&a.geojson_out, "geojson"},
                                   std::pair{&a.gpx_out, "gpx"}, std::pair{&a.csv_out, "csv"}}) {
    if (path->empty()) continue;
    std::ofstream f(*path);
    if (std::string(kind) == "geojson") f << RouteResultToGeoJson(result, context).dump(1) << "\n";
    if (std::string(kind) == "gpx") f << RouteResultToGpx(result, context);
    if (std::string(kind) == "csv") f << RouteResultToCsv(result);
    if (!f) return ReportError(cmd, InvalidArgument("cannot write %s to \"%s\"", kind, *path));
  }
  if (a.format == "json") {
    std::cout << api::ProtoToJson(response) << "\n";
  } else if (a.format == "geojson") {
    std::cout << RouteResultToGeoJson(result, context).dump(1) << "\n";
  } else if (a.format == "gpx") {
    std::cout << RouteResultToGpx(result, context);
  } else if (a.format == "csv") {
    std::cout << RouteResultToCsv(result);
  } else {
    std::cout << RouteResultToTable(result, context);
  }
  if (!result.route.reachable) {
    if (a.format != "table") {
      if (result.no_route) {
        std::cerr << "wxroute route: " << result.no_route->message << "\n";
      } else {
        std::cerr << "wxroute route: no route: the finish cannot be reached ("
                  << result.route.stats.infeasible.land << " arcs across land, "
                  << result.route.stats.infeasible.no_speed << " without speed, "
                  << result.route.stats.infeasible.no_data << " without weather data)\n";
      }
    }
    return kExitNoRoute;
  }
  return kExitOk;
}

}  // namespace

int RunRoute(const RouteArgs& a) {
  const std::string cmd = "route";
  auto request = BuildRequest(a);
  if (!request.ok()) return ReportError(cmd, request.status());
  if (a.ensemble) return RunEnsembleRoute(a, *request);
  v1::SolveRouteResponse response;
  RouteResult result;
  RouteContext context{a.polar, a.weather, a.perf};
  if (a.local) {
    LocalApi local(a, a.threads);
    api::RunFacts facts;
    if (Status s = local.api.SolveRoute(*request, nullptr, &response, &facts, &result); !s.ok()) {
      return ReportError(cmd, s);
    }
    context = {facts.polar_name, facts.weather_description, a.perf};
  } else {
    if (Status s = CheckServedWeather(a); !s.ok()) return ReportError(cmd, s);
    ServerClient client(a.server, a.token);
    auto answer = client.SolveRoute(*request);
    if (!answer.ok()) return ReportError(cmd, answer.status());
    response = *std::move(answer);
    result = api::RouteResultFromProto(response);
    context = {response.provenance().polar_id(), response.provenance().dataset_id(), a.perf};
    if (a.format == "table")
      std::cout << "Run          " << response.run_id() << " on " << a.server << "\n";
  }
  return PrintRoute(a, response, result, context);
}

}  // namespace wxroute::cli
