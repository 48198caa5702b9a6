// Requests whose numbers used to overflow a count, exhaust memory or leave a request unanswered,
// against a real wxroute-server in this process (loopback, port 0), over REST and gRPC: each is
// refused with a clear message before any work, is logged, and leaves the server serving and able
// to shut down. A stored study that fails its checks (one an older version accepted) is marked
// failed at the next start instead of resuming, so it cannot crash-loop the server.
#include <grpcpp/grpcpp.h>
#include <httplib.h>
#include <spdlog/spdlog.h>
#include <stdlib.h>

#include <chrono>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "nlohmann/json.hpp"
#include "server/wxroute_server.h"
#include "store/study_store.h"
#include "tests/server_fixture.h"
#include "tests/server_test_support.h"
#include "wxroute/v1/routing.grpc.pb.h"

namespace wxroute::server {
namespace {

using store::StudyRow;
using store::StudyStore;

namespace fs = std::filesystem;
using ::testing::AnyOf;
using ::testing::HasSubstr;

// The reproducers of the hardening report: Moorea -> Hiva Oa on the ERA-Interim sample.
constexpr char kStudyBase[] =
    R"("start":{"lat":-17.53,"lon":-149.83},"finish":{"lat":-9.80,"lon":-139.03},)"
    R"("departFrom":"2000-07-01T00:00:00Z","datasetId":"tahiti-2000-07")";

std::string Study(const std::string& extra, const std::string& to = "2000-07-14T00:00:00Z") {
  return std::string("{") + kStudyBase + R"(,"departTo":")" + to + "\"," + extra + "}";
}

std::string Solve(const std::string& dn) {
  return R"({"start":{"lat":-17.53,"lon":-149.83},"finish":{"lat":-9.80,"lon":-139.03},)"
         R"("departure":"2000-07-01T00:00:00Z","datasetId":"tahiti-2000-07","dnNm":)" +
         dn + "}";
}

class ServerBadInputTest : public ServerFixture {
 protected:
  int RunCount() {
    auto r = http_->Get("/v1/runs?pageSize=1000");
    if (!r || r->status != 200) return -1;
    return int(nlohmann::json::parse(r->body).value("runs", nlohmann::json::array()).size());
  }
};

TEST_F(ServerBadInputTest, StudyNumbersThatOverflowAreRefusedBeforeTheyAreStored) {
  Start(Config());
  struct Case {
    std::string body, message;
  };
  const std::vector<Case> cases = {
      // every = 1e-300 h: 2.9e302 departures, an int64 overflow that used to pass the limit.
      {Study(R"("everyHours":1e-300)"), "at least 1 minute"},
      {Study(R"("everyHours":0.001)"), "at least 1 minute"},
      {Study(R"("everyHours":0.0028)"), "at least 1 minute"},
      // Hourly for 20 years: 175 321 departures, over the 100 000 allowed.
      {Study(R"("everyHours":1)", "2020-07-01T00:00:00Z"), "at most 100000 are allowed"},
      // Ladders that used to throw std::length_error / std::bad_alloc in the background.
      {Study(R"("everyHours":6,"ladderNm":[1e-300,2e-300,4e-300])"), "per-grid budget"},
      {Study(R"("everyHours":6,"ladderNm":[0.00001,0.00002,0.00004])"), "per-grid budget"},
      {Study(R"("everyHours":6,"ladderNm":[0.001,0.002,0.004])"), "per-grid budget"},
      {Study(R"("everyHours":6,"ladderNm":[1,2,4])"), "per-grid budget"},
      {Study(R"("everyHours":6,"options":{"halfWidthNm":1e300})"), "nm off the track"},
      {Study(
           R"("everyHours":6,"adaptive":{"enabled":true,"targetGci":0.01,"maxArcs":"9000000000000000000"})"),
       "adaptive arc budget"},
  };
  for (const Case& bad : cases) {
    auto r = http_->Post("/v1/studies", bad.body, "application/json");
    ASSERT_TRUE(r) << bad.body;
    EXPECT_EQ(r->status, 400) << bad.body << " -> " << r->body;
    EXPECT_THAT(r->body, HasSubstr(bad.message)) << bad.body;
  }
  // Nothing was stored, so nothing resumes at the next start.
  auto list = http_->Get("/v1/studies");
  ASSERT_TRUE(list);
  EXPECT_EQ(nlohmann::json::parse(list->body).value("studies", nlohmann::json::array()).size(), 0u);
  // The server is still serving.
  auto health = http_->Get("/healthz");
  ASSERT_TRUE(health);
  EXPECT_EQ(health->status, 200);
}

TEST_F(ServerBadInputTest, TinyGridSpacingsAreRefusedAndEveryRequestIsAnswered) {
  Start(Config());
  // 1e-300 overflowed the arc count, 3e-5 wrapped to ~7.2e18; each used to leave its request
  // thread waiting for good. More of them than there are HTTP threads and workers.
  const std::vector<std::string> spacings = {"1e-300", "1e-12", "1e-8", "1e-4", "3e-5", "0.01",
                                             "1e-300", "1e-12", "1e-8", "1e-4", "3e-5", "0.01"};
  for (const std::string& dn : spacings) {
    auto r = http_->Post("/v1/routes:solve", Solve(dn), "application/json");
    ASSERT_TRUE(r) << "dn " << dn << " was not answered";
    EXPECT_EQ(r->status, 429) << dn << ": " << r->body;
    EXPECT_THAT(r->body, HasSubstr("over the budget")) << dn;
    EXPECT_THAT(r->body, HasSubstr("the smallest d_n that fits")) << dn;
    EXPECT_THAT(r->body, ::testing::Not(HasSubstr("e+18 arcs"))) << "a wrapped count: " << r->body;
  }
  // gRPC too, with the ladder ratios and explicit grids as the other way in.
  for (const double dn : {1e-300, 3e-5}) {
    v1::SolveRouteRequest request = Route(-17.53, -149.83, -9.80, -139.03, dn, "tahiti-2000-07");
    grpc::ClientContext ctx;
    Prepare(&ctx, 30000);
    v1::SolveRouteResponse response;
    const grpc::Status s = stub_->SolveRoute(&ctx, request, &response);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << dn;
    EXPECT_THAT(s.error_message(), HasSubstr("over the budget"));
  }
  {
    v1::SolveRouteRequest request = Route(-17.53, -149.83, -9.80, -139.03, 10, "tahiti-2000-07");
    for (double r : {1.5, 2.0, 1e300, 1e301}) request.mutable_error_bars()->add_ladder_ratios(r);
    grpc::ClientContext ctx;
    Prepare(&ctx, 30000);
    v1::SolveRouteResponse response;
    const grpc::Status s = stub_->SolveRoute(&ctx, request, &response);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << s.error_message();
    EXPECT_THAT(s.error_message(), HasSubstr("at most 10"));
  }
  // Every one is in the run log, and the server still serves and solves.
  EXPECT_EQ(RunCount(), int(spacings.size()) + 3);
  auto health = http_->Get("/healthz");
  ASSERT_TRUE(health);
  EXPECT_EQ(health->status, 200);
  auto ok = http_->Post("/v1/routes:solve", Solve("20"), "application/json");
  ASSERT_TRUE(ok);
  EXPECT_EQ(ok->status, 200) << ok->body;
  // And it shuts down (the test would hang here if a request thread were stuck).
  Stop();
}

TEST_F(ServerBadInputTest, ArcWeatherIsCheckedAndReported) {
  Start(Config());
  {
    v1::SolveRouteRequest request = Route(-17.53, -149.83, -9.80, -139.03, 20, "tahiti-2000-07");
    request.mutable_options()->set_arc_weather("midpoint");
    grpc::ClientContext ctx;
    Prepare(&ctx, 30000);
    v1::SolveRouteResponse response;
    const grpc::Status s = stub_->SolveRoute(&ctx, request, &response);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << s.error_message();
    EXPECT_THAT(s.error_message(), HasSubstr("options.arc_weather"));
    EXPECT_THAT(s.error_message(), HasSubstr("use trapezoid"));
  }
  for (const std::string& scheme :
       {std::string(), std::string("start"), std::string("trapezoid")}) {
    v1::SolveRouteRequest request = Route(-17.53, -149.83, -9.80, -139.03, 20, "tahiti-2000-07");
    request.mutable_error_bars()->set_disabled(true);
    request.mutable_options()->set_arc_weather(scheme);
    grpc::ClientContext ctx;
    Prepare(&ctx, 30000);
    v1::SolveRouteResponse response;
    const grpc::Status s = stub_->SolveRoute(&ctx, request, &response);
    ASSERT_TRUE(s.ok()) << s.error_message();
    EXPECT_EQ(response.arc_weather(), scheme.empty() ? "trapezoid" : scheme);
    EXPECT_EQ(response.arc_model(), "hull");
  }
  {  // The paper's lattice takes the paper's start-node weather unless told otherwise.
    v1::SolveRouteRequest request = Route(-17.53, -149.83, -9.80, -139.03, 20, "tahiti-2000-07");
    request.mutable_error_bars()->set_disabled(true);
    request.mutable_options()->set_lattice("paper");
    grpc::ClientContext ctx;
    Prepare(&ctx, 30000);
    v1::SolveRouteResponse response;
    const grpc::Status s = stub_->SolveRoute(&ctx, request, &response);
    ASSERT_TRUE(s.ok()) << s.error_message();
    EXPECT_EQ(response.arc_weather(), "start");
    EXPECT_EQ(response.arc_model(), "paper");
  }
  Stop();
}

TEST_F(ServerBadInputTest, LandBoxesFarOutsideTheGlobeAreRefused) {
  Start(Config());
  for (const std::string bbox : {"400,-10,410,10", "-400,-10,-390,10", "-1000,-10,-900,10"}) {
    auto r = http_->Get("/v1/land?bbox=" + bbox + "&resolution=c");
    ASSERT_TRUE(r) << bbox;
    EXPECT_EQ(r->status, 400) << bbox << ": " << r->body;
    EXPECT_THAT(r->body, HasSubstr("-360..360")) << bbox;
  }
  // The rule of every box (ValidateBoundingBox): west < east, the antimeridian crossed by
  // running past it.
  auto inverted = http_->Get("/v1/land?bbox=170,-20,-170,-10&resolution=c");
  ASSERT_TRUE(inverted);
  EXPECT_EQ(inverted->status, 400) << inverted->body;
  EXPECT_THAT(inverted->body, HasSubstr("give the east edge plus 360"));
  auto flat = http_->Get("/v1/land?bbox=170,-20,190,-20&resolution=c");
  ASSERT_TRUE(flat);
  EXPECT_EQ(flat->status, 400) << flat->body;
  EXPECT_THAT(flat->body, HasSubstr("south < north is required"));
}

TEST_F(ServerBadInputTest, LandBoxesAcrossTheAntimeridianOrGreenwichAreServed) {
  Start(Config());
  // Fiji (the antimeridian at 180) and the Gulf of Guinea written in 0..360 longitudes (east
  // edge past 360, refused before the one box rule).
  for (const std::string bbox : {"176,-22,186,-15", "-184,-22,-174,-15", "350,0,370,10"}) {
    auto r = http_->Get("/v1/land?bbox=" + bbox + "&resolution=c");
    ASSERT_TRUE(r) << bbox;
    EXPECT_EQ(r->status, 200) << bbox << ": " << r->body;
    const auto j = nlohmann::json::parse(r->body, nullptr, false);
    ASSERT_TRUE(j.is_object()) << r->body;
    EXPECT_FALSE(j["features"].empty()) << bbox;
  }
}

TEST_F(ServerBadInputTest, AStoredStudyThatFailsItsChecksIsMarkedFailedNotResumed) {
  // What an older version stored for the `everyHours: 1e-300` reproducer: state running, so
  // every start would resume it (and crash).
  const std::string id = "0123456789abcdef0123456789abcdef";
  {
    auto store = StudyStore::Open((dir_ / "studies.db").string());
    ASSERT_TRUE(store.ok()) << store.status();
    StudyRow row;
    row.id = id;
    row.spec_json = Study(R"("everyHours":1e-300,"factors":[1],"ladderNm":[10,15,20])");
    row.origin = "server";
    row.state = "running";
    ASSERT_TRUE((*store)->CreateIfAbsent(row).ok());
    StudyRow tiny = row;
    tiny.id = "fedcba9876543210fedcba9876543210";
    tiny.spec_json = Study(R"("everyHours":6,"factors":[1],"ladderNm":[1e-300,2e-300,4e-300])");
    ASSERT_TRUE((*store)->CreateIfAbsent(tiny).ok());
  }
  Start(Config());
  for (const std::string& study : {id, std::string("fedcba9876543210fedcba9876543210")}) {
    std::string state;
    nlohmann::json j;
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while (std::chrono::steady_clock::now() < until) {
      auto r = http_->Get("/v1/studies/" + study);
      ASSERT_TRUE(r);
      j = nlohmann::json::parse(r->body, nullptr, false);
      state = j["progress"].value("state", "");
      if (state == "failed") break;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    EXPECT_EQ(state, "failed") << j.dump();
  }
  Stop();
  auto store = StudyStore::Open((dir_ / "studies.db").string());
  ASSERT_TRUE(store.ok());
  auto row = (*store)->Get(id);
  ASSERT_TRUE(row.ok());
  EXPECT_EQ(row->state, "failed");
  EXPECT_THAT(row->error, AnyOf(HasSubstr("at least 1 minute"), HasSubstr("departures")));
}

}  // namespace
}  // namespace wxroute::server
