// Ensemble routes through a real wxroute-server (docs/ensembles.md): SolveEnsemble over gRPC and
// POST /v1/routes:solveEnsemble over REST, on ensemble datasets in a data directory of the
// test's own: a GRIB file whose messages carry member numbers (three perturbed copies of the
// real GFS forecast, tests/data/weather/ensemble/README.md) and a per-member manifest whose three
// members are the same real forecast file. Checked: the datasets list their members; identical
// members give zero spread and the deterministic route's time; every number of the budget and
// the arrival distribution equals a hand computation from the per-member values of the same
// answer, and the performance solves equal SolveRoute at P (1 - f) and P (1 + f); member
// selection; a member the dataset lacks, a dataset that is not an ensemble and more members
// than the bound are refused before any work with a clear message; one run-log row per request.
#include <grpcpp/grpcpp.h>
#include <httplib.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "gmock/gmock.h"
#include "google/protobuf/util/json_util.h"
#include "gtest/gtest.h"
#include "nlohmann/json.hpp"
#include "server/run_log.h"
#include "server/server_config.h"
#include "server/wxroute_server.h"
#include "tests/ensemble_data_dir.h"
#include "tests/server_fixture.h"
#include "tests/server_test_support.h"
#include "tests/temp_dir.h"
#include "wxroute/v1/routing.grpc.pb.h"

namespace wxroute::server {
namespace {

namespace fs = std::filesystem;
using ::testing::ElementsAre;
using ::testing::HasSubstr;

// 26 N 72 W to 27 N 71 W, open sea east of the Bahamas (about 75 nm), leaving 2017-09-06T18Z,
// inside the members' 24 hours of wind.
v1::SolveRouteRequest CaribbeanRoute(const std::string& dataset) {
  v1::SolveRouteRequest r = Route(26.0, -72.0, 27.0, -71.0, 10, dataset);
  EXPECT_TRUE(
      google::protobuf::util::TimeUtil::FromString("2017-09-06T18:00:00Z", r.mutable_departure()));
  r.mutable_options()->set_land_resolution("off");
  return r;
}

// Type 7 percentile of sorted values.
double Percentile(const std::vector<double>& sorted, double p) {
  const double h = double(sorted.size() - 1) * p;
  const size_t lo = size_t(std::floor(h));
  const size_t hi = std::min(lo + 1, sorted.size() - 1);
  return sorted[lo] + (h - double(lo)) * (sorted[hi] - sorted[lo]);
}

class ServerEnsembleTest : public ServerFixture {
 protected:
  void SetUp() override {
    ServerFixture::SetUp();
    // Member 0 of same3 labelled "control" in its manifest.
    testing_support::WriteCaribbeanEnsembleData(dir_ / "data", "control");
    ASSERT_FALSE(HasFatalFailure());
    ServerConfig c = Config();
    c.data_dir = Path("data");
    c.user_polar_dir = Path("polars");
    c.queue_capacity = 16;
    c.drain_ms = 5000;
    Start(c);
    ASSERT_FALSE(HasFatalFailure());
    auto log = RunLog::Open(c.db_path);
    ASSERT_TRUE(log.ok()) << log.status();
    log_ = std::move(*log);
  }

  grpc::Status Ensemble(const v1::SolveEnsembleRequest& request,
                        v1::SolveEnsembleResponse* response) {
    grpc::ClientContext ctx;
    Prepare(&ctx, 120000);
    return stub_->SolveEnsemble(&ctx, request, response);
  }
  grpc::Status Solve(const v1::SolveRouteRequest& request, v1::SolveRouteResponse* response) {
    grpc::ClientContext ctx;
    Prepare(&ctx, 120000);
    return stub_->SolveRoute(&ctx, request, response);
  }
  RunRecord Run(const std::string& id) {
    auto r = log_->Get(id);
    EXPECT_TRUE(r.ok()) << r.status();
    return r.ok() ? *r : RunRecord{};
  }

