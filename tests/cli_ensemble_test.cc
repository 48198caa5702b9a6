// `wxroute route --ensemble` as a user runs it (docs/ensembles.md): locally on a GRIB file whose
// messages carry member numbers, and against a real server (started in this process on loopback)
// routing the same members; both print the same members' times, the budget table and its
// verdict; bad member lists and formats exit with 2 and a message.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <spdlog/spdlog.h>

#include <filesystem>
#include <fstream>
#include <memory>
#include <string>

#include "nlohmann/json.hpp"
#include "server/server_config.h"
#include "server/wxroute_server.h"
#include "tests/process_support.h"
#include "tests/server_fixture.h"
#include "tests/temp_dir.h"

namespace wxroute {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using testing_support::CliRun;
using testing_support::Wxroute;

const std::string kRoute =
    "route --ensemble --from 26,-72 --to 27,-71 --depart 2017-09-06T18:00Z --land off";

class CliEnsembleTest : public server::ServerFixture {
 protected:
  void SetUp() override {
    ServerFixture::SetUp();
    fs::create_directories(dir_ / "weather");
    fs::copy(fs::path(WXROUTE_DATA_DIR) / "polars", dir_ / "polars");
    fs::copy_file(
        fs::path(WXROUTE_TEST_DATA_DIR) / "weather" / "ensemble" / "gfs_ens3_caribbean.grib2",
        dir_ / "weather" / "ens3.grib2");
    std::ofstream(dir_ / "weather" / "ens3.json")
        << R"({"id": "ens3", "description": "d", "licence": "l", "files": [{"path": "ens3.grib2"}]})";
  }
  std::string Grib() const { return (dir_ / "weather" / "ens3.grib2").string(); }
};

TEST_F(CliEnsembleTest, LocalAndServedEnsemblesAgree) {
  const CliRun local =
      Wxroute(kRoute + " --local --threads 2 --members 2,0 --format json --weather " + Grib() +
              " --data-dir " + dir_.string());
  ASSERT_EQ(local.exit_code, 0) << local.err;
  const auto l = nlohmann::json::parse(local.out);
  ASSERT_EQ(l["members"].size(), 2u);
  EXPECT_EQ(l["members"][0]["number"], 0);
  EXPECT_EQ(l["members"][1]["number"], 2);
  EXPECT_TRUE(l["budget"].contains("weatherHours"));

  server::ServerConfig c = Config();
  c.data_dir = dir_.string();
  c.user_polar_dir = Path("user-polars");
  ASSERT_NO_FATAL_FAILURE(Start(c));
  const std::string server = " --server " + GrpcAddress();
  const CliRun served = Wxroute(kRoute + server + " --weather ens3 --members 0,2 --format json");
  ASSERT_EQ(served.exit_code, 0) << served.err;
  const auto s = nlohmann::json::parse(served.out);
  ASSERT_EQ(s["members"].size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(s["members"][i]["number"], l["members"][i]["number"]);
    EXPECT_EQ(s["members"][i]["voyageHours"], l["members"][i]["voyageHours"]) << i;
    EXPECT_EQ(s["members"][i]["halfWidthHours"], l["members"][i]["halfWidthHours"]) << i;
  }
  EXPECT_EQ(s["budget"], l["budget"]);
  EXPECT_EQ(s["arrival"]["p50Hours"], l["arrival"]["p50Hours"]);
  EXPECT_FALSE(s["runId"].get<std::string>().empty());

  // The table: every member, the budget's three terms and the verdict.
  const CliRun table = Wxroute(kRoute + server + " --weather ens3");
  ASSERT_EQ(table.exit_code, 0) << table.err;
  for (const char* text :
       {"ens3: 3 members, 3 arrived", "control", "member 2", "Uncertainty budget (hours, +-)",
        "numerical", "performance", "weather", "verdict", "dominates", "P +-5 % on member 0"}) {
    EXPECT_THAT(table.out, HasSubstr(text));
  }
  // A member the dataset lacks, from the server.
  const CliRun missing = Wxroute(kRoute + server + " --weather ens3 --members 0,9");
  EXPECT_EQ(missing.exit_code, 2) << missing.err;
  EXPECT_THAT(missing.err, HasSubstr("dataset ens3 has no member 9; its members are 0, 1, 2"));
}

// `--ensemble --format json` is the API's SolveEnsembleResponse, the same document through the
// server and with --local on the same data directory, but for what must differ between two runs:
// runId (the run log's id of the served run; a local run has none) and totalMs (wall-clock time
// from the first member's start to the last's end). Compared byte for byte after re-serialising
// with one formatter.
TEST_F(CliEnsembleTest, ServedAndLocalJsonAreOneDocument) {
  testing_support::ServerProcess server({"--data-dir", dir_.string()});
  ASSERT_GT(server.grpc_port(), 0) << server.log();
  const std::string route = kRoute + " --weather ens3 --members 0,2 --format json";
  const CliRun served = Wxroute(route + " --server " + server.address());
  ASSERT_EQ(served.exit_code, 0) << served.err;
  const CliRun local = Wxroute(route + " --local --data-dir " + dir_.string());
  ASSERT_EQ(local.exit_code, 0) << local.err;
  auto s = nlohmann::json::parse(served.out), l = nlohmann::json::parse(local.out);
  ASSERT_EQ(l["members"].size(), 2u);
  EXPECT_EQ(l["provenance"]["datasetId"], "ens3");
  EXPECT_FALSE(s["runId"].get<std::string>().empty());
  EXPECT_FALSE(l.contains("runId"));
  for (auto* j : {&s, &l}) {
    ASSERT_TRUE(j->contains("totalMs")) << j->dump().substr(0, 300);
    j->erase("runId");
    j->erase("totalMs");
  }
  EXPECT_EQ(s.dump(1), l.dump(1));
}

TEST_F(CliEnsembleTest, BadArgumentsExitWithTwo) {
  const std::string local = kRoute + " --local --weather " + Grib();
  for (const auto& [args, message] : {
           std::pair<std::string, std::string>{local + " --members 0,9",
                                               "has no member 9; its members are 0, 1, 2"},
           {local + " --members 1.5", "1.5 is not a member number"},
           {local + " --format gpx", "--format gpx is not available with --ensemble"},
           // --local refuses as the server does, with its message (api/route_api.h).
           {local + " --perf-fraction 0.9", "performance_fraction = 0.9 is not allowed"},
           {kRoute + " --local --weather uniform:tws=10,twd=90", "is not an ensemble dataset"},
       }) {
    const CliRun r = Wxroute(args);
    EXPECT_EQ(r.exit_code, 2) << args << ": " << r.err;
    EXPECT_THAT(r.err, HasSubstr(message)) << args;
  }
}

}  // namespace
}  // namespace wxroute
