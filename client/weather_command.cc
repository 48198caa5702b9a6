// `wxroute datasets`, `wxroute weather synth` and `wxroute weather fetch`.
#include <unistd.h>

#include <cmath>
#include <fstream>
#include <iostream>
#include <sstream>

#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "api/timestamps.h"
#include "client/cli_common.h"
#include "client/commands.h"
#include "client/fetch/fetcher.h"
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
  // fetch
  CLI::App* fetch = nullptr;
  std::string model, run = "latest", steps = "0-120/3", vars = "wind", bbox, fetch_out, fetch_id;
  std::string url, inventory_url, filter_url, sources;
  int member = -1, probe_cycles = 8;
  bool grib_filter = false;
  fetch::HttpOptions http;
  bool progress_bar = true;
};

namespace {

void AddFetchCommand(CLI::App& weather, WeatherArgs& a) {
  a.fetch = weather.add_subcommand(
      "fetch",
      "Download a forecast run (NOAA GFS/GEFS, ECMWF open data) by byte range into a dataset "
      "(docs/forecast-download.md)");
  std::vector<std::string> models;
  for (const fetch::ModelInfo& m : fetch::KnownModels()) models.push_back(m.name);
  a.fetch->add_option("--model", a.model, "One of " + absl::StrJoin(models, ", "))->required();
  a.fetch->add_option("--run", a.run, "Run: 2017-09-06T18Z, or latest (probed)")
      ->capture_default_str();
  a.fetch->add_option("--probe-cycles", a.probe_cycles, "How many cycles back 'latest' looks")
      ->capture_default_str();
  a.fetch->add_option("--steps", a.steps, "Forecast steps in hours: 0-144/3, 0,3,6, ...")
      ->capture_default_str();
  a.fetch
      ->add_option("--vars", a.vars,
                   "Variables: wind (the 10 m pair), or NAME[@LEVEL] as the inventory names "
                   "them (UGRD@10 m above ground, 10u@sfc), comma-separated")
      ->capture_default_str();
  a.fetch->add_option("--member", a.member, "Ensemble member (0: control; gefs-*, ecmwf-ens)");
  a.fetch->add_option(
      "--bbox", a.bbox,
      "SOUTH,WEST,NORTH,EAST: keep only this box (cut with ecCodes after download)");
  a.fetch->add_flag("--grib-filter", a.grib_filter,
                    "Cut the --bbox on the server with NOAA's GRIB filter (whole files, NOMADS)");
  a.fetch
      ->add_option("--out", a.fetch_out,
                   "Weather folder to write into (DATA_DIR/weather makes it an id)")
      ->required();
  a.fetch->add_option("--id", a.fetch_id, "Dataset id (default MODEL-YYYYMMDDHH[-mNN])");
  a.fetch->add_option("--url", a.url, "Data URL template (overrides the model's)");
  a.fetch->add_option("--inventory-url", a.inventory_url, "Inventory URL template");
  a.fetch->add_option("--filter-url", a.filter_url, "GRIB filter URL template (for --bbox)");
  a.fetch->add_option("--sources", a.sources,
                      "JSON file of URL templates per model: {\"gfs-0p25\": {\"data\": ..., "
                      "\"inventory\": ..., \"filter\": ...}}");
  a.fetch->add_option("--retries", a.http.retries, "Further attempts after a transient failure")
      ->capture_default_str();
  a.fetch
      ->add_option("--backoff", a.http.backoff_seconds, "Seconds before the first retry (doubling)")
      ->capture_default_str();
  a.fetch
      ->add_option("--stall-timeout", a.http.stall_seconds,
                   "Seconds without data before a server counts as stopped")
      ->capture_default_str();
}

}  // namespace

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
  AddFetchCommand(*weather, *a);
  return a;
}