  std::unique_ptr<RunLog> log_;
};

TEST_F(ServerEnsembleTest, DatasetsListTheirMembersControlFirst) {
  grpc::ClientContext ctx;
  Prepare(&ctx, 60000);
  v1::ListDatasetsResponse out;
  ASSERT_TRUE(stub_->ListDatasets(&ctx, {}, &out).ok());
  std::map<std::string, v1::DatasetInfo> by_id;
  for (const v1::DatasetInfo& d : out.datasets()) by_id[d.id()] = d;
  ASSERT_EQ(by_id.size(), 3u);
  EXPECT_THAT(by_id["ens3"].members(), ElementsAre(0, 1, 2));
  EXPECT_THAT(by_id["ens3"].member_labels(), ElementsAre("control", "member 1", "member 2"));
  EXPECT_THAT(by_id["same3"].members(), ElementsAre(0, 1, 2));
  EXPECT_TRUE(by_id["det"].members().empty());
  // The fields are the control's: 9 steps of 3 h for the GRIB ensemble.
  ASSERT_EQ(by_id["ens3"].fields_size(), 1);
  EXPECT_EQ(by_id["ens3"].fields(0).steps(), 9);
  // The same over REST.
  auto res = http_->Get("/v1/datasets");
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 200);
  const auto j = nlohmann::json::parse(res->body);
  bool found = false;
  for (const auto& d : j["datasets"]) {
    if (d["id"] == "ens3") {
      EXPECT_EQ(d["members"], nlohmann::json::array({0, 1, 2}));
      found = true;
    }
  }
  EXPECT_TRUE(found);
}

TEST_F(ServerEnsembleTest, IdenticalMembersHaveNoSpreadAndTheDeterministicTime) {
  v1::SolveRouteResponse det;
  ASSERT_TRUE(Solve(CaribbeanRoute("det"), &det).ok());
  ASSERT_TRUE(det.reachable());
  v1::SolveEnsembleRequest request;
  *request.mutable_route() = CaribbeanRoute("same3");
  v1::SolveEnsembleResponse out;
  const grpc::Status s = Ensemble(request, &out);
  ASSERT_TRUE(s.ok()) << s.error_message();
  ASSERT_EQ(out.members_size(), 3);
  for (const v1::EnsembleMemberRoute& m : out.members()) {
    ASSERT_TRUE(m.reachable()) << m.number();
    EXPECT_EQ(m.voyage_hours(), det.voyage_hours()) << "member " << m.number();
    ASSERT_TRUE(m.has_half_width_hours());
    EXPECT_EQ(m.half_width_hours(), det.error_bar().half_width_hours());
    ASSERT_EQ(m.waypoints_size(), det.waypoints_size());
    for (int i = 0; i < m.waypoints_size(); ++i) {
      EXPECT_EQ(m.waypoints(i).lat(), det.waypoints(i).lat());
      EXPECT_EQ(m.waypoints(i).lon(), det.waypoints(i).lon());
    }
  }
  EXPECT_EQ(out.arrival().arrived(), 3);
  EXPECT_EQ(out.arrival().sd_hours(), 0);
  EXPECT_EQ(out.arrival().p10_hours(), det.voyage_hours());
  EXPECT_EQ(out.arrival().p90_hours(), det.voyage_hours());
  EXPECT_EQ(out.budget().weather_hours(), 0);
  EXPECT_EQ(out.budget().numerical_hours(), det.error_bar().half_width_hours());
  EXPECT_THAT(out.members(0).label(), "control");
  EXPECT_THAT(out.members(1).label(), "member 1");
}

// Every number of the distribution and the budget from the members' values in the same answer.
TEST_F(ServerEnsembleTest, BudgetAndDistributionEqualTheHandComputation) {
  v1::SolveEnsembleRequest request;
  *request.mutable_route() = CaribbeanRoute("ens3");
  request.set_performance_fraction(0.1);
  v1::SolveEnsembleResponse out;
  const grpc::Status s = Ensemble(request, &out);
  ASSERT_TRUE(s.ok()) << s.error_message();
  ASSERT_EQ(out.members_size(), 3);
  std::vector<double> hours, bars;
  for (const v1::EnsembleMemberRoute& m : out.members()) {
    ASSERT_TRUE(m.reachable()) << m.number() << ": " << m.error();
    hours.push_back(m.voyage_hours());
    if (m.has_half_width_hours()) bars.push_back(m.half_width_hours());
  }
  // Member 1 blows 10 % harder than the control and member 2 10 % softer: three different times.
  EXPECT_NE(hours[0], hours[1]);
  EXPECT_NE(hours[0], hours[2]);
  const double mean = (hours[0] + hours[1] + hours[2]) / 3;
  double ss = 0;
  for (double h : hours) ss += (h - mean) * (h - mean);
  std::vector<double> sorted = hours;
  std::sort(sorted.begin(), sorted.end());
  const v1::ArrivalDistribution& a = out.arrival();
  EXPECT_EQ(a.members(), 3);
  EXPECT_EQ(a.arrived(), 3);
  EXPECT_NEAR(a.mean_hours(), mean, 1e-12);
  EXPECT_NEAR(a.sd_hours(), std::sqrt(ss / 2), 1e-12);
  // Type 7 over 3 members: h = 2 p; P10 = x1 + 0.2 (x2 - x1), P50 = x2, P90 = x2 + 0.8 (x3 - x2).
  EXPECT_NEAR(a.p10_hours(), sorted[0] + 0.2 * (sorted[1] - sorted[0]), 1e-12);
  EXPECT_NEAR(a.p10_hours(), Percentile(sorted, 0.1), 1e-12);
  EXPECT_EQ(a.p50_hours(), sorted[1]);
  EXPECT_NEAR(a.p90_hours(), sorted[1] + 0.8 * (sorted[2] - sorted[1]), 1e-12);
  EXPECT_EQ(a.earliest_hours(), sorted[0]);
  EXPECT_EQ(a.latest_hours(), sorted[2]);
  EXPECT_EQ(a.not_arrived_size(), 0);

  const v1::UncertaintyBudget& b = out.budget();
  ASSERT_EQ(bars.size(), 3u) << "every member has its error bar";
  std::vector<double> sorted_bars = bars;
  std::sort(sorted_bars.begin(), sorted_bars.end());
  EXPECT_EQ(b.numerical_hours(), sorted_bars[1]);  // the median of three
  EXPECT_NEAR(b.weather_hours(), (a.p90_hours() - a.p10_hours()) / 2, 1e-12);
  ASSERT_TRUE(b.has_performance_low_hours() && b.has_performance_high_hours());
  EXPECT_NEAR(b.performance_hours(),
              std::fabs(b.performance_low_hours() - b.performance_high_hours()) / 2, 1e-12);
  EXPECT_EQ(b.performance_fraction(), 0.1);
  EXPECT_EQ(b.performance_member(), 0);
  // The dominant term is the largest of the three.
  const std::vector<std::pair<std::string, double>> terms = {{"numerical", b.numerical_hours()},
                                                             {"performance", b.performance_hours()},
                                                             {"weather", b.weather_hours()}};
  const auto largest = std::max_element(terms.begin(), terms.end(),
                                        [](auto& x, auto& y) { return x.second < y.second; });
  EXPECT_EQ(b.dominant(), largest->first);
  EXPECT_THAT(b.verdict(), HasSubstr(largest->first + " dominates"));

  // The performance solves are the control's fine grid at P 0.9 and P 1.1, as SolveRoute has it.
  for (const auto& [scale, hours_at] :
       {std::pair{0.9, b.performance_low_hours()}, std::pair{1.1, b.performance_high_hours()}}) {
    v1::SolveRouteRequest r = CaribbeanRoute("ens3");  // routes the control
    r.set_performance_scale(scale);
    r.mutable_error_bars()->set_disabled(true);
    v1::SolveRouteResponse one;
    ASSERT_TRUE(Solve(r, &one).ok());
    EXPECT_EQ(one.voyage_hours(), hours_at) << "P " << scale;
  }
  // The control member is SolveRoute's answer on the same dataset.
  v1::SolveRouteResponse control;
  ASSERT_TRUE(Solve(CaribbeanRoute("ens3"), &control).ok());
  EXPECT_EQ(out.members(0).voyage_hours(), control.voyage_hours());

  // The corridor: a closed ring, also as a GeoJSON Polygon.
  ASSERT_GE(out.corridor_size(), 4);
  EXPECT_EQ(out.corridor(0).lat(), out.corridor(out.corridor_size() - 1).lat());
  const auto geo = nlohmann::json::parse(out.corridor_geojson());
  EXPECT_EQ(geo["geometry"]["type"], "Polygon");
  EXPECT_EQ(geo["geometry"]["coordinates"][0].size(), size_t(out.corridor_size()));

  // One run-log row.
  const RunRecord row = Run(out.run_id());
  EXPECT_EQ(row.method, "SolveEnsemble");
  EXPECT_EQ(row.status_code, "OK");
  ASSERT_TRUE(row.voyage_hours.has_value());
  EXPECT_EQ(*row.voyage_hours, a.p50_hours());
  EXPECT_EQ(row.dataset_id, "ens3");
  int64_t arcs = 0;
  for (const v1::EnsembleMemberRoute& m : out.members()) arcs += m.arcs_evaluated();
  EXPECT_EQ(row.arcs, arcs);
  EXPECT_GT(arcs, 0);
}

TEST_F(ServerEnsembleTest, MemberSelectionOverRest) {
  v1::SolveEnsembleRequest request;
  *request.mutable_route() = CaribbeanRoute("ens3");
  request.add_members(2);
  request.add_members(0);
  request.set_performance_fraction(0);
  auto res = http_->Post("/v1/routes:solveEnsemble", ToJson(request), "application/json");
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 200) << res->body;
  v1::SolveEnsembleResponse out;
  ASSERT_TRUE(google::protobuf::util::JsonStringToMessage(res->body, &out).ok());
  ASSERT_EQ(out.members_size(), 2);
  EXPECT_EQ(out.members(0).number(), 0);  // by number, whatever the order asked
  EXPECT_EQ(out.members(1).number(), 2);
  EXPECT_FALSE(out.budget().has_performance_hours()) << "f = 0 leaves the term out";
  EXPECT_EQ(out.budget().performance_fraction(), 0);
  EXPECT_EQ(Run(out.run_id()).transport, "http");
  // The JSON names are the API's.
  const auto j = nlohmann::json::parse(res->body);
  EXPECT_TRUE(j["budget"].contains("numericalHours"));
  EXPECT_TRUE(j["arrival"].contains("p50Hours"));
}

