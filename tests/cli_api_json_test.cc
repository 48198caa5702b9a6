// One route, three ways: `wxroute route --format json` through a real server (gRPC), the same
// command with --local, and POST /v1/routes:solve on the same server (a real HTTP client) print
// one document: the protobuf JSON of the SolveRouteResponse (api/json.h). They are compared byte
// for byte after re-serialising with one formatter, with only the fields that must differ
// removed (the same for an ensemble: cli_ensemble_test). And --local refuses what the server
// refuses, with the server's message.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <httplib.h>

#include <string>
#include <vector>

#include "nlohmann/json.hpp"
#include "tests/process_support.h"

namespace {

using ::testing::HasSubstr;
using wxroute::testing_support::CliRun;
using wxroute::testing_support::ServerProcess;
using wxroute::testing_support::Wxroute;

// Removes `key` from `j`, which must hold it (so the test notices when a field it strips is
// renamed or goes away).
void Strip(nlohmann::json& j, const std::string& key, const std::string& where) {
  ASSERT_TRUE(j.is_object() && j.contains(key)) << where << " has no " << key << ": " << j.dump();
  j.erase(key);
}

// A route document with the fields that must differ between two solves of one route removed,
// re-serialised by one formatter:
//  - runId: the run log's id of a served solve (each solve is its own run; --local has none);
//  - totalMs, stats.solveMs and every errorBar.grids[].stats.solveMs: wall-clock times of the
//    solve, different on every run.
std::string NormalisedRoute(const std::string& text, bool served) {
  nlohmann::json j = nlohmann::json::parse(text);
  if (served) {
    EXPECT_FALSE(j.value("runId", std::string()).empty()) << text.substr(0, 300);
    j.erase("runId");
  } else {
    EXPECT_FALSE(j.contains("runId")) << "a local solve has no run id";
  }
  Strip(j, "totalMs", "the response");
  Strip(j["stats"], "solveMs", "stats");
  for (auto& grid : j["errorBar"]["grids"]) Strip(grid["stats"], "solveMs", "a grid's stats");
  return j.dump(1);
}

const std::string kFrom = "-17.53,-149.83", kTo = "-9.80,-139.03";

TEST(CliApiJson, CliServedCliLocalAndRestPrintTheSameRouteDocument) {
  ServerProcess server;
  ASSERT_GT(server.grpc_port(), 0) << server.log();
  const std::string route = "route --from " + kFrom + " --to " + kTo +
                            " --depart 2000-07-01T00:00Z --weather tahiti-2000-07 --dn 20 "
                            "--isochrones 24 --format json";
  const CliRun served = Wxroute(route + " --server " + server.address());
  ASSERT_EQ(served.exit_code, 0) << served.err;
  const CliRun local = Wxroute(route + " --local");
  ASSERT_EQ(local.exit_code, 0) << local.err;

  // The request the CLI sends for those options, as JSON.
  const nlohmann::json body = {{"start", {{"lat", -17.53}, {"lon", -149.83}}},
                               {"finish", {{"lat", -9.80}, {"lon", -139.03}}},
                               {"departure", "2000-07-01T00:00:00Z"},
                               {"dnNm", 20},
                               {"performanceScale", 1},
                               {"datasetId", "tahiti-2000-07"},
                               {"polarId", "boeck-v2"},
                               {"options",
                                {{"lattice", "converging"},
                                 {"timeInterpolation", "TIME_INTERPOLATION_LINEAR"},
                                 {"landResolution", "i"},
                                 {"maxSnapNm", 10}}},
                               {"isochrones", {{"everyHours", 24}}}};
  httplib::Client http("127.0.0.1", server.http_port());
  http.set_read_timeout(300);
  const auto rest = http.Post("/v1/routes:solve", body.dump(), "application/json");
  ASSERT_TRUE(rest) << "no answer from POST /v1/routes:solve";
  ASSERT_EQ(rest->status, 200) << rest->body;

  // The document holds what the old CLI JSON flattened or dropped.
  const auto doc = nlohmann::json::parse(local.out);
  EXPECT_TRUE(doc["reachable"].get<bool>());
  EXPECT_GT(doc["isochrones"].size(), 2u);
  EXPECT_EQ(doc["provenance"]["datasetId"], "tahiti-2000-07");
  EXPECT_EQ(doc["provenance"]["polarId"], "boeck-v2");
  EXPECT_FALSE(doc["provenance"]["datasetSha256"].empty());  // one per file of the dataset

  const std::string a = NormalisedRoute(served.out, true);
  const std::string b = NormalisedRoute(local.out, false);
  const std::string c = NormalisedRoute(rest->body, true);
  EXPECT_EQ(a, b) << "CLI through the server vs --local";
  EXPECT_EQ(a, c) << "CLI through the server vs POST /v1/routes:solve";
}

// The message of a refusal as `wxroute route` prints it (the first line of stderr).
std::string FirstLine(const std::string& text) { return text.substr(0, text.find('\n')); }

TEST(CliApiJson, LocalRefusesWhatTheServerRefusesWithTheSameMessage) {
  ServerProcess server;
  ASSERT_GT(server.grpc_port(), 0) << server.log();
  httplib::Client http("127.0.0.1", server.http_port());
  http.set_read_timeout(120);
  const std::string route = "route --from " + kFrom + " --to " + kTo +
                            " --depart 2000-07-01T00:00Z --weather tahiti-2000-07 --dn 20";
  struct Case {
    std::string args;     // the CLI's options
    nlohmann::json body;  // the same request over REST
    std::string message;  // what the server's refusal says
  };
  const nlohmann::json base = {{"start", {{"lat", -17.53}, {"lon", -149.83}}},
                               {"finish", {{"lat", -9.80}, {"lon", -139.03}}},
                               {"departure", "2000-07-01T00:00:00Z"},
                               {"dnNm", 20},
                               {"datasetId", "tahiti-2000-07"}};
  auto with = [&](const std::string& pointer, nlohmann::json value) {
    nlohmann::json b = base;
    b[nlohmann::json::json_pointer(pointer)] = std::move(value);
    return b;
  };
  const std::vector<Case> cases = {
      {"--perf 11", with("/performanceScale", 11), "performance_scale = 11 is not allowed"},
      {"--half-width -5", with("/options/halfWidthNm", -5),
       "options.half_width_nm = -5 is not allowed"},
      {"--half-width 100000", with("/options/halfWidthNm", 100000), "half"},
      {"--isochrones 0", with("/isochrones/everyHours", 0),
       "isochrones.every_hours = 0 is not allowed"},
      {"--isochrones 5000", with("/isochrones/everyHours", 5000),
       "isochrones.every_hours = 5000 is not allowed"},
      {"--lattice hexagonal", with("/options/lattice", "hexagonal"), "options.lattice: "},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.args);
    const CliRun local = Wxroute(route + " " + c.args + " --local");
    const CliRun served = Wxroute(route + " " + c.args + " --server " + server.address());
    EXPECT_EQ(local.exit_code, 2) << local.out << local.err;
    EXPECT_EQ(served.exit_code, 2) << served.out << served.err;
    EXPECT_THAT(served.err, HasSubstr(c.message));
    EXPECT_EQ(FirstLine(local.err), FirstLine(served.err));
    const auto rest = http.Post("/v1/routes:solve", c.body.dump(), "application/json");
    ASSERT_TRUE(rest);
    EXPECT_EQ(rest->status, 400) << rest->body;
    const auto error = nlohmann::json::parse(rest->body);
    EXPECT_EQ(error["code"], "INVALID_ARGUMENT");
    EXPECT_EQ("wxroute route: " + error["message"].get<std::string>(), FirstLine(local.err));
  }
}

}  // namespace
