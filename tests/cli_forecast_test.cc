// The real forecast, a peer router's file and --hold-weather as a user meets them through the
// wxroute binary, in process (--local) and through a real wxroute-server.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "nlohmann/json.hpp"
#include "tests/process_support.h"

namespace {

using ::testing::HasSubstr;
using wxroute::testing_support::CliRun;
using wxroute::testing_support::ScopedTempDir;
using wxroute::testing_support::ServerProcess;
using wxroute::testing_support::Wxroute;

namespace fs = std::filesystem;

const std::string kCmems =
    std::string(WXROUTE_TEST_DATA_DIR) + "/weather/cmems_gfs_baltic_2023-07-20_reduced.nc";

// Trade winds in the Atlantic on the one-instant GFS analysis (see hold_weather_test.cc).
const std::string kOnAnalysis =
    "route --from 15.5,-37.5 --to 15.0,-40.0 --depart 2023-06-01T12:00Z --dn 10 --land off "
    "--no-error-bars --polar first40-orgi --weather gfs-2023-06-01";

TEST(CliForecast, DatasetsListTheForecastAndTheVariablesChosen) {
  const CliRun list = Wxroute("datasets --local gfs-2017-09-06-caribbean");
  ASSERT_EQ(list.exit_code, 0) << list.err;
  EXPECT_THAT(list.out, HasSubstr("19 x 23, 1 x 1 deg, lat 17.00..35.00, lon 275.00..297.00"));
  EXPECT_THAT(list.out, HasSubstr("49 steps 2017-09-06T18:00Z to 2017-09-12T18:00Z every 3 h"));
  EXPECT_THAT(list.out, HasSubstr("public domain"));

  const CliRun cmems = Wxroute("datasets --local " + kCmems);
  ASSERT_EQ(cmems.exit_code, 0) << cmems.err;
  EXPECT_THAT(cmems.out, HasSubstr("uses: current_u <- utotal (CF standard_name "
                                   "eastward_sea_water_velocity; towards east; units 'm s-1')"));
  EXPECT_THAT(cmems.out, HasSubstr("uses: wave_from_direction <- VMDR (CF standard_name "
                                   "sea_surface_wave_from_direction; the direction the waves "
                                   "come from; units 'degree')"));
  EXPECT_THAT(cmems.out, HasSubstr("uses: wind_u <- u-component_of_wind_height_above_ground (no "
                                   "standard_name; known model name"));
  EXPECT_THAT(cmems.out, HasSubstr("10 steps 2023-07-20T10:00Z to 2023-07-21T13:00Z every 3 h"));
}

TEST(CliForecast, ServerListsTheVariablesChosen) {
  // A data directory of its own holding the peer router's file as a dataset.
  const ScopedTempDir tmp;
  const fs::path data = tmp.File("data");
  fs::create_directories(data / "weather");
  fs::create_directories(data / "polars");
  fs::copy_file(std::string(WXROUTE_DATA_DIR) + "/polars/boeck-v2.csv",
                data / "polars" / "boeck-v2.csv");
  fs::copy_file(kCmems, data / "weather" / "baltic.nc");
  std::ofstream(data / "weather" / "baltic.json")
      << R"({"id": "baltic", "description": "CMEMS and GFS off Rugen", "licence": "CMEMS terms",
             "files": [{"path": "baltic.nc"}]})";
  ServerProcess server({"--data-dir", data.string()});
  ASSERT_GT(server.grpc_port(), 0) << "wxroute-server did not start";
  const CliRun list = Wxroute("datasets --server 127.0.0.1:" + std::to_string(server.grpc_port()));
  ASSERT_EQ(list.exit_code, 0) << list.err;
  EXPECT_THAT(list.out, HasSubstr("uses baltic.nc: current_v <- vtotal (CF standard_name "
                                  "northward_sea_water_velocity; towards north; units 'm s-1')"));
  EXPECT_THAT(list.out, HasSubstr("uses baltic.nc: wave_height <- VHM0"));
}