TEST_F(ServerEnsembleTest, RefusalsNameTheProblemBeforeAnyWork) {
  struct Case {
    std::string what;
    v1::SolveEnsembleRequest request;
    std::string message;
  };
  std::vector<Case> cases;
  {
    Case c{"missing member", {}, "dataset ens3 has no member 7; its members are 0, 1, 2"};
    *c.request.mutable_route() = CaribbeanRoute("ens3");
    c.request.add_members(0);
    c.request.add_members(7);
    cases.push_back(c);
  }
  {
    Case c{"over the bound", {}, "members lists 101 member numbers; at most 100 are allowed"};
    *c.request.mutable_route() = CaribbeanRoute("ens3");
    for (int i = 0; i <= 100; ++i) c.request.add_members(i);
    cases.push_back(c);
  }
  {
    Case c{"not an ensemble", {}, "dataset det is not an ensemble"};
    *c.request.mutable_route() = CaribbeanRoute("det");
    cases.push_back(c);
  }
  {
    Case c{"generated weather", {}, "is not an ensemble dataset"};
    *c.request.mutable_route() = CaribbeanRoute("uniform:tws=12,twd=90");
    cases.push_back(c);
  }
  {
    Case c{"fraction", {}, "performance_fraction = 0.7 is not allowed; use 0 to 0.5"};
    *c.request.mutable_route() = CaribbeanRoute("ens3");
    c.request.set_performance_fraction(0.7);
    cases.push_back(c);
  }
  {
    Case c{"twice", {}, "members: 1 appears twice"};
    *c.request.mutable_route() = CaribbeanRoute("ens3");
    c.request.add_members(1);
    c.request.add_members(1);
    cases.push_back(c);
  }
  {
    Case c{"no route", {}, "route is required"};
    cases.push_back(c);
  }
  {
    Case c{"bad route", {}, "route: dn_nm = -1 is not allowed"};
    *c.request.mutable_route() = CaribbeanRoute("ens3");
    c.request.mutable_route()->set_dn_nm(-1);
    cases.push_back(c);
  }
  for (const Case& c : cases) {
    v1::SolveEnsembleResponse out;
    const grpc::Status s = Ensemble(c.request, &out);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << c.what;
    EXPECT_THAT(s.error_message(), HasSubstr(c.message)) << c.what;
  }
  // Each refusal left its row, with no arcs solved.
  RunQuery q;
  q.status_code = "INVALID_ARGUMENT";
  q.page_size = 100;
  auto rows = log_->List(q);
  ASSERT_TRUE(rows.ok());
  EXPECT_EQ(rows->runs.size(), cases.size());
  for (const RunRecord& r : rows->runs) {
    EXPECT_EQ(r.method, "SolveEnsemble");
    EXPECT_EQ(r.arcs, 0);
  }
  // Over REST the same message, as JSON.
  auto res = http_->Post("/v1/routes:solveEnsemble", ToJson(cases[0].request), "application/json");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 400);
  EXPECT_THAT(res->body, HasSubstr("has no member 7"));
}

