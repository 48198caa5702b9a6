// The wxroute binary as a user runs it: output formats, exit codes and error messages.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <string>

#include "nlohmann/json.hpp"
#include "tests/process_support.h"

namespace {

using wxroute::testing_support::CliRun;
using wxroute::testing_support::ScopedTempDir;
using wxroute::testing_support::ServerProcess;
using wxroute::testing_support::Wxroute;

const std::string kPolar = std::string(WXROUTE_DATA_DIR) + "/polars/boeck-v2.csv";
const std::string kRoute =
    "route --local --from -13.917,-171.750 --to -17.530,-149.830 "
    "--depart 1985-01-01T00:00Z --polar " +
    kPolar;

// `--format json` is the API's SolveRouteResponse (api/json.h; cli_api_json_test compares it with
// the REST answer): its fields as docs/api.md names them.
TEST(Cli, RouteJsonHasTheDocumentedFields) {
  const CliRun r = Wxroute(kRoute + " --dn 20 --weather synthetic:seed=7 --format json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_TRUE(j["reachable"].get<bool>());
  EXPECT_GT(j["voyageHours"].get<double>(), 100);
  EXPECT_GT(j["distanceNm"].get<double>(), 1280);
  EXPECT_EQ(j["departure"], "1985-01-01T00:00:00Z");
  ASSERT_GT(j["waypoints"].size(), 10u);
  for (const char* key : {"time", "lat", "lon", "headingDeg", "cogDeg", "sogKn", "stwKn", "twsKn",
                          "twdDeg", "twaDeg", "hsM", "currentKn"}) {
    EXPECT_TRUE(j["waypoints"][0].contains(key)) << key;
  }
  const auto& bar = j["errorBar"];
  ASSERT_EQ(bar["grids"].size(), 5u);  // least squares over d_n x 1, 1.25, 1.5, 1.75, 2
  EXPECT_EQ(bar["grids"][0]["dnNm"], 20.0);
  EXPECT_EQ(bar["grids"][1]["dnNm"], 25.0);
  EXPECT_EQ(bar["grids"][4]["dnNm"], 40.0);
  EXPECT_EQ(bar["estimator"], "least_squares");
  EXPECT_TRUE(bar.contains("fit"));  // the least-squares fit
  EXPECT_TRUE(bar.contains("safetyFactor"));
  EXPECT_EQ(bar["grids"][0]["voyageHours"], j["voyageHours"]);
  for (const char* key :
       {"order", "extrapolatedHours", "gciFine", "halfWidthHours", "eA", "eExt", "convergence"}) {
    EXPECT_TRUE(bar.contains(key)) << key;
  }
}

TEST(Cli, RouteTableShowsTheErrorBarAndTheVerdict) {
  const CliRun r = Wxroute(kRoute + " --dn 20 --weather synthetic:seed=7");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, testing::HasSubstr(" h ± "));
  EXPECT_THAT(r.out, testing::HasSubstr("ETA"));
  EXPECT_THAT(r.out, testing::HasSubstr("Error bar    least squares over 5 grids"));
}

TEST(Cli, UniformWeatherWithoutErrorBars) {
  // 10 kn of wind from the north-east over the Boeck canoe: a reachable route, one grid.
  const CliRun r = Wxroute(kRoute +
                           " --dn 20 --weather uniform:tws=10,twd=45 --no-error-bars "
                           "--format json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_FALSE(j.contains("errorBar"));
  EXPECT_FALSE(j["waypoints"].back().contains("stwKn"));  // no leg from the finish
}

TEST(Cli, NoRouteExitsWithThree) {
  const ScopedTempDir tmp;
  const std::string polar = tmp.File("downwind_only.csv");
  std::ofstream(polar) << "TWA\\TWS;0;20\n95;0;6\n180;0;6\n";
  const CliRun r = Wxroute(
      "route --local --from 0,0 --to 0,8 --depart 2000-07-01T00:00Z --dn 20 "
      "--polar " +
      polar + " --weather uniform:tws=15,twd=90");
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_THAT(r.out, testing::HasSubstr("No route"));
  // Why: the boat cannot sail upwind of 95 degrees in an easterly, out of the start.
  EXPECT_THAT(r.out, testing::HasSubstr("Why          no_speed: no route: the boat has no speed "
                                        "over ground at the start"));
  EXPECT_THAT(r.out, testing::HasSubstr("another polar"));
}

TEST(Cli, BadInputExitsWithTwoAndSaysWhatIsAllowed) {
  struct Case {
    std::string args, message;
  };
  const Case cases[] = {
      {kRoute + " --dn 0", "must be a number > 0"},
      {kRoute + " --dn -5", "must be a number > 0"},
      {kRoute + " --perf 0", "performance scale"},
      {kRoute + " --perf nan", "performance scale"},
      {"route --local --from 91,0 --to 0,10 --depart 2000-07-01T00:00Z --polar " + kPolar,
       "-90 to 90"},
      {"route --local --from nan,0 --to 0,10 --depart 2000-07-01T00:00Z --polar " + kPolar,
       "not a finite number"},
      {"route --local --from 1,2,3 --to 0,10 --depart 2000-07-01T00:00Z --polar " + kPolar,
       "LAT,LON"},
      {"route --local --from 0,10 --to 0,10 --depart 2000-07-01T00:00Z --polar " + kPolar,
       "same point"},
      {"route --local --from 0,0 --to 0,10 --depart 2000-07-01 00:00 --polar " + kPolar, ""},
      {"route --local --from 0,0 --to 0,10 --depart 2000-07-01T00:00 --polar " + kPolar,
       "ISO-8601"},
      {"route --local --from 0,0 --to 0,10 --depart 2000-07-01T00:00Z --polar /no/such.csv",
       "does not exist"},
      {kRoute + " --dn 0.2 --max-arcs 1000000", "smallest d_n that fits"},
      {kRoute + " --weather uniform:tws=10", "needs tws and twd"},
      {kRoute + " --ladder 2,1.5,1.75", "strictly increasing"},
      {kRoute + " --ladder 1.5,2", "3 to 15 coarser grids"},
      {kRoute + " --estimator gci3 --ladder 1.5", "exactly 2"},
      {kRoute + " --estimator richardson", "least_squares"},
      {kRoute + " --lattice square", "converging"},
      {kRoute + " --arc-weather midpoint", "trapezoid"},
      {kRoute + " --threads 0", "threads"},
      {kRoute + " --format xml", ""},
      {"route --local", ""},
      {"frobnicate", ""},
  };
  for (const Case& c : cases) {
    const CliRun r = Wxroute(c.args);
    EXPECT_EQ(r.exit_code, 2) << c.args << "\n" << r.err;
    EXPECT_FALSE(r.err.empty()) << c.args;
    if (!c.message.empty()) {
      EXPECT_THAT(r.err, testing::HasSubstr(c.message)) << c.args;
    }
  }
}

TEST(Cli, GciReproducesTheNasaExample) {
  const CliRun r = Wxroute("gci --h 1,2,4 --values 0.97050,0.96854,0.96178 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_NEAR(j["order"].get<double>(), 1.786170, 5e-7);
  EXPECT_NEAR(j["extrapolatedHours"].get<double>(), 0.971300, 5e-7);
  EXPECT_NEAR(j["eA"].get<double>(), 0.002020, 5e-7);
  EXPECT_NEAR(j["eExt"].get<double>(), 0.000824, 5e-7);
  EXPECT_NEAR(j["gciFine"].get<double>(), 0.001031, 5e-7);
  EXPECT_EQ(j["convergence"], "monotone");
  const CliRun table = Wxroute("gci --h 1,2,4 --values 0.97050,0.96854,0.96178");
  EXPECT_EQ(table.exit_code, 0);
  EXPECT_THAT(table.out, testing::HasSubstr("monotone"));
  EXPECT_EQ(Wxroute("gci --h 1,2 --values 1,2").exit_code, 2);
  EXPECT_EQ(Wxroute("gci --h 4,2,1 --values 1,2,3").exit_code, 2);
}

TEST(Cli, PolarLintShowAndList) {
  const std::string good = std::string(WXROUTE_DATA_DIR) + "/polars/first40-orgi.csv";
  const CliRun ok = Wxroute("polar lint " + good);
  EXPECT_EQ(ok.exit_code, 0) << ok.err;
  EXPECT_THAT(ok.out, testing::HasSubstr("ok (grid ';', 8 TWA x 7 TWS); sails TWA 52-180 deg at "
                                         "TWS 6 kn, 52-180 deg at TWS 20 kn (from the first TWA "
                                         "row)"));
  // The shipped Tongiaki polar ramps from a zero row at TWA 0 to TWA 60: a warning, with its
  // line:col, and the range it then sails.
  const std::string tongiaki = std::string(WXROUTE_DATA_DIR) + "/polars/tongiaki.csv";
  const CliRun warned = Wxroute("polar lint " + tongiaki);
  EXPECT_EQ(warned.exit_code, 0) << warned.err;
  EXPECT_THAT(warned.out,
              testing::HasSubstr(tongiaki + ":2:1: warning: the speeds rise from 0 kn at TWA 0 "
                                            "to the TWA 60 row (line 3) at TWS 4, 5, 6"));
  EXPECT_THAT(warned.out, testing::HasSubstr("1 warning); sails TWA 0-180 deg at TWS 4 kn"));
  const ScopedTempDir tmp;
  const std::string beat = tmp.File("beat_polar.pol");
  std::ofstream(beat) << "# wxroute beat 44 40\nTWA\\TWS\t6\t12\n0\t0\t0\n60\t5\t7\n180\t4\t6\n";
  const CliRun stated = Wxroute("polar lint " + beat);
  EXPECT_EQ(stated.exit_code, 0) << stated.err;
  EXPECT_THAT(stated.out, testing::HasSubstr("ok (grid tab, 3 TWA x 2 TWS); sails TWA 44-180 deg "
                                             "at TWS 6 kn, 40-180 deg at TWS 12 kn (from the "
                                             "stated beat angles)"));
  const CliRun shown = Wxroute("polar show " + beat + " --svg " + tmp.File("beat.svg"));
  EXPECT_EQ(shown.exit_code, 0) << shown.err;
  EXPECT_THAT(shown.out, testing::HasSubstr("   beat     44     40\n"));
  EXPECT_THAT(shown.out, testing::HasSubstr("sails TWA 44-180 deg at TWS 6 kn"));
  const std::string bad = tmp.File("bad_polar.csv");
  std::ofstream(bad) << "TWA\\TWS;6;8\n40;1;2\n30;x;3;4\n";
  const CliRun lint = Wxroute("polar lint " + bad);
  EXPECT_EQ(lint.exit_code, 2);
  EXPECT_THAT(lint.out, testing::HasSubstr(bad + ":3:1: TWA \"30\" is not greater"));
  EXPECT_THAT(lint.out, testing::HasSubstr(bad + ":3:4: boat speed \"x\" is not a number"));
  EXPECT_THAT(lint.out, testing::HasSubstr(bad + ":3:8:"));  // one cell too many
  const std::string svg = tmp.File("tongiaki.svg");
  const CliRun show = Wxroute("polar show tongiaki --svg " + svg);
  ASSERT_EQ(show.exit_code, 0) << show.err;
  EXPECT_THAT(show.out, testing::HasSubstr("8.53"));  // TWA 60, TWS 20 of the table
  std::ifstream in(svg);
  const std::string text((std::istreambuf_iterator<char>(in)), {});
  EXPECT_THAT(text, testing::HasSubstr("<svg"));
  EXPECT_THAT(text, testing::HasSubstr("TWS 20.0 kn"));
  const CliRun list = Wxroute("polars --local");
  EXPECT_EQ(list.exit_code, 0);
  for (const char* id : {"boeck-v2", "tongiaki", "first40-orgi", "first40-farr"}) {
    EXPECT_THAT(list.out, testing::HasSubstr(id));
  }
  EXPECT_EQ(Wxroute("polar show catamaran").exit_code, 2);
}

TEST(Cli, DatasetsAndRoutesOnRealWeather) {
  const CliRun list = Wxroute("datasets --local");
  ASSERT_EQ(list.exit_code, 0) << list.err;
  EXPECT_THAT(list.out, testing::HasSubstr("tahiti-2000-07"));
  EXPECT_THAT(list.out,
              testing::HasSubstr("56 steps 2000-07-01T00:00Z to 2000-07-14T18:00Z every 6 h"));
  EXPECT_THAT(list.out, testing::HasSubstr("gfs-2023-06-01"));
  const CliRun route = Wxroute(
      "route --local --from -17.53,-149.83 --to -9.80,-139.03 --depart 2000-07-01T00:00Z "
      "--weather tahiti-2000-07 --dn 20 --format json");
  ASSERT_EQ(route.exit_code, 0) << route.err;
  const auto j = nlohmann::json::parse(route.out);
  EXPECT_TRUE(j["reachable"].get<bool>());
  EXPECT_EQ(j["provenance"]["datasetId"], "tahiti-2000-07");
  const CliRun unknown = Wxroute(kRoute + " --weather atlantis-1999");
  EXPECT_EQ(unknown.exit_code, 2);
  EXPECT_THAT(unknown.err, testing::HasSubstr("not known"));
}

TEST(Cli, WeatherSynthWritesAFileTheReaderLoads) {
  const ScopedTempDir tmp;
  const std::string out = tmp.File("synth_cli.nc");
  const CliRun synth = Wxroute(
      "weather synth --region -20,-175,-10,-160 --from 1985-01-01T00:00Z "
      "--to 1985-01-02T00:00Z --step 3h --seed 4 -o " +
      out);
  ASSERT_EQ(synth.exit_code, 0) << synth.err;
  const CliRun ds = Wxroute("datasets --local " + out);
  ASSERT_EQ(ds.exit_code, 0) << ds.err;
  EXPECT_THAT(ds.out,
              testing::HasSubstr("9 steps 1985-01-01T00:00Z to 1985-01-02T00:00Z every 3 h"));
  EXPECT_THAT(ds.out, testing::HasSubstr("currents"));
  EXPECT_EQ(Wxroute("weather synth --region -20,-175,-10 --from 1985-01-01T00:00Z --to "
                    "1985-01-02T00:00Z -o " +
                    out)
                .exit_code,
            2);
  EXPECT_EQ(Wxroute("weather synth --region -20,-175,-10,-160 --from 1985-01-01T00:00Z --to "
                    "1985-01-02T00:00Z --step 3 -o " +
                    out)
                .exit_code,
            2);
}

TEST(Cli, RouteThroughTheServerIsTheLocalRoute) {
  ServerProcess server;
  ASSERT_GT(server.grpc_port(), 0) << "wxroute-server did not start";
  const std::string route =
      "route --from -17.53,-149.83 --to -9.80,-139.03 --depart 2000-07-01T00:00Z "
      "--weather tahiti-2000-07 --dn 20 --format json";
  const CliRun served =
      Wxroute(route + " --server 127.0.0.1:" + std::to_string(server.grpc_port()));
  ASSERT_EQ(served.exit_code, 0) << served.err;
  const CliRun local = Wxroute(route + " --local");
  ASSERT_EQ(local.exit_code, 0) << local.err;
  const auto a = nlohmann::json::parse(served.out), b = nlohmann::json::parse(local.out);
  EXPECT_EQ(a["voyageHours"], b["voyageHours"]);
  EXPECT_EQ(a["waypoints"].size(), b["waypoints"].size());
  EXPECT_EQ(a["errorBar"]["gciFine"], b["errorBar"]["gciFine"]);
  EXPECT_EQ(a["waypoints"][3]["lat"], b["waypoints"][3]["lat"]);
  const ScopedTempDir tmp;
  const std::string gpx = tmp.File("served.gpx");
  const std::string geojson = tmp.File("served.geojson");
  const CliRun files = Wxroute(
      "route --from -17.53,-149.83 --to -9.80,-139.03 --depart "
      "2000-07-01T00:00Z --weather tahiti-2000-07 --dn 20 --server "
      "127.0.0.1:" +
      std::to_string(server.grpc_port()) + " --gpx " + gpx + " --geojson " + geojson +
      " --format csv");
  ASSERT_EQ(files.exit_code, 0) << files.err;
  EXPECT_THAT(files.out, testing::StartsWith("time_utc,lat,lon,"));
  std::ifstream g(geojson);
  const auto fc = nlohmann::json::parse(g);
  EXPECT_EQ(fc["type"], "FeatureCollection");
  EXPECT_EQ(fc["features"][0]["geometry"]["type"], "LineString");
  std::ifstream x(gpx);
  const std::string text((std::istreambuf_iterator<char>(x)), {});
  EXPECT_THAT(text, testing::HasSubstr("<trkpt lat="));
  EXPECT_THAT(text, testing::HasSubstr("<wxroute:tws_kn>"));
  const CliRun runs = Wxroute("runs list --server 127.0.0.1:" + std::to_string(server.grpc_port()));
  ASSERT_EQ(runs.exit_code, 0) << runs.err;
  EXPECT_THAT(runs.out, testing::HasSubstr("SolveRoute grpc  OK"));
  // Each solve's discretisation and estimator; "-" for requests that solve nothing.
  EXPECT_THAT(runs.out, testing::HasSubstr("lattice/arcs/estimator x grids"));
  EXPECT_THAT(runs.out, testing::HasSubstr("converging/hull/least_squares x 5"));
  // No server there: a clear message, not a hang.
  const CliRun none = Wxroute(route + " --server 127.0.0.1:1");
  EXPECT_NE(none.exit_code, 0);
  EXPECT_THAT(none.err, testing::HasSubstr("not answering"));
}

// Splits a CSV line (no quoting in the route table).
std::vector<std::string> CsvFields(const std::string& line) {
  std::vector<std::string> out;
  std::string field;
  std::istringstream in(line);
  while (std::getline(in, field, ',')) out.push_back(field);
  if (!line.empty() && line.back() == ',') out.push_back("");
  return out;
}

// Beating to windward (10 kn from the east, sailing east): the hull arcs tack within legs, and
// the CSV and GPX say so; read back from the files and checked against the JSON waypoints.
TEST(Cli, TackingLegsInCsvAndGpx) {
  const ScopedTempDir tmp;
  const std::string csv = tmp.File("tack.csv"), gpx = tmp.File("tack.gpx");
  const std::string route =
      "route --local --from 0,-140 --to 0,-138 --depart 2000-07-01T00:00Z --weather "
      "uniform:tws=10,twd=90 --land off --dn 10 --no-error-bars --polar " +
      kPolar;
  const CliRun r = Wxroute(route + " --format json --csv " + csv + " --gpx " + gpx);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  const auto& wps = j["waypoints"];
  ASSERT_GE(wps.size(), 3u);
  // The first leg that mixes two headings.
  size_t k = wps.size();
  for (size_t i = 0; i + 1 < wps.size(); ++i) {
    const double s1 = wps[i].value("share1", 1.0);
    if (s1 > 0.005 && s1 < 0.995) {
      k = i;
      break;
    }
  }
  ASSERT_LT(k, wps.size()) << "no leg tacks: " << r.out.substr(0, 2000);
  const auto& leg = wps[k];
  const double share1 = leg["share1"].get<double>();

  // CSV: 16 columns; every hourly row carries the values of a leg of the route, and some row
  // is on a tacking leg with that leg's second heading.
  std::ifstream c(csv);
  std::string header, line;
  ASSERT_TRUE(std::getline(c, header));
  const std::vector<std::string> names = CsvFields(header);
  ASSERT_EQ(names.size(), 16u) << header;
  EXPECT_EQ(names[12], "heading2_deg");
  EXPECT_EQ(names[15], "share1");
  int rows = 0, tacking_rows = 0;
  while (std::getline(c, line)) {
    const std::vector<std::string> values = CsvFields(line);
    ASSERT_EQ(values.size(), names.size()) << line;
    std::map<std::string, std::string> row;
    for (size_t i = 0; i < names.size(); ++i) row[names[i]] = values[i];
    ++rows;
    bool matched = false;
    for (size_t i = 0; i + 1 < wps.size() && !matched; ++i) {
      const auto& w = wps[i];
      matched = std::fabs(std::stod(row["heading_deg"]) - w["headingDeg"].get<double>()) < 1e-3 &&
                std::fabs(std::stod(row["heading2_deg"]) - w["heading2Deg"].get<double>()) < 1e-3 &&
                std::fabs(std::stod(row["twa2_deg"]) - w["twa2Deg"].get<double>()) < 1e-3 &&
                std::fabs(std::stod(row["stw2_kn"]) - w["stw2Kn"].get<double>()) < 1e-3 &&
                std::fabs(std::stod(row["share1"]) - w["share1"].get<double>()) < 1e-4;
    }
    EXPECT_TRUE(matched) << line;
    if (std::stod(row["share1"]) < 0.995) ++tacking_rows;
  }
  EXPECT_GT(rows, 3);
  EXPECT_GT(tacking_rows, 0);

  // GPX: the k-th route point says how the leg tacks, in its <desc> and its extensions.
  std::ifstream x(gpx);
  const std::string text((std::istreambuf_iterator<char>(x)), {});
  std::vector<std::string> points;
  for (size_t at = text.find("<rtept"); at != std::string::npos; at = text.find("<rtept", at + 1)) {
    points.push_back(text.substr(at, text.find("</rtept>", at) - at));
  }
  ASSERT_EQ(points.size(), wps.size());
  const std::regex desc(
      "<desc>tack: ([0-9]+)% on ([0-9]{3}) deg, ([0-9]+)% on ([0-9]{3}) deg</desc>");
  std::smatch m;
  ASSERT_TRUE(std::regex_search(points[k], m, desc)) << points[k];
  EXPECT_EQ(std::stoi(m[1]) + std::stoi(m[3]), 100);
  EXPECT_EQ(std::stoi(m[1]), int(std::lround(100 * share1)));
  const auto deg = [](double d) { return int(std::lround(std::fmod(d + 360.0, 360.0))) % 360; };
  EXPECT_EQ(std::stoi(m[2]), deg(leg["headingDeg"].get<double>()));
  EXPECT_EQ(std::stoi(m[4]), deg(leg["heading2Deg"].get<double>()));
  const std::regex ext("<wxroute:share1>([0-9.]+)</wxroute:share1>");
  ASSERT_TRUE(std::regex_search(points[k], m, ext)) << points[k];
  EXPECT_NEAR(std::stod(m[1]), share1, 5e-4);
  EXPECT_THAT(points[k], testing::HasSubstr("<wxroute:heading2_deg>"));
  // The finish starts no leg: no second heading, no tack.
  EXPECT_EQ(points.back().find("heading2_deg"), std::string::npos);
  EXPECT_EQ(points.back().find("<desc>"), std::string::npos);
}

TEST(Cli, HelpOnEveryCommand) {
  for (const char* args :
       {"--help", "route --help", "gci --help", "polar --help", "polar lint --help",
        "polar show --help", "polars --help", "datasets --help", "weather --help",
        "weather synth --help", "weather fetch --help", "runs --help", "runs list --help",
        "runs show --help", "study --help", "study resume --help", "study show --help"}) {
    const CliRun r = Wxroute(args);
    EXPECT_EQ(r.exit_code, 0) << args;
    EXPECT_THAT(r.out, testing::HasSubstr("Usage")) << args;
  }
}

}  // namespace
