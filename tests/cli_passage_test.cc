// `wxroute route --via` as a user runs it (--local; the server's side is server_passage_test):
// the JSON passage and the waypoints' parts, the table's passage lines, bad via points refused.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>

#include "nlohmann/json.hpp"
#include "tests/process_support.h"

namespace {

using wxroute::testing_support::CliRun;
using wxroute::testing_support::Wxroute;

// West of Tahiti to east of it, forced south of Tahiti Iti.
const std::string kRoute =
    "route --from -17.65,-149.75 --to -17.65,-149.05 --depart 2000-07-01T00:00Z --dn 5 "
    "--weather tahiti-2000-07 --polar boeck-v2";

TEST(CliPassage, ViaPointsLocally) {
  const CliRun r = Wxroute(kRoute + " --local --via -17.95,-149.40 --format json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_TRUE(j["reachable"].get<bool>());
  ASSERT_EQ(j["passage"]["via"].size(), 1u);
  EXPECT_DOUBLE_EQ(j["passage"]["via"][0]["lat"].get<double>(), -17.95);
  EXPECT_DOUBLE_EQ(j["passage"]["via"][0]["lon"].get<double>(), -149.40);
  EXPECT_FALSE(j["passage"].contains("spine"));  // none: empty lists are left out
  bool through = false;
  for (const auto& w : j["waypoints"]) {
    EXPECT_EQ(w["part"], "lattice");
    through |= w["lat"].get<double>() == -17.95 && w["lon"].get<double>() == -149.40;
  }
  EXPECT_TRUE(through);
  // Two via points in order; the table names them.
  const CliRun t = Wxroute(kRoute + " --local --via -17.95,-149.40 --via -17.85,-149.10");
  ASSERT_EQ(t.exit_code, 0) << t.err;
  EXPECT_THAT(t.out, ::testing::HasSubstr("through 2 via point(s): (-17.9500, -149.4000), "
                                          "(-17.8500, -149.1000)"));
}

TEST(CliPassage, BadViaPointsExitWithTwo) {
  for (const auto& [via, message] :
       {std::pair<std::string, std::string>{"--via 95,1", "via[0] latitude 95 is out of range"},
        {"--via 1,2,3", "LAT,LON"},
        {"--via -17.65,-149.75", "within 0.1 nm of the start"}}) {
    const CliRun r = Wxroute(kRoute + " --local " + via);
    EXPECT_EQ(r.exit_code, 2) << via << ": " << r.err;
    EXPECT_THAT(r.err, ::testing::HasSubstr(message)) << via;
  }
}

}  // namespace
