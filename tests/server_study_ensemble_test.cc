// Departure planning through a real server (loopback, port 0): a study over departures x
// ensemble members x factors on the real-GFS-based member files of tests/data/weather/ensemble,
// run over gRPC and read over gRPC and REST. Identical members give the deterministic study,
// the report's every number is the hand computation from the stored per-result values, a study
// stopped and resumed on another server gives the same report, and bad member lists are refused
// before anything is stored.
#include <grpcpp/grpcpp.h>
#include <httplib.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "absl/strings/str_format.h"
#include "gmock/gmock.h"
#include "google/protobuf/util/time_util.h"
#include "gtest/gtest.h"
#include "nlohmann/json.hpp"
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

// Type 7 percentile of sorted values (+inf for members that did not arrive); NaN when it needs
// one of those.
double Percentile(const std::vector<double>& sorted, double p) {
  const double h = double(sorted.size() - 1) * p;
  const size_t lo = size_t(std::floor(h));
  const size_t hi = std::min(lo + 1, sorted.size() - 1);
  if (!std::isfinite(sorted[hi]) || !std::isfinite(sorted[lo]))
    return std::numeric_limits<double>::quiet_NaN();
  return sorted[lo] + (h - double(lo)) * (sorted[hi] - sorted[lo]);
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// 26 N 72 W to 27 N 71 W, open sea east of the Bahamas (about 75 nm); departures 18Z, 21Z, 00Z
// inside the members' 24 hours of wind.
v1::StudySpec CaribbeanStudy(const std::string& dataset) {
  v1::StudySpec s;
  s.mutable_start()->set_lat(26.0);
  s.mutable_start()->set_lon(-72.0);
  s.mutable_finish()->set_lat(27.0);
  s.mutable_finish()->set_lon(-71.0);
  EXPECT_TRUE(google::protobuf::util::TimeUtil::FromString("2017-09-06T18:00:00Z",
                                                           s.mutable_depart_from()));
  EXPECT_TRUE(
      google::protobuf::util::TimeUtil::FromString("2017-09-07T00:00:00Z", s.mutable_depart_to()));
  s.set_every_hours(3);
  for (double f : {0.95, 1.0, 1.05}) s.add_factors(f);
  for (double d : {8.0, 10.0, 12.0, 14.0}) s.add_ladder_nm(d);
  s.set_dataset_id(dataset);
  s.mutable_options()->set_land_resolution("off");
  return s;
}

class ServerStudyEnsembleTest : public ServerFixture {
 protected:
  void SetUp() override {
    ServerFixture::SetUp();
    // No label in same3's manifest: member 0 is "control" by default.
    testing_support::WriteCaribbeanEnsembleData(dir_ / "data");
    ASSERT_FALSE(HasFatalFailure());
    data_dir_ = Path("data");
  }

  void Start(const std::string& study_db) {
    ServerConfig c = Config();
    c.study_db_path = Path(study_db);
    c.data_dir = data_dir_;
    c.user_polar_dir = Path("polars");
    c.drain_ms = 5000;
    ServerFixture::Start(c);
  }

  // Runs the study (all departures, or `departures`) to the end of its RunStudy stream.
  grpc::Status Run(const v1::StudySpec& spec, std::string* id,
                   const std::vector<int32_t>& departures = {}) {
    v1::RunStudyRequest request;
    *request.mutable_spec() = spec;
    for (int32_t d : departures) request.add_departures(d);
    request.set_progress_only(true);
    grpc::ClientContext ctx;
    Prepare(&ctx, 300000);
    auto reader = stub_->RunStudy(&ctx, request);
    v1::StudyEvent e;
    while (reader->Read(&e)) {
      if (id) *id = e.study_id();
    }
    return reader->Finish();
  }
  v1::Study Get(const std::string& id) {
    v1::GetStudyRequest request;
    request.set_id(id);
    request.set_view("full");
    grpc::ClientContext ctx;
    Prepare(&ctx, 60000);
    v1::Study out;
    const grpc::Status s = stub_->GetStudy(&ctx, request, &out);
    EXPECT_TRUE(s.ok()) << s.error_message();
    return out;
  }
  std::vector<v1::StudySample> Results(const std::string& id) {
    std::vector<v1::StudySample> out;
    v1::ListStudyResultsRequest request;
    request.set_id(id);
    request.set_page_size(500);
    grpc::ClientContext ctx;
    Prepare(&ctx, 60000);
    v1::ListStudyResultsResponse page;
    const grpc::Status s = stub_->ListStudyResults(&ctx, request, &page);
    EXPECT_TRUE(s.ok()) << s.error_message();
    EXPECT_TRUE(page.next_page_token().empty());
    for (const auto& r : page.results())
      out.insert(out.end(), r.samples().begin(), r.samples().end());
    return out;
  }
  std::string Body(const std::string& path) {
    auto r = http_->Get(path);
    EXPECT_TRUE(r) << path;
    if (!r) return "";
    EXPECT_EQ(r->status, 200) << path << ": " << r->body;
    return r->body;
  }

  std::string data_dir_;
};

double FinestHours(const v1::StudySample& s) {
  const v1::StudyGrid* best = nullptr;
  for (const v1::StudyGrid& g : s.grids()) {
    if (!best || g.dn_nm() < best->dn_nm()) best = &g;
  }
  return best && best->has_voyage_hours() ? best->voyage_hours()
                                          : std::numeric_limits<double>::infinity();
}

TEST_F(ServerStudyEnsembleTest, IdenticalMembersGiveZeroSpreadAndTheDeterministicTimes) {
  Start("studies.db");
  v1::StudySpec ens = CaribbeanStudy("same3");
  ens.set_ensemble(true);  // every member of the dataset
  std::string ens_id, det_id;
  grpc::Status s = Run(ens, &ens_id);
  ASSERT_TRUE(s.ok()) << s.error_message();
  s = Run(CaribbeanStudy("det"), &det_id);
  ASSERT_TRUE(s.ok()) << s.error_message();
  const v1::Study e = Get(ens_id), d = Get(det_id);
  EXPECT_THAT(e.spec().members(), ElementsAre(0, 1, 2));  // filled in, and so in the id
  EXPECT_EQ(e.progress().state(), "done");
  EXPECT_EQ(e.progress().departures_done(), 3);
  EXPECT_EQ(e.progress().done(), 3 * 3 * 3 * 4);
  ASSERT_EQ(e.statistics().ensemble().departures_size(), 3);
  ASSERT_EQ(d.statistics().departures_size(), 3);
  for (int i = 0; i < 3; ++i) {
    const auto& ed = e.statistics().ensemble().departures(i);
    const auto& dd = d.statistics().departures(i);
    ASSERT_TRUE(dd.has_reference_hours());
    EXPECT_EQ(ed.arrival().arrived(), 3);
    EXPECT_EQ(ed.arrival().sd_hours(), 0);
    EXPECT_EQ(ed.arrival().p10_hours(), dd.reference_hours());
    EXPECT_EQ(ed.arrival().p50_hours(), dd.reference_hours());
    EXPECT_EQ(ed.arrival().p90_hours(), dd.reference_hours());
    EXPECT_EQ(ed.budget().weather_hours(), 0);
    EXPECT_EQ(ed.budget().numerical_hours(), dd.half_width_hours());
  }
  // The deterministic statistics of the ensemble study are its control member's: the
  // deterministic study's.
  ASSERT_EQ(e.statistics().factors_size(), 3);
  for (int f = 0; f < 3; ++f) {
    EXPECT_EQ(e.statistics().factors(f).mean_hours(), d.statistics().factors(f).mean_hours());
  }
  // Every member's every grid is the deterministic sample's.
  std::map<std::pair<int, int>, double> det_hours;
  for (const v1::StudySample& x : Results(det_id)) {
    det_hours[{x.departure(), x.factor_index()}] = FinestHours(x);
  }
  const auto samples = Results(ens_id);
  ASSERT_EQ(samples.size(), 27u);
  for (const v1::StudySample& x : samples) {
    EXPECT_EQ(FinestHours(x), (det_hours[{x.departure(), x.factor_index()}]))
        << x.departure() << " member " << x.member();
  }
}

TEST_F(ServerStudyEnsembleTest, TheReportIsTheHandComputationFromTheStoredResults) {
  Start("studies.db");
  v1::StudySpec spec = CaribbeanStudy("ens3");
  spec.add_members(2);
  spec.add_members(0);
  spec.add_members(1);
  std::string id;
  const grpc::Status s = Run(spec, &id);
  ASSERT_TRUE(s.ok()) << s.error_message();
  const v1::Study study = Get(id);
  const v1::EnsembleStudyStatistics& st = study.statistics().ensemble();
  EXPECT_THAT(st.members(), ElementsAre(0, 1, 2));
  EXPECT_DOUBLE_EQ(st.performance_fraction(), 0.05);

  // By hand, from the stored samples: (departure, member) -> P = 1 time and half-width; the
  // control's (member 0) time at 0.95 and 1.05.
  std::map<int, std::vector<double>> hours, widths;
  std::map<int, double> low, high;
  std::map<int, double> departure_hours;
  for (const v1::StudySample& x : Results(id)) {
    ASSERT_TRUE(x.has_member());
    departure_hours[x.departure()] =
        double(google::protobuf::util::TimeUtil::TimestampToMilliseconds(x.departure_time())) /
        3.6e6;
    if (x.factor() == 1.0) {
      hours[x.departure()].push_back(FinestHours(x));
      if (x.has_half_width_hours() && std::isfinite(FinestHours(x))) {
        widths[x.departure()].push_back(x.half_width_hours());
      }
    } else if (x.member() == 0) {
      (x.factor() < 1 ? low : high)[x.departure()] = FinestHours(x);
    }
  }
  ASSERT_EQ(hours.size(), 3u);
  ASSERT_EQ(st.departures_size(), 3);
  std::vector<std::pair<double, int>> p50_arrivals, p90_arrivals;
  std::vector<double> numerical, performance, weather;
  for (const auto& row : st.departures()) {
    const int d = row.departure();
    std::vector<double> sorted = hours[d];
    ASSERT_EQ(sorted.size(), 3u);
    std::sort(sorted.begin(), sorted.end());
    ASSERT_TRUE(std::isfinite(sorted.back())) << "every member arrives on this route";
    // The members differ (wind x 0.9, 1, 1.1): a real spread.
    EXPECT_LT(sorted.front(), sorted.back());
    const double p10 = Percentile(sorted, 0.1), p50 = Percentile(sorted, 0.5),
                 p90 = Percentile(sorted, 0.9);
    EXPECT_NEAR(row.arrival().p10_hours(), p10, 1e-9);
    EXPECT_NEAR(row.arrival().p50_hours(), p50, 1e-9);
    EXPECT_NEAR(row.arrival().p90_hours(), p90, 1e-9);
    const double mean = (sorted[0] + sorted[1] + sorted[2]) / 3;
    EXPECT_NEAR(row.arrival().mean_hours(), mean, 1e-9);
    EXPECT_NEAR(row.budget().weather_hours(), (p90 - p10) / 2, 1e-9);
    EXPECT_NEAR(row.budget().performance_hours(), std::fabs(low[d] - high[d]) / 2, 1e-9);
    EXPECT_NEAR(row.budget().performance_low_hours(), low[d], 1e-9);
    EXPECT_NEAR(row.budget().performance_high_hours(), high[d], 1e-9);
    ASSERT_FALSE(widths[d].empty());
    EXPECT_NEAR(row.budget().numerical_hours(), Median(widths[d]), 1e-9);
    const std::map<std::string, double> terms = {{"numerical", row.budget().numerical_hours()},
                                                 {"performance", row.budget().performance_hours()},
                                                 {"weather", row.budget().weather_hours()}};
    const auto top = std::max_element(terms.begin(), terms.end(),
                                      [](auto& a, auto& b) { return a.second < b.second; });
    EXPECT_EQ(row.budget().dominant(), top->first);
    p50_arrivals.push_back({departure_hours[d] + p50, d});
    p90_arrivals.push_back({departure_hours[d] + p90, d});
    numerical.push_back(row.budget().numerical_hours());
    performance.push_back(row.budget().performance_hours());
    weather.push_back(row.budget().weather_hours());
  }
  std::sort(p50_arrivals.begin(), p50_arrivals.end());
  std::sort(p90_arrivals.begin(), p90_arrivals.end());
  ASSERT_EQ(st.by_p50_size(), 3);
  ASSERT_EQ(st.by_p90_size(), 3);
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(st.by_p50(k), p50_arrivals[size_t(k)].second);
    EXPECT_EQ(st.by_p90(k), p90_arrivals[size_t(k)].second);
  }
  EXPECT_NEAR(st.summary().numerical_hours(), Median(numerical), 1e-9);
  EXPECT_NEAR(st.summary().performance_hours(), Median(performance), 1e-9);
  EXPECT_NEAR(st.summary().weather_hours(), Median(weather), 1e-9);

  // REST: the study page's figure and tables.
  EXPECT_THAT(study.figures(), ::testing::Contains("arrival_by_departure"));
  const std::string svg = Body("/v1/studies/" + id + "/figures/arrival_by_departure.svg");
  EXPECT_THAT(svg, HasSubstr("<svg"));
  EXPECT_THAT(svg, HasSubstr("Arrival distribution per departure"));
  const std::string ranking = Body("/v1/studies/" + id + "/figures/ranking.csv");
  EXPECT_THAT(ranking, ::testing::StartsWith("rank_p50,rank_p90,departure,"));
  EXPECT_THAT(ranking, HasSubstr("\n1,"));  // the first ranked departure
  const std::string budget = Body("/v1/studies/" + id + "/figures/budget.csv");
  EXPECT_THAT(budget, HasSubstr("\nsummary,,"));
  const std::string results = Body("/v1/studies/" + id + "/figures/results.csv");
  EXPECT_THAT(results, ::testing::StartsWith("departure,departure_utc,member,number,factor,"));
  // 3 departures x 3 members x 3 factors x 4 grids and the header.
  EXPECT_EQ(std::count(results.begin(), results.end(), '\n'), 109);
}