TEST(CliForecast, HoldWeatherLocallyAndThroughTheServer) {
  const CliRun plain = Wxroute(kOnAnalysis + " --local");
  EXPECT_EQ(plain.exit_code, 3) << plain.err;
  EXPECT_THAT(plain.out, HasSubstr("the weather data end at 2023-06-01T12:00Z"));

  const CliRun held = Wxroute(kOnAnalysis + " --local --hold-weather --format json");
  ASSERT_EQ(held.exit_code, 0) << held.err;
  const auto j = nlohmann::json::parse(held.out);
  ASSERT_TRUE(j["reachable"].get<bool>());
  EXPECT_EQ(j["heldWeather"]["from"], "2023-06-01T12:00:00Z");
  EXPECT_EQ(j["heldWeather"]["hours"], j["voyageHours"]);
  const CliRun table = Wxroute(kOnAnalysis + " --local --hold-weather");
  ASSERT_EQ(table.exit_code, 0) << table.err;
  EXPECT_THAT(table.out, HasSubstr("held: the data end at 2023-06-01T12:00Z; its last step was "
                                   "kept after that (--hold-weather)"));
  // Without the flag the JSON says nothing was held.
  const CliRun unheld = Wxroute(
      "route --local --from 15.5,-37.5 --to 15.0,-40.0 --depart 2023-06-01T12:00Z --dn 20 "
      "--land off --no-error-bars --weather uniform:tws=12,twd=60 --format json");
  ASSERT_EQ(unheld.exit_code, 0) << unheld.err;
  EXPECT_FALSE(nlohmann::json::parse(unheld.out).contains("heldWeather"));

  ServerProcess server;
  ASSERT_GT(server.grpc_port(), 0) << "wxroute-server did not start";
  const std::string at = " --server 127.0.0.1:" + std::to_string(server.grpc_port());
  const CliRun served = Wxroute(kOnAnalysis + at + " --hold-weather --format json");
  ASSERT_EQ(served.exit_code, 0) << served.err;
  const auto s = nlohmann::json::parse(served.out);
  EXPECT_EQ(s["voyageHours"], j["voyageHours"]);
  EXPECT_EQ(s["heldWeather"]["from"], "2023-06-01T12:00:00Z");
  EXPECT_EQ(s["heldWeather"]["hours"], j["heldWeather"]["hours"]);
  const CliRun served_plain = Wxroute(kOnAnalysis + at);
  EXPECT_EQ(served_plain.exit_code, 3) << served_plain.err;
  EXPECT_THAT(served_plain.out, HasSubstr("weather data end at 2023-06-01T12:00Z"));
}

// --beat-angle / --run-angle, in process and through the server: the same route, the TWA range
// sailed in the table and the JSON, and out-of-range angles refused naming the flag.
TEST(CliForecast, BeatAndRunAnglesAndTheTwaSailed) {
  const std::string upwind =
      "route --from 0.0,-30.0 --to 2.0,-30.0 --depart 2023-06-01T12:00Z --dn 10 --land off "
      "--no-error-bars --weather uniform:tws=12,twd=0 --polar first40-orgi";
  const CliRun own = Wxroute(upwind + " --local --format json");
  ASSERT_EQ(own.exit_code, 0) << own.err;
  const auto o = nlohmann::json::parse(own.out);
  EXPECT_NEAR(o["sailedTwa"]["minDeg"].get<double>(), 52, 0.5);
  EXPECT_EQ(o["sailedTwa"]["anglesSource"], "none");
  const CliRun local = Wxroute(upwind + " --local --beat-angle 60 --run-angle 150 --format json");
  ASSERT_EQ(local.exit_code, 0) << local.err;
  const auto j = nlohmann::json::parse(local.out);
  EXPECT_NEAR(j["sailedTwa"]["minDeg"].get<double>(), 60, 0.5);
  EXPECT_NEAR(j["sailedTwa"]["maxDeg"].get<double>(), 60, 0.5);
  EXPECT_EQ(j["sailedTwa"]["polarFromDeg"], 60.0);
  EXPECT_EQ(j["sailedTwa"]["polarToDeg"], 180.0);
  EXPECT_EQ(j["sailedTwa"]["anglesSource"], "request");
  EXPECT_GT(j["voyageHours"].get<double>(), o["voyageHours"].get<double>());
  const CliRun table = Wxroute(upwind + " --local --beat-angle 60");
  ASSERT_EQ(table.exit_code, 0) << table.err;
  EXPECT_THAT(table.out,
              HasSubstr("TWA sailed   60.0-60.0 deg at TWS 12.0-12.0 kn; the polar sails "
                        "60.0-180.0 deg there"));
  EXPECT_THAT(table.out, HasSubstr("angles: beat 60 deg from the request, at every TWS"));

  const CliRun bad = Wxroute(upwind + " --local --beat-angle 95");
  EXPECT_EQ(bad.exit_code, 2) << bad.out;
  EXPECT_THAT(bad.err, HasSubstr("beat_angle_deg (--beat-angle) = 95 is not allowed"));
  EXPECT_THAT(bad.err, HasSubstr("20 to 90 degrees"));

  ServerProcess server;
  ASSERT_GT(server.grpc_port(), 0) << "wxroute-server did not start";
  const std::string at = " --server 127.0.0.1:" + std::to_string(server.grpc_port());
  const CliRun served = Wxroute(upwind + at + " --beat-angle 60 --run-angle 150 --format json");
  ASSERT_EQ(served.exit_code, 0) << served.err;
  const auto s = nlohmann::json::parse(served.out);
  EXPECT_EQ(s["voyageHours"], j["voyageHours"]);
  EXPECT_EQ(s["sailedTwa"], j["sailedTwa"]);
  const CliRun served_bad = Wxroute(upwind + at + " --run-angle 200");
  EXPECT_EQ(served_bad.exit_code, 2) << served_bad.out;
  EXPECT_THAT(served_bad.err, HasSubstr("run_angle_deg (--run-angle) = 200 is not allowed"));
}

}  // namespace
