// `wxroute datasets` and `wxroute weather synth`.
#include <cmath>
#include <iostream>

#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "client/cli_common.h"
#include "client/commands.h"
#include "client/server_client.h"
#include "core/common/data_dir.h"
#include "core/common/time_utc.h"
#include "core/weather/dataset.h"
#include "core/weather/netcdf_writer.h"
#include "core/weather/synthetic_weather.h"
#include "google/protobuf/util/time_util.h"

namespace wxroute::cli {

struct WeatherArgs {
  CLI::App* datasets = nullptr;
  bool local = false;
  std::string server = "localhost:50051", token;
  CLI::App* synth = nullptr;
  std::string data_dir;
  std::string id;  // datasets: one dataset to describe, else all
  // synth
  std::string region, from, to, step = "6h", out;
  double resolution_deg = 0.5;
  uint64_t seed = 1;
  bool no_waves = false, no_currents = false;
};

std::shared_ptr<WeatherArgs> AddWeatherCommands(CLI::App& app) {
  auto a = std::make_shared<WeatherArgs>();
  a->datasets = app.add_subcommand(
      "datasets", "List weather datasets with their variables, grids and coverage");
  a->datasets->add_option("dataset", a->id, "Only this dataset id, manifest or file");
  a->datasets->add_option("--data-dir", a->data_dir, "Data directory (default: the built-in one)");
  a->datasets->add_flag("--local", a->local,
                        "Read the local data directory instead of asking the server");
  a->datasets->add_option("--server", a->server, "wxroute-server gRPC address")
      ->capture_default_str();
  a->datasets->add_option("--token", a->token, "Bearer token, when the server needs one");
  CLI::App* weather = app.add_subcommand("weather", "Weather tools");
  weather->require_subcommand(1);
  a->synth = weather->add_subcommand(
      "synth", "Write the seeded synthetic field (wind, waves, currents) as a CF NetCDF file");
  a->synth
      ->add_option("--region", a->region, "LAT0,LON0,LAT1,LON1 (south-west and north-east corners)")
      ->required();
  a->synth->add_option("--from", a->from, "First time, ISO-8601 UTC")->required();
  a->synth->add_option("--to", a->to, "Last time, ISO-8601 UTC")->required();
  a->synth->add_option("--step", a->step, "Time step, e.g. 3h, 6h, 30m")->capture_default_str();
  a->synth->add_option("--res", a->resolution_deg, "Grid spacing in degrees")
      ->capture_default_str();
  a->synth->add_option("--seed", a->seed, "Seed")->capture_default_str();
  a->synth->add_flag("--no-waves", a->no_waves, "Leave out waves");
  a->synth->add_flag("--no-currents", a->no_currents, "Leave out currents");
  a->synth->add_option("-o,--out", a->out, "Output NetCDF file")->required();
  return a;
}

bool WeatherCommandParsed(const WeatherArgs& a) {
  return a.datasets->parsed() || a.synth->parsed();
}

namespace {

StatusOr<double> ParseStepHours(const std::string& text) {
  double v = 0;
  char unit = 0;
  if (std::sscanf(text.c_str(), "%lf%c", &v, &unit) != 2 || !(v > 0) ||
      (unit != 'h' && unit != 'm') || text.find_first_of("hm") != text.size() - 1) {
    return InvalidArgument(
        "--step '%s' is not allowed; use a positive number of hours or "
        "minutes such as 6h, 3h or 30m",
        text);
  }
  return unit == 'h' ? v : v / 60.0;
}

std::string GridText(const LatLonGrid& g) {
  const double lat_end = g.lat0_deg + g.dlat_deg * (g.nlat - 1);
  const double lon_end = g.lon0_deg + g.dlon_deg * (g.nlon - 1);
  return absl::StrFormat("%d x %d, %.3g x %.3g deg, lat %.2f..%.2f, lon %.2f..%.2f%s", g.nlat,
                         g.nlon, std::fabs(g.dlat_deg), g.dlon_deg, std::min(g.lat0_deg, lat_end),
                         std::max(g.lat0_deg, lat_end), g.lon0_deg, lon_end,
                         g.IsGlobal() ? " (global)" : "");
}

void Describe(const Dataset& d) {
  const DatasetManifest& m = d.manifest();
  std::cout << absl::StrFormat("%s: %s\n", m.id, m.description);
  std::cout << absl::StrFormat("  licence: %s\n", m.licence);
  if (!m.attribution.empty()) std::cout << absl::StrFormat("  attribution: %s\n", m.attribution);
  for (const FieldSummary& f : d.Summaries()) {
    std::cout << absl::StrFormat(
        "  %-8s %s\n           %d step%s %s to %s%s\n", f.kind, GridText(f.grid), f.steps,
        f.steps == 1 ? "" : "s", FormatUtcHours(f.begin_hours), FormatUtcHours(f.end_hours),
        f.step_hours > 0 ? absl::StrFormat(" every %g h", f.step_hours) : std::string());
  }
  for (const DatasetFile& f : d.files()) {
    std::cout << absl::StrFormat("  file %s (%s; %s) sha256 %s\n", f.path, f.format,
                                 absl::StrJoin(f.fields, ", "), f.sha256);
    for (const VariableChoice& c : f.choices) {
      std::cout << absl::StrFormat("       uses: %s <- %s (%s)\n", c.role, c.variable, c.reason);
    }
    for (const std::string& note : f.notes) std::cout << "       note: " << note << "\n";
  }
  std::cout << absl::StrFormat("  memory: %.1f MB\n", d.MemoryBytes() / 1e6);
}

int DatasetsFromServer(const WeatherArgs& a) {
  ServerClient client(a.server, a.token);
  client.set_deadline_seconds(60);
  auto list = client.ListDatasets();
  if (!list.ok()) return ReportError("datasets", list.status());
  for (const v1::DatasetInfo& d : list->datasets()) {
    if (!a.id.empty() && d.id() != a.id) continue;
    std::cout << absl::StrFormat("%s: %s\n  licence: %s\n", d.id(), d.description(), d.licence());
    if (!d.attribution().empty()) std::cout << "  attribution: " << d.attribution() << "\n";
    for (const v1::FieldInfo& f : d.fields()) {
      std::cout << absl::StrFormat(
          "  %-8s %d x %d, lat %.2f..%.2f, lon %.2f..%.2f\n           %d step%s %s to %s%s\n",
          f.kind(), f.nlat(), f.nlon(), f.lat_min(), f.lat_max(), f.lon_min(), f.lon_max(),
          f.steps(), f.steps() == 1 ? "" : "s",
          FormatUtcHours(
              double(google::protobuf::util::TimeUtil::TimestampToMilliseconds(f.begin())) / 3.6e6),
          FormatUtcHours(
              double(google::protobuf::util::TimeUtil::TimestampToMilliseconds(f.end())) / 3.6e6),
          f.step_hours() > 0 ? absl::StrFormat(" every %g h", f.step_hours()) : std::string());
    }
    for (const std::string& h : d.sha256()) std::cout << "  file sha256 " << h << "\n";
    for (const std::string& c : d.variable_choices()) std::cout << "  uses " << c << "\n";
  }
  return kExitOk;
}

int Datasets(const WeatherArgs& a) {
  if (!a.local) return DatasetsFromServer(a);
  const std::string dir = a.data_dir.empty() ? DefaultDataDir() : a.data_dir;
  if (!a.id.empty()) {
    auto d = LoadDataset(a.id, dir);
    if (!d.ok()) return ReportError("datasets", d.status());
    Describe(**d);
    return kExitOk;
  }
  auto manifests = ListDatasetManifests(dir);
  if (!manifests.ok()) return ReportError("datasets", manifests.status());
  if (manifests->empty()) {
    return ReportError("datasets", absl::NotFoundError(
                                       absl::StrFormat("no dataset manifests in %s/weather", dir)));
  }
  int rc = kExitOk;
  for (const auto& [manifest, path] : *manifests) {
    auto d = Dataset::FromManifest(path);
    if (!d.ok()) {
      rc = ReportError("datasets", d.status());
      continue;
    }
    Describe(**d);
  }
  return rc;
}

int Synth(const WeatherArgs& a) {
  const std::string cmd = "weather synth";
  auto corners = ParseNumberList(a.region, "--region");
  if (!corners.ok()) return ReportError(cmd, corners.status());
  if (corners->size() != 4) {
    return ReportError(cmd, InvalidArgument("--region needs LAT0,LON0,LAT1,LON1 (4 numbers)"));
  }
  auto from = ParseUtcHours(a.from);
  if (!from.ok()) return ReportError(cmd, from.status());
  auto to = ParseUtcHours(a.to);
  if (!to.ok()) return ReportError(cmd, to.status());
  auto step = ParseStepHours(a.step);
  if (!step.ok()) return ReportError(cmd, step.status());
  SyntheticWeatherSpec spec;
  spec.seed = a.seed;
  const auto& c = *corners;
  double lon1 = c[3];
  if (lon1 < c[1]) lon1 += 360;  // a region across the antimeridian
  spec.region = {std::min(c[0], c[2]), std::max(c[0], c[2]), c[1], lon1};
  spec.begin_hours = *from;
  spec.end_hours = *to;
  spec.step_hours = *step;
  spec.resolution_deg = a.resolution_deg;
  spec.waves = !a.no_waves;
  spec.currents = !a.no_currents;
  auto fields = MakeSyntheticFields(spec);
  if (!fields.ok()) return ReportError(cmd, fields.status());
  const Status written =
      WriteNetcdfWeather(a.out, *fields, DescribeSyntheticSpec(spec),
                         absl::StrFormat("wxroute %s weather synth", WXROUTE_VERSION));
  if (!written.ok()) return ReportError(cmd, written);
  const LatLonGrid& g = fields->wind->grid();
  std::cout << absl::StrFormat("wrote %s: %s, %d steps from %s to %s\n", a.out, GridText(g),
                               fields->wind->times_hours().size(), FormatUtcHours(*from),
                               FormatUtcHours(fields->wind->times_hours().back()));
  return kExitOk;
}

}  // namespace

int RunWeather(const WeatherArgs& a) {
  if (a.synth->parsed()) return Synth(a);
  return Datasets(a);
}

}  // namespace wxroute::cli