// A study stopped after its first departure (a shard), resumed on a restarted server, gives the
// report of the same study run in one go on a server of its own.
TEST_F(ServerStudyEnsembleTest, AResumedStudyGivesTheSameReport) {
  v1::StudySpec spec = CaribbeanStudy("ens3");
  spec.set_ensemble(true);
  std::string id, again;
  Start("resumed.db");
  grpc::Status s = Run(spec, &id, {0});
  ASSERT_TRUE(s.ok()) << s.error_message();
  EXPECT_EQ(Get(id).progress().departures_done(), 1);
  Stop();
  Start("resumed.db");
  s = Run(spec, &again);
  ASSERT_TRUE(s.ok()) << s.error_message();
  EXPECT_EQ(again, id);
  const v1::Study resumed = Get(id);
  EXPECT_EQ(resumed.progress().departures_done(), 3);
  std::map<std::string, std::string> resumed_tables;
  for (const char* t : {"ranking", "budget", "members", "results"}) {
    resumed_tables[t] = Body("/v1/studies/" + id + "/figures/" + t + ".csv");
  }
  Stop();
  Start("fresh.db");
  s = Run(spec, &again);
  ASSERT_TRUE(s.ok()) << s.error_message();
  EXPECT_EQ(again, id);
  const v1::Study fresh = Get(id);
  EXPECT_EQ(ToJson(fresh.statistics().ensemble()), ToJson(resumed.statistics().ensemble()));
  for (const char* t : {"ranking", "budget", "members"}) {
    EXPECT_EQ(Body("/v1/studies/" + id + "/figures/" + t + ".csv"), resumed_tables[t]) << t;
  }
  // The results' solve times differ between runs; their rows and voyage times do not.
  const std::string fresh_results = Body("/v1/studies/" + id + "/figures/results.csv");
  EXPECT_EQ(std::count(fresh_results.begin(), fresh_results.end(), '\n'),
            std::count(resumed_tables["results"].begin(), resumed_tables["results"].end(), '\n'));
}

