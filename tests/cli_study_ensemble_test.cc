// `wxroute study --ensemble` as a user runs it: in process (a shard, then resume) and on a real
// wxroute-server process on loopback, on the three real-GFS-based GRIB members of
// tests/data/weather/ensemble; the reports agree, and bad member lists are refused before any
// work.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <string>

#include "store/study_store.h"
#include "tests/process_support.h"

namespace {

namespace fs = std::filesystem;
using testing::HasSubstr;
using wxroute::testing_support::CliRun;
using wxroute::testing_support::ReadFile;
using wxroute::testing_support::ScopedTempDir;
using wxroute::testing_support::ServerProcess;
using wxroute::testing_support::StudyIdFrom;
using wxroute::testing_support::WxrouteWithin;

constexpr char kEnsFile[] = "gfs_ens3_caribbean.grib2";

// 26 N 72 W to 27 N 71 W, departures 18Z, 21Z and 00Z on members 0, 1, 2 (wind x 1, 1.1, 0.9).
std::string Study(const std::string& weather) {
  return "study --from 26,-72 --to 27,-71 --weather " + weather +
         " --depart-from 2017-09-06T18:00Z --depart-to 2017-09-07T00:00Z --every 3h --factors "
         "0.95,1,1.05 --ladder 8,10,12,14 --land off";
}

class CliStudyEnsemble : public ::testing::Test {
 protected:
  void SetUp() override {
    data_ = dir_ + "/data";
    fs::create_directories(data_ + "/weather");
    fs::copy(fs::path(WXROUTE_DATA_DIR) / "polars", data_ + "/polars");
    fs::copy_file(fs::path(WXROUTE_TEST_DATA_DIR) / "weather" / "ensemble" / kEnsFile,
                  data_ + "/weather/" + kEnsFile);
    std::ofstream(data_ + "/weather/ens3.json")
        << R"({"id": "ens3", "description": "3 members", "licence": "public domain, NOAA",)"
        << R"( "files": [{"path": ")" << kEnsFile << R"("}]})";
  }
  const ScopedTempDir tmp_;
  const std::string dir_ = tmp_.path();
  std::string data_;
};

TEST_F(CliStudyEnsemble, LocalShardThenResumeAndAServerGiveOneReport) {
  const std::string local = Study(data_ + "/weather/ens3.json") +
                            " --ensemble --local --data-dir " + data_ + " --parallel 2";
  // Half the departures, then the rest by resume: a study stopped and resumed.
  CliRun r = WxrouteWithin(local + " --shard 0/2 --store " + dir_ + "/a.db --out " + dir_ + "/a");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("3 departures x 3 members x 3 factors x 4 grids; 2 departures"));
  const std::string id = StudyIdFrom(r.err);
  ASSERT_FALSE(id.empty()) << r.err;
  r = WxrouteWithin("study resume " + id + " --local --data-dir " + data_ + " --store " + dir_ +
                    "/a.db --out " + dir_ + "/a");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("1 departures to solve"));
  EXPECT_THAT(r.out, HasSubstr("Departures by P50 arrival (3 ranked of 3)"));
  EXPECT_THAT(r.out, HasSubstr("Uncertainty budget: "));
  // In one go, in another store.
  r = WxrouteWithin(local + " --store " + dir_ + "/b.db --out " + dir_ + "/b");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(StudyIdFrom(r.err), id);
  for (const char* f : {"report.txt", "ranking.csv", "budget.csv", "members.csv",
                        "arrival_by_departure.svg", "arrival_by_departure.csv"}) {
    const std::string a = ReadFile(dir_ + "/a/" + f);
    EXPECT_FALSE(a.empty()) << f;
    EXPECT_EQ(a, ReadFile(dir_ + "/b/" + f)) << f;
  }
  // On a server: the dataset by id, the members listed by the server.
  ServerProcess server({"--data-dir", data_});
  ASSERT_GT(server.grpc_port(), 0) << server.log();
  r = WxrouteWithin(Study("ens3") + " --ensemble --server " + server.address() + " --store " +
                    dir_ + "/c.db --out " + dir_ + "/c");
  ASSERT_EQ(r.exit_code, 0) << r.err << server.log();
  EXPECT_FALSE(StudyIdFrom(r.err).empty()) << r.err;  // its own id: the weather is named "ens3"
  for (const char* f : {"ranking.csv", "budget.csv", "members.csv"}) {
    EXPECT_EQ(ReadFile(dir_ + "/c/" + f), ReadFile(dir_ + "/b/" + f)) << f;
  }
}

TEST_F(CliStudyEnsemble, BadMemberListsAreRefusedBeforeAnyWork) {
  const std::string local = Study(data_ + "/weather/ens3.json") + " --local --data-dir " + data_ +
                            " --store " + dir_ + "/s.db";
  CliRun r = WxrouteWithin(local + " --members 0,7");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("has no member 7; its members are 0,1,2"));
  r = WxrouteWithin(local + " --members 0,1.5");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("1.5 is not a member number"));
  r = WxrouteWithin(local + " --members 1,1");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("1 appears twice"));
  r = WxrouteWithin(local + " --perf-fraction 0.05");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("add --ensemble"));
  std::string no_one = local;
  no_one.replace(no_one.find("0.95,1,1.05"), 11, "0.9,1.1");
  r = WxrouteWithin(no_one + " --ensemble");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("factors must include 1"));
  r = WxrouteWithin(Study("synthetic:seed=3") + " --ensemble --local --store " + dir_ + "/s.db");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("not an ensemble"));
  // Nothing was stored.
  auto store = wxroute::store::StudyStore::Open(dir_ + "/s.db");
  ASSERT_TRUE(store.ok()) << store.status();
  EXPECT_TRUE((*store)->List()->empty());
}

}  // namespace
