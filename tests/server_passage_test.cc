// Passages over REST against a real wxroute-server in this process (loopback, port 0): via
// points in the request, the passage (via, spine, legs) and each waypoint's part in the answer,
// and bad via points refused with the core's message (the same as `wxroute route --local`).
#include <httplib.h>
#include <spdlog/spdlog.h>
#include <stdlib.h>

#include <filesystem>
#include <string>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "nlohmann/json.hpp"
#include "server/wxroute_server.h"
#include "tests/server_fixture.h"

namespace wxroute::server {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

class ServerPassageTest : public ServerFixture {
 protected:
  void SetUp() override {
    ServerFixture::SetUp();
    Start(Config());
  }
  // West of Tahiti to east of it, at d_n 5, through `via` (a JSON array).
  httplib::Result Solve(const std::string& from, const std::string& to, const std::string& via) {
    return http_->Post("/v1/routes:solve",
                       R"({"start":)" + from + R"(,"finish":)" + to +
                           R"(,"departure":"2000-07-01T00:00:00Z","datasetId":"tahiti-2000-07",)"
                           R"("dnNm":5,"via":)" +
                           via + "}",
                       "application/json");
  }
};

constexpr char kWest[] = R"({"lat":-17.65,"lon":-149.75})";
constexpr char kEast[] = R"({"lat":-17.65,"lon":-149.05})";

TEST_F(ServerPassageTest, AViaPointIsSailedThroughAndReported) {
  auto r = Solve(kWest, kEast, R"([{"lat":-17.95,"lon":-149.40}])");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  const auto j = nlohmann::json::parse(r->body);
  ASSERT_TRUE(j["reachable"].get<bool>()) << r->body;
  ASSERT_EQ(j["passage"]["via"].size(), 1u) << j["passage"].dump();
  EXPECT_DOUBLE_EQ(j["passage"]["via"][0]["lat"].get<double>(), -17.95);
  bool through = false;
  for (const auto& w : j["waypoints"]) {
    EXPECT_EQ(w.value("part", "lattice"), "lattice");  // open water: no legs
    through |= w["lat"].get<double>() == -17.95 && w["lon"].get<double>() == -149.40;
  }
  EXPECT_TRUE(through);
  EXPECT_FALSE(j["passage"].contains("departureLeg"));
}

TEST_F(ServerPassageTest, AHarbourGetsLegsWithTheirParts) {
  // Papeete's harbour front to Teahupoo: the lattice alone cannot get out (land_passage_test).
  auto r = Solve(R"({"lat":-17.535,"lon":-149.57})", R"({"lat":-17.85,"lon":-149.27})", "[]");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  const auto j = nlohmann::json::parse(r->body);
  ASSERT_TRUE(j["reachable"].get<bool>()) << r->body;
  const auto& p = j["passage"];
  ASSERT_TRUE(p.contains("departureLeg")) << p.dump();
  ASSERT_TRUE(p.contains("arrivalLeg")) << p.dump();
  EXPECT_GT(p["departureLeg"]["distanceNm"].get<double>(), 0);
  EXPECT_GT(p["departureLeg"]["hours"].get<double>(), 0);
  EXPECT_GE(p["departureLeg"]["points"].size(), 2u);
  EXPECT_EQ(j["waypoints"].front()["part"], "departure_leg");
  EXPECT_EQ(j["waypoints"].back()["part"], "arrival_leg");
}

TEST_F(ServerPassageTest, BadViaPointsAreRefusedNamingThePoint) {
  const std::pair<std::string, std::string> cases[] = {
      {R"([{"lat":95,"lon":-149.4}])", "via[0] latitude 95 is out of range"},
      {R"([{"lat":-17.9,"lon":-149.4},{"lat":-17.9,"lon":-149.4}])",
       "via[1] (-17.9, -149.4) is within 0.1 nm of via[0]"},
  };
  for (size_t i = 0; i < 2; ++i) {
    auto r = Solve(kWest, kEast, cases[i].first);
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 400) << r->body;
    EXPECT_THAT(r->body, HasSubstr(cases[i].second));
  }
  nlohmann::json many = nlohmann::json::array();
  for (int i = 0; i < 17; ++i) many.push_back({{"lat", -17.1 - 0.01 * i}, {"lon", -149.4}});
  auto r = Solve(kWest, kEast, many.dump());
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 400) << r->body;
  EXPECT_THAT(r->body, HasSubstr("17 via points given; at most 16 are allowed"));
}

}  // namespace
}  // namespace wxroute::server