TEST_F(ServerStudyEnsembleTest, BadMemberListsAreRefusedBeforeAnyWork) {
  Start("studies.db");
  auto refused = [&](v1::StudySpec spec, const std::string& expect) {
    std::string id;
    const grpc::Status s = Run(spec, &id);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << expect;
    EXPECT_THAT(s.error_message(), HasSubstr(expect));
    // And over REST.
    auto r = http_->Post("/v1/studies", ToJson(spec), "application/json");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 400) << r->body;
    EXPECT_THAT(r->body, HasSubstr(expect));
  };
  v1::StudySpec many = CaribbeanStudy("ens3");
  for (int m = 0; m < 101; ++m) many.add_members(m);
  refused(many, "at most 100");
  v1::StudySpec missing = CaribbeanStudy("ens3");
  missing.add_members(0);
  missing.add_members(7);
  refused(missing, "7");
  v1::StudySpec twice = CaribbeanStudy("ens3");
  twice.add_members(1);
  twice.add_members(1);
  refused(twice, "1 appears twice");
  v1::StudySpec det = CaribbeanStudy("det");
  det.set_ensemble(true);
  refused(det, "not an ensemble");
  v1::StudySpec generated = CaribbeanStudy("synthetic:seed=3");
  generated.set_ensemble(true);
  refused(generated, "not an ensemble dataset");
  v1::StudySpec no_one = CaribbeanStudy("ens3");
  no_one.set_ensemble(true);
  no_one.clear_factors();
  no_one.add_factors(0.9);
  no_one.add_factors(1.1);
  refused(no_one, "factors must include 1");
  v1::StudySpec fraction = CaribbeanStudy("ens3");
  fraction.set_ensemble(true);
  fraction.set_performance_fraction(0.1);
  refused(fraction, "needs the factors 0.9 and 1.1");
  // Nothing was stored.
  grpc::ClientContext ctx;
  Prepare(&ctx, 60000);
  v1::ListStudiesResponse list;
  ASSERT_TRUE(stub_->ListStudies(&ctx, {}, &list).ok());
  EXPECT_EQ(list.studies_size(), 0);
}

}  // namespace
}  // namespace wxroute::server