bool WeatherCommandParsed(const WeatherArgs& a) {
  return a.datasets->parsed() || a.synth->parsed() || a.fetch->parsed();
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

// "3 members: 0 (control), 1, 2": the numbers, with the labels that are not the default one.
std::string MembersText(const std::vector<int>& numbers, const std::vector<std::string>& labels) {
  std::vector<std::string> parts;
  for (size_t i = 0; i < numbers.size(); ++i) {
    const std::string plain = absl::StrFormat("member %d", numbers[i]);
    const std::string label = i < labels.size() ? labels[i] : plain;
    parts.push_back(label == plain ? std::to_string(numbers[i])
                                   : absl::StrFormat("%d (%s)", numbers[i], label));
  }
  return absl::StrFormat("%d member%s: %s", numbers.size(), numbers.size() == 1 ? "" : "s",
                         absl::StrJoin(parts, ", "));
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
  if (!d.members().empty()) {
    std::vector<int> numbers;
    std::vector<std::string> labels;
    for (const DatasetMember& member : d.members()) {
      numbers.push_back(member.number);
      labels.push_back(member.label);
    }
    std::cout << "  ensemble: " << MembersText(numbers, labels) << "\n";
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
          f.steps(), f.steps() == 1 ? "" : "s", FormatUtcHours(api::ToEpochHours(f.begin())),
          FormatUtcHours(api::ToEpochHours(f.end())),
          f.step_hours() > 0 ? absl::StrFormat(" every %g h", f.step_hours()) : std::string());
    }
    for (const std::string& h : d.sha256()) std::cout << "  file sha256 " << h << "\n";
    for (const std::string& c : d.variable_choices()) std::cout << "  uses " << c << "\n";
    if (d.members_size() > 0) {
      std::cout << "  ensemble: "
                << MembersText({d.members().begin(), d.members().end()},
                               {d.member_labels().begin(), d.member_labels().end()})
                << "\n";
    }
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

int Fetch(const WeatherArgs& a) {
  const std::string cmd = "weather fetch";
  fetch::FetchRequest req;
  auto model = fetch::FindModel(a.model);
  if (!model.ok()) return ReportError(cmd, model.status());
  req.model = *model;
  if (!a.sources.empty()) {
    std::ifstream in(a.sources);
    if (!in) {
      return ReportError(cmd, absl::NotFoundError(absl::StrFormat(
                                  "--sources file \"%s\" cannot be read", a.sources)));
    }
    std::stringstream text;
    text << in.rdbuf();
    auto sources = fetch::ParseSourcesFile(text.str(), a.sources);
    if (!sources.ok()) return ReportError(cmd, sources.status());
    if (auto it = sources->find(req.model.name); it != sources->end()) {
      req.model.sources = it->second;
    }
  }
  if (!a.url.empty()) fetch::SetDataUrl(&req.model, a.url);
  if (!a.inventory_url.empty()) req.model.sources.inventory = a.inventory_url;
  if (!a.filter_url.empty()) req.model.sources.filter = a.filter_url;
  if (a.run != "latest") {
    auto run = fetch::ParseRun(a.run);
    if (!run.ok()) return ReportError(cmd, run.status());
    req.run = *run;
  }
  req.probe_cycles = a.probe_cycles;
  auto steps = fetch::ParseSteps(a.steps);
  if (!steps.ok()) return ReportError(cmd, steps.status());
  req.steps = *steps;
  auto vars = fetch::ParseVariables(a.vars, req.model);
  if (!vars.ok()) return ReportError(cmd, vars.status());
  req.variables = *vars;
  if (a.member >= 0 || a.fetch->count("--member") > 0) req.member = a.member;
  if (!a.bbox.empty()) {
    auto box = fetch::ParseBoundingBox(a.bbox);
    if (!box.ok()) return ReportError(cmd, box.status());
    req.bbox = *box;
  }
  req.grib_filter = a.grib_filter;
  req.out_dir = a.fetch_out;
  req.id = a.fetch_id;
  req.http = a.http;
  const bool tty = isatty(STDERR_FILENO) == 1;
  auto progress = [tty](int done, int total, const std::string& line) {
    if (tty) {
      const int width = 30;
      const int filled = total > 0 ? done * width / total : 0;
      std::cerr << absl::StrFormat("\r[%s%s] %d/%d %-40s", std::string(size_t(filled), '#'),
                                   std::string(size_t(width - filled), '.'), done, total,
                                   line.substr(0, 40))
                << std::flush;
      if (done == total) std::cerr << "\n";
    } else {
      std::cerr << absl::StrFormat("fetch: [%d/%d] %s\n", done, total, line);
    }
  };
  auto report = fetch::Fetch(req, progress);
  if (!report.ok()) {
    if (tty) std::cerr << "\n";  // end the progress bar's line
    return ReportError(cmd, report.status());
  }
  std::cout << absl::StrFormat(
      "dataset %s: %s run %s, %d files, %d messages fetched (%d bytes in %d requests), %d kept "
      "from an earlier attempt\nmanifest %s\n",
      report->id, req.model.name, report->run.Text(), report->files.size(),
      report->messages_fetched, report->bytes_fetched, report->requests, report->messages_kept,
      report->manifest_path);
  for (size_t i = 0; i < report->files.size(); ++i) {
    std::cout << absl::StrFormat("  %s sha256 %s\n", report->files[i], report->sha256[i]);
  }
  return kExitOk;
}

}  // namespace

int RunWeather(const WeatherArgs& a) {
  if (a.synth->parsed()) return Synth(a);
  if (a.fetch->parsed()) return Fetch(a);
  return Datasets(a);
}

}  // namespace wxroute::cli
