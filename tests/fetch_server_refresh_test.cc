// wxroute-server --refresh: the real server refreshes a forecast from tests/fetch_server.py on
// loopback on a schedule; each new run becomes a new dataset version behind the alias, solves
// record the version they used, and old versions are evicted (keep 2).
#include <gtest/gtest.h>
#include <httplib.h>

#include <algorithm>
#include <filesystem>
#include <fstream>

#include "nlohmann/json.hpp"
#include "tests/fetch_test_support.h"
#include "tests/http_client.h"

namespace wxroute {
namespace {
namespace fs = std::filesystem;
using testing_support::CliProcess;
using testing_support::CliRun;
using testing_support::FetchServer;
using testing_support::ReadFile;
using testing_support::ScopedTempDir;
using testing_support::ServerProcess;

const std::string kServed = std::string(WXROUTE_TEST_DATA_DIR) + "/download/served/noaa";

// Publishes run DATE/HH on the served tree: the real 18Z files of 2017-09-06, steps 0-12 h,
// under the new run's names.
void Publish(const std::string& root, const std::string& date, const std::string& hh) {
  const std::string dir = root + "/noaa/gfs." + date + "/" + hh + "/atmos";
  const std::string staged = dir + ".tmp";
  fs::create_directories(staged);
  for (const char* fff : {"000", "003", "006", "009", "012"}) {
    for (const char* ext : {"", ".idx"}) {
      fs::copy_file(kServed + "/gfs.20170906/18/atmos/gfs.t18z.pgrb2.1p00.f" + fff + ext,
                    staged + "/gfs.t" + hh + "z.pgrb2.1p00.f" + fff + ext);
    }
  }
  fs::rename(staged, dir);  // the whole run appears at once, as on the real servers
}

std::string AliasVersion(const std::string& weather) {
  const nlohmann::json m =
      nlohmann::json::parse(ReadFile(weather + "/gfs-latest.json"), nullptr, false);
  return m.is_object() ? m.value("version", std::string()) : std::string();
}

bool WaitForVersion(const std::string& weather, const std::string& version) {
  return testing_support::WaitUntil([&] { return AliasVersion(weather) == version; },
                                    std::chrono::seconds(120));
}

TEST(ServerRefresh, NewRunsBecomeVersionsRecordedInTheRunLog) {
  ScopedTempDir tmp;
  const std::string root = tmp.File("served");
  fs::create_directories(root);
  Publish(root, "20170906", "18");
  FetchServer http(0, root);
  ASSERT_GT(http.port(), 0);

  const std::string data = tmp.File("data");
  const std::string weather = data + "/weather";
  fs::create_directories(weather);
  fs::copy(std::string(WXROUTE_DATA_DIR) + "/polars", data + "/polars");
  const nlohmann::json config = {{"alias", "gfs-latest"},
                                 {"model", "gfs-1p00"},
                                 {"steps", "0-12/3"},
                                 {"every_seconds", 1},
                                 {"keep", 2},
                                 {"probe_cycles", 4},
                                 {"probe_from", "2017-09-07T06Z"},
                                 {"url", http.NoaaUrl("ok")},
                                 {"retries", 0}};
  const std::string config_path = tmp.File("refresh.json");
  std::ofstream(config_path) << config.dump();

  ServerProcess server({"--data-dir", data, "--refresh", config_path});
  ASSERT_GT(server.grpc_port(), 0) << ReadFile(server.log_path());
  ASSERT_TRUE(WaitForVersion(weather, "gfs-latest-2017090618")) << ReadFile(server.log_path());
  EXPECT_TRUE(fs::exists(weather + "/gfs-latest-2017090618.json"));

  const auto route = [&] {
    return CliProcess({"route", "--server", server.address(), "--weather", "gfs-latest", "--from",
                       "25.0,-70.0", "--to", "25.5,-69.5", "--depart", "2017-09-06T18:00Z", "--dn",
                       "5", "--format", "json"})
        .Wait(std::chrono::seconds(120));
  };
  const CliRun first = route();
  ASSERT_EQ(first.exit_code, 0) << first.out << first.err;

  // A new run is published: the alias moves to it.
  Publish(root, "20170907", "00");
  ASSERT_TRUE(WaitForVersion(weather, "gfs-latest-2017090700")) << ReadFile(server.log_path());
  const CliRun second = route();
  ASSERT_EQ(second.exit_code, 0) << second.out << second.err;

  // Every run-log row names the version it solved on.
  const auto rest = testing_support::LoopbackHttpClient(server.http_port());
  auto runs = rest->Get("/v1/runs");
  ASSERT_TRUE(runs);
  ASSERT_EQ(runs->status, 200) << runs->body;
  const nlohmann::json list = nlohmann::json::parse(runs->body, nullptr, false);
  ASSERT_TRUE(list.contains("runs")) << runs->body;
  std::vector<std::string> versions;
  for (const auto& r : list["runs"]) {
    if (r.value("method", std::string()) != "SolveRoute") continue;
    EXPECT_EQ(r["datasetId"], "gfs-latest");
    versions.push_back(r.value("datasetVersion", std::string()));
  }
  std::sort(versions.begin(), versions.end());
  EXPECT_EQ(versions, (std::vector<std::string>{"gfs-latest-2017090618", "gfs-latest-2017090700"}));
  auto datasets = rest->Get("/v1/datasets");
  ASSERT_TRUE(datasets);
  EXPECT_NE(datasets->body.find("\"version\":\"gfs-latest-2017090700\""), std::string::npos)
      << datasets->body;

  // A third run: with keep 2 the oldest version is evicted, manifest and files.
  Publish(root, "20170907", "06");
  ASSERT_TRUE(WaitForVersion(weather, "gfs-latest-2017090706")) << ReadFile(server.log_path());
  EXPECT_FALSE(fs::exists(weather + "/gfs-latest-2017090618.json"));
  EXPECT_FALSE(fs::exists(weather + "/gfs-latest-2017090618"));
  EXPECT_TRUE(fs::exists(weather + "/gfs-latest-2017090700.json"));
  EXPECT_TRUE(fs::exists(weather + "/gfs-latest-2017090706.json"));
}

TEST(ServerRefresh, BadConfigIsRefusedAtStart) {
  ScopedTempDir tmp;
  const std::string config_path = tmp.File("refresh.json");
  std::ofstream(config_path) << R"({"alias": "gfs-latest", "model": "gfs-1p00", "keep": 1})";
  ServerProcess server({"--refresh", config_path});
  EXPECT_EQ(server.grpc_port(), 0);
  EXPECT_NE(ReadFile(server.log_path()).find("\"keep\" must be a number from 2 to 100"),
            std::string::npos)
      << ReadFile(server.log_path());
}

}  // namespace
}  // namespace wxroute