// A per-member manifest is loaded once and then served from the data cache (its key holds
// every member's files).
TEST_F(ServerEnsembleTest, APerMemberDatasetIsLoadedOnce) {
  v1::SolveEnsembleRequest request;
  *request.mutable_route() = CaribbeanRoute("same3");
  request.set_performance_fraction(0);
  request.mutable_route()->mutable_error_bars()->set_disabled(true);
  for (int i = 0; i < 3; ++i) {
    v1::SolveEnsembleResponse out;
    ASSERT_TRUE(Ensemble(request, &out).ok());
  }
  auto res = http_->Get("/metrics");
  ASSERT_TRUE(res);
  EXPECT_THAT(res->body, HasSubstr("wxroute_cache_misses_total{kind=\"dataset\"} 1\n"));
  EXPECT_THAT(res->body, HasSubstr("wxroute_cache_hits_total{kind=\"dataset\"} 2\n"));
}

// A deadline reaches every member: the server stops them and logs DEADLINE_EXCEEDED (a member
// left running would finish and log OK).
TEST_F(ServerEnsembleTest, ADeadlineStopsEveryMember) {
  v1::SolveEnsembleRequest request;
  *request.mutable_route() = Route(26.0, -72.0, 33.0, -66.0, 2, "same3");  // ~450 nm at d_n 2
  ASSERT_TRUE(google::protobuf::util::TimeUtil::FromString(
      "2017-09-06T18:00:00Z", request.mutable_route()->mutable_departure()));
  request.mutable_route()->mutable_options()->set_land_resolution("off");
  grpc::ClientContext ctx;
  Prepare(&ctx, 300);
  v1::SolveEnsembleResponse out;
  const grpc::Status s = stub_->SolveEnsemble(&ctx, request, &out);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED) << s.error_message();
  RunQuery q;
  q.method = "SolveEnsemble";
  for (int i = 0; i < 600; ++i) {  // the row is written when the last member job has stopped
    auto rows = log_->List(q);
    ASSERT_TRUE(rows.ok());
    if (!rows->runs.empty()) {
      EXPECT_EQ(rows->runs[0].status_code, "DEADLINE_EXCEEDED") << rows->runs[0].status_message;
      return;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  FAIL() << "no run-log row for the ensemble";
}

}  // namespace
}  // namespace wxroute::server
