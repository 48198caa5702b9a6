// Studies, the wind field, land and isochrones on a real wxroute-server in this process (loopback,
// port 0): the RunStudy stream against the core, the REST studies API with statistics and
// figures, bad input refused before any work, and a study that resumes after a restart with
// nothing solved twice.
#include <grpcpp/grpcpp.h>
#include <httplib.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <map>
#include <numbers>
#include <string>
#include <thread>

#include "api/study_convert.h"
#include "core/common/time_utc.h"
#include "core/land/coastline.h"
#include "core/polar/polar_catalog.h"
#include "core/study/study.h"
#include "core/weather/dataset.h"
#include "gmock/gmock.h"
#include "google/protobuf/util/json_util.h"
#include "google/protobuf/util/time_util.h"
#include "gtest/gtest.h"
#include "nlohmann/json.hpp"
#include "server/run_log.h"
#include "server/wxroute_server.h"
#include "store/study_store.h"
#include "tests/server_fixture.h"
#include "tests/server_test_support.h"
#include "tests/temp_dir.h"
#include "wxroute/v1/routing.grpc.pb.h"

namespace wxroute::server {
namespace {

using store::StudyStore;

namespace fs = std::filesystem;
using ::google::protobuf::util::TimeUtil;
using ::testing::HasSubstr;
using Clock = std::chrono::steady_clock;

class ServerStudyTest : public ServerFixture {
 protected:
  // Reads a RunStudy stream to its end.
  grpc::Status Stream(const v1::RunStudyRequest& request, std::vector<v1::StudyEvent>* events) {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(120));
    auto reader = stub_->RunStudy(&ctx, request);
    v1::StudyEvent e;
    while (reader->Read(&e)) events->push_back(e);
    return reader->Finish();
  }
  nlohmann::json GetJson(const std::string& path, int* status = nullptr) {
    auto r = http_->Get(path);
    EXPECT_TRUE(r) << path;
    if (!r) return {};
    if (status) *status = r->status;
    return nlohmann::json::parse(r->body, nullptr, false);
  }
  // Polls GET /v1/studies/{id} until the state is final (at most `seconds`).
  nlohmann::json WaitDone(const std::string& id, int seconds = 120) {
    nlohmann::json j;
    const auto until = Clock::now() + std::chrono::seconds(seconds);
    while (Clock::now() < until) {
      j = GetJson("/v1/studies/" + id);
      const std::string state = j["progress"].value("state", "");
      if (state == "done" || state == "failed" || state == "cancelled") return j;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    ADD_FAILURE() << "study " << id << " did not finish: " << j.dump();
    return j;
  }
  double Metric(const std::string& line_prefix) {
    auto r = http_->Get("/metrics");
    if (!r) return -1;
    std::istringstream in(r->body);
    std::string line;
    while (std::getline(in, line)) {
      if (line.rfind(line_prefix + " ", 0) == 0) return std::stod(line.substr(line_prefix.size()));
    }
    return -1;
  }
};

// Specs stored before the arc model and estimator existed (as the server wrote them then) read
// back with their meaning and id: no arc model or estimator named means the lattice's arcs and
// the ladder's estimator; a row without a lattice is the paper's (three grids: Celik's GCI).
TEST(StoredStudySpec, OldRowsKeepTheirMeaningAndId) {
  const std::string common =
      R"("start":{"lat":-17.53,"lon":-149.83},"finish":{"lat":-9.8,"lon":-139.03},)"
      R"("departFrom":"2000-07-01T00:00:00Z","departTo":"2000-07-01T18:00:00Z","everyHours":6,)"
      R"("factors":[0.9,1,1.1],"datasetId":"tahiti-2000-07","polarId":"boeck-v2",)";
  const std::string converging =
      "{" + common +
      R"("ladderNm":[10,12.5,15,17.5,20],"options":{"landResolution":"i","maxSnapNm":10,)"
      R"("lattice":"converging"}})";
  auto spec = api::StudySpecFromStoredJson(converging);
  ASSERT_TRUE(spec.ok()) << spec.status();
  EXPECT_FALSE(spec->arc_model.has_value());
  EXPECT_FALSE(spec->estimator.has_value());
  EXPECT_EQ(StudyArcModel(*spec), ArcModel::kHull);
  EXPECT_EQ(StudyEstimator(*spec), ErrorEstimator::kLeastSquares);
  EXPECT_THAT(StudySpecCanonical(*spec),
              ::testing::StartsWith("wxroute-study-v2|lattice=converging|start="));
  EXPECT_THAT(StudySpecCanonical(*spec), ::testing::EndsWith("|adaptive=0,-,0,0"));
  // Written again, it is the same text: defaults are not written.
  v1::StudySpec again;
  api::StudySpecToProto(*spec, &again);
  EXPECT_TRUE(again.estimator().empty());
  EXPECT_EQ(again.options().arc_model(), v1::ARC_MODEL_UNSPECIFIED);
  auto reread = api::StudySpecFromStoredJson(api::ProtoToJson(again));
  ASSERT_TRUE(reread.ok());
  EXPECT_EQ(StudyId(*reread), StudyId(*spec));

  const std::string before_lattice = "{" + common +
                                     R"("ladderNm":[10,15,20],"options":{"landResolution":"i",)"
                                     R"("maxSnapNm":10}})";
  auto paper = api::StudySpecFromStoredJson(before_lattice);
  ASSERT_TRUE(paper.ok()) << paper.status();
  EXPECT_EQ(paper->lattice, Lattice::kPaper);
  EXPECT_EQ(StudyArcModel(*paper), ArcModel::kPaper);
  EXPECT_EQ(StudyEstimator(*paper), ErrorEstimator::kCelikGci);
  EXPECT_THAT(StudySpecCanonical(*paper), ::testing::StartsWith("wxroute-study-v1|start="));

  // A new spec naming non-defaults stores and reads them back.
  v1::StudySpec named = again;
  named.set_estimator("gci3");
  named.mutable_options()->set_arc_model(v1::ARC_MODEL_PAPER);
  auto with = api::StudySpecFromStoredJson(api::ProtoToJson(named));
  ASSERT_TRUE(with.ok()) << with.status();
  EXPECT_EQ(with->estimator, ErrorEstimator::kCelikGci);
  EXPECT_EQ(with->arc_model, ArcModel::kPaper);
  EXPECT_NE(StudyId(*with), StudyId(*spec));
  // And bad values are refused with the allowed ones named.
  named.set_estimator("gci9");
  auto bad = api::StudySpecFromProto(named, StudyLimits{});
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(bad.status().message(), HasSubstr("least_squares"));
  named.set_estimator("");
  named.mutable_options()->set_arc_model(static_cast<v1::ArcModel>(7));
  bad = api::StudySpecFromProto(named, StudyLimits{});
  EXPECT_THAT(bad.status().message(), HasSubstr("ARC_MODEL_HULL"));
}

TEST_F(ServerStudyTest, ShardStreamEqualsTheCoreAndIsNeverSolvedTwice) {
  Start(Config());
  v1::RunStudyRequest request;
  *request.mutable_spec() = TahitiStudy(4);
  request.add_departures(0);
  request.add_departures(2);
  std::vector<v1::StudyEvent> events;
  ASSERT_TRUE(Stream(request, &events).ok());
  std::map<int, v1::StudyDepartureResult> results;
  for (const auto& e : events) {
    if (e.has_result()) results[e.result().departure()] = e.result();
  }
  ASSERT_EQ(results.size(), 2u);
  ASSERT_TRUE(events.back().has_progress());
  EXPECT_EQ(events.back().progress().state(), "done");
  EXPECT_EQ(events.back().progress().done(), 2 * 3 * 5);
  EXPECT_EQ(events.back().progress().total(), 2 * 3 * 5);

  // The same departures solved by the core here agree to the bit.
  StudyLimits limits;
  auto spec = api::StudySpecFromProto(request.spec(), limits);
  ASSERT_TRUE(spec.ok()) << spec.status();
  auto polar = LoadPolar("boeck-v2", WXROUTE_DATA_DIR);
  auto dataset = LoadDataset("tahiti-2000-07", WXROUTE_DATA_DIR);
  ASSERT_TRUE(polar.ok() && dataset.ok());
  Router router;
  const StudyContext ctx{&*polar, (*dataset)->weather().get(), &router, 1, {}};
  for (int d : {0, 2}) {
    auto local = SolveStudyDeparture(*spec, d, ctx);
    ASSERT_TRUE(local.ok()) << local.status();
    const auto& served = results[d];
    EXPECT_FALSE(served.stored());
    ASSERT_EQ(served.samples_size(), 3);
    for (int f = 0; f < 3; ++f) {
      const StudySample s = api::StudySampleFromProto(served.samples(f));
      ASSERT_EQ(s.grids.size(), 5u);
      for (size_t g = 0; g < 5; ++g) {
        EXPECT_EQ(s.grids[g].voyage_hours, (*local)[size_t(f)].grids[g].voyage_hours);
        EXPECT_EQ(s.grids[g].dn_nm, (*local)[size_t(f)].grids[g].dn_nm);
      }
      // The sample's bar as streamed is the core's on the same grids.
      const SampleBar bar = ComputeSampleBar((*local)[size_t(f)], StudyEstimator(*spec));
      EXPECT_EQ(served.samples(f).estimator(), "least_squares");
      EXPECT_EQ(served.samples(f).bar_class(), BarClassName(bar.bar_class));
      if (std::isfinite(bar.half_width_hours)) {
        EXPECT_EQ(served.samples(f).half_width_hours(), bar.half_width_hours);
      } else {
        EXPECT_FALSE(served.samples(f).has_half_width_hours());
      }
    }
  }
  // Asked again (as after a client retry): everything comes from the store.
  const double solved_before = Metric("wxroute_study_departures_total{source=\"solved\"}");
  EXPECT_EQ(solved_before, 2);
  events.clear();
  ASSERT_TRUE(Stream(request, &events).ok());
  int stored = 0;
  for (const auto& e : events) stored += e.has_result() && e.result().stored();
  EXPECT_EQ(stored, 2);
  EXPECT_EQ(Metric("wxroute_study_departures_total{source=\"solved\"}"), 2);
  EXPECT_EQ(Metric("wxroute_study_departures_total{source=\"stored\"}"), 2);
  // The same spec posted as a server study: it takes over the stored shards and solves the rest
  // (departures 1 and 3), and is now the server's (it would resume after a restart).
  auto posted = http_->Post("/v1/studies", ToJson(request.spec()), "application/json");
  ASSERT_TRUE(posted);
  ASSERT_EQ(posted->status, 202) << posted->body;
  const auto study = WaitDone(nlohmann::json::parse(posted->body)["id"]);
  EXPECT_EQ(study["progress"]["departuresDone"], "4");
  EXPECT_EQ(Metric("wxroute_study_departures_total{source=\"solved\"}"), 4);
  {
    auto store = StudyStore::Open((dir_ / "studies.db").string());
    ASSERT_TRUE(store.ok());
    EXPECT_EQ((*store)->Get(study["id"])->origin, "server");
  }
  // One run-log row per RunStudy call, and one for the POST.
  const auto runs = GetJson("/v1/runs?pageSize=10");
  int run_study = 0, start_study = 0;
  for (const auto& r : runs["runs"]) {
    if (r["method"] != "RunStudy" && r["method"] != "StartStudy") continue;
    (r["method"] == "RunStudy" ? run_study : start_study) += 1;
    EXPECT_EQ(r.value("routeKey", ""),
              MakeRouteKey(request.spec().start().lat(), request.spec().start().lon(),
                           request.spec().finish().lat(), request.spec().finish().lon()))
        << r.dump();
    // The study's discretisation and estimator, as the run log records them.
    EXPECT_EQ(r.value("lattice", ""), "converging") << r.dump();
    EXPECT_EQ(r.value("arcModel", ""), "hull") << r.dump();
    EXPECT_EQ(r.value("estimator", ""), "least_squares") << r.dump();
    EXPECT_EQ(r.value("ladderGrids", 0), 5) << r.dump();
  }
  EXPECT_EQ(run_study, 2);
  EXPECT_EQ(start_study, 1);
}

TEST_F(ServerStudyTest, RestStudyRunsWithStatisticsAndFigures) {
  Start(Config());
  const std::string body = ToJson(TahitiStudy(3));
  auto r = http_->Post("/v1/studies", body, "application/json");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 202) << r->body;
  const auto created = nlohmann::json::parse(r->body);
  const std::string id = created["id"];
  EXPECT_EQ(id.size(), 32u);
  const auto done = WaitDone(id);
  EXPECT_EQ(done["progress"]["done"], "45");  // int64 as a JSON string
  // The dataset version it ran on (a shipped dataset is its own version), in the listing too.
  EXPECT_EQ(done.value("datasetVersion", ""), "tahiti-2000-07") << done.dump().substr(0, 400);
  EXPECT_EQ(GetJson("/v1/studies")["studies"][0].value("datasetVersion", ""), "tahiti-2000-07");
  EXPECT_EQ(done["progress"]["departuresDone"], "3");
  ASSERT_EQ(done["statistics"]["factors"].size(), 3u);
  for (const auto& f : done["statistics"]["factors"]) {
    EXPECT_EQ(f["n"], 3);
    EXPECT_GT(f["meanHours"].get<double>(), 150);
  }
  EXPECT_GT(done["statistics"]["factors"][0]["meanHours"].get<double>(),
            done["statistics"]["factors"][2]["meanHours"].get<double>());  // slower boat, longer
  EXPECT_DOUBLE_EQ(done["statistics"]["factors"][1]["nondimMean"].get<double>(), 1.0);
  EXPECT_EQ(done["statistics"]["gci"]["cases"].size(), 5u);
  // The study's own error bars: the least squares over the five grids, at P = 1.0.
  const auto& bars = done["statistics"]["errorBars"];
  EXPECT_EQ(bars["estimator"], "least_squares") << bars.dump();
  EXPECT_EQ(bars.value("departures", 0), 3) << bars.dump();
  int classes = 0;
  for (const auto& [name, n] : bars["classes"].items()) classes += n.get<int>();
  EXPECT_EQ(classes, 3) << bars.dump();
  EXPECT_EQ(bars["samplesNoBar"].value("none", 0) + bars["samplesNoBar"].value("no_route", 0), 9)
      << bars.dump();
  if (bars.value("departuresWithBar", 0) > 0) {
    EXPECT_GT(bars["medianHalfWidthFraction"].get<double>(), 0) << bars.dump();
    EXPECT_LT(bars["medianHalfWidthFraction"].get<double>(), 1) << bars.dump();
  }
  // At the reference factor the samples with a bar are the departures with one.
  EXPECT_EQ(done["statistics"]["factors"][1].value("barN", 0), bars.value("departuresWithBar", 0))
      << done["statistics"]["factors"][1].dump();
  // The same spec again is the same study (already done: nothing to run).
  auto again = http_->Post("/v1/studies", body, "application/json");
  ASSERT_TRUE(again);
  EXPECT_EQ(nlohmann::json::parse(again->body)["id"], id);
  EXPECT_EQ(nlohmann::json::parse(again->body)["progress"]["state"], "done");
  // Full view and results pages.
  const auto full = GetJson("/v1/studies/" + id + "?view=full");
  EXPECT_EQ(full["statistics"]["departures"].size(), 3u);
  EXPECT_EQ(full["statistics"]["departures"][0]["estimator"], "least_squares");
  EXPECT_TRUE(full["statistics"]["departures"][0].contains("barClass"));
  const auto page = GetJson("/v1/studies/" + id + "/results?pageSize=2");
  ASSERT_EQ(page["results"].size(), 2u);
  EXPECT_EQ(page["results"][0]["samples"].size(), 3u);
  for (const auto& sample : page["results"][0]["samples"]) {
    EXPECT_EQ(sample["grids"].size(), 5u);
    EXPECT_EQ(sample["estimator"], "least_squares");
    EXPECT_EQ(sample.contains("halfWidthHours"), sample["noBar"] == "none") << sample.dump();
  }
  // The stored spec names neither an arc model nor an estimator (the defaults).
  EXPECT_FALSE(done["spec"].contains("estimator")) << done["spec"].dump();
  EXPECT_FALSE(done["spec"]["options"].contains("arcModel")) << done["spec"].dump();
  EXPECT_EQ(page["nextPageToken"], "2");
  const auto rest = GetJson("/v1/studies/" + id + "/results?pageSize=2&pageToken=2");
  EXPECT_EQ(rest["results"].size(), 1u);
  EXPECT_FALSE(rest.contains("nextPageToken"));
  // Figures and tables.
  for (const char* name :
       {"vt_vs_factor", "nondim_vs_factor", "nondim_sd_vs_factor", "gci_vs_vt", "vt_vs_dn"}) {
    auto svg = http_->Get("/v1/studies/" + id + "/figures/" + name + ".svg");
    ASSERT_TRUE(svg);
    EXPECT_EQ(svg->status, 200) << name;
    EXPECT_EQ(svg->get_header_value("Content-Type"), "image/svg+xml");
    EXPECT_THAT(svg->body, HasSubstr("<svg"));
    auto csv = http_->Get("/v1/studies/" + id + "/figures/" + name + ".csv");
    ASSERT_TRUE(csv);
    EXPECT_EQ(csv->status, 200);
  }
  auto results = http_->Get("/v1/studies/" + id + "/figures/results.csv");
  ASSERT_TRUE(results);
  EXPECT_EQ(std::count(results->body.begin(), results->body.end(), '\n'), 1 + 3 * 3 * 5);
  int status = 0;
  GetJson("/v1/studies/" + id + "/figures/nope.svg", &status);
  EXPECT_EQ(status, 404);
  GetJson("/v1/studies/0123456789abcdef0123456789abcdef", &status);
  EXPECT_EQ(status, 404);
  GetJson("/v1/studies/not-an-id", &status);
  EXPECT_EQ(status, 400);
  const auto list = GetJson("/v1/studies");
  ASSERT_EQ(list["studies"].size(), 1u);
  EXPECT_EQ(list["studies"][0]["id"], id);
}

// Departures at the end of the data and after it: the first find no route (the weather ends on
// the way), the later fail (no weather at departure). Each failure is a stored result, counted
// as attempted, and the study ends done with done == total.
TEST_F(ServerStudyTest, DeparturesOutsideTheDataAreCountedAndReported) {
  Start(Config());
  v1::StudySpec spec = TahitiStudy(5);
  TimeUtil::FromString("2000-07-14T12:00:00Z", spec.mutable_depart_from());
  TimeUtil::FromString("2000-07-15T12:00:00Z", spec.mutable_depart_to());
  auto r = http_->Post("/v1/studies", ToJson(spec), "application/json");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 202) << r->body;
  const auto done = WaitDone(nlohmann::json::parse(r->body)["id"]);
  EXPECT_EQ(done["progress"]["state"], "done");
  EXPECT_EQ(done["progress"]["done"], "75");
  EXPECT_EQ(done["progress"]["total"], "75");
  const auto& factor = done["statistics"]["factors"][1];
  EXPECT_EQ(factor["failed"], 3) << factor.dump();
  EXPECT_EQ(factor.value("n", 0) + factor.value("unreachable", 0) + factor["failed"].get<int>(), 5);
  const auto page = GetJson("/v1/studies/" + done["id"].get<std::string>() + "/results");
  ASSERT_EQ(page["results"].size(), 5u);
  EXPECT_THAT(page["results"][4]["samples"][0]["error"].get<std::string>(),
              HasSubstr("outside the weather's time coverage"));
}

TEST_F(ServerStudyTest, BadStudiesAreRefusedBeforeAnyWork) {
  ServerConfig c = Config();
  c.max_study_solves = 100;
  Start(c);
  struct Case {
    std::function<void(v1::StudySpec*)> edit;
    std::string message;
  };
  const std::vector<Case> cases = {
      {[](v1::StudySpec* s) { *s->mutable_depart_to() = TimeUtil::MillisecondsToTimestamp(0); },
       "no departures"},
      {[](v1::StudySpec* s) { s->set_factors(0, 0.0); }, "performance factor 0 is not allowed"},
      {[](v1::StudySpec* s) { s->set_factors(0, -1.0); }, "performance factor -1"},
      {[](v1::StudySpec* s) {
         s->clear_ladder_nm();
         for (double d : {10.0, 8.0, 20.0}) s->add_ladder_nm(d);
       },
       "strictly increasing"},
      {[](v1::StudySpec* s) {
         s->clear_ladder_nm();
         for (double d : {10.0, 10.5, 20.0}) s->add_ladder_nm(d);
       },
       "below the allowed minimum of 1.1"},
      {[](v1::StudySpec* s) { s->clear_start(); }, "start is required"},
      {[](v1::StudySpec* s) { s->set_every_hours(-6); }, "every"},
      // 20 departures x 3 factors x 3 grids = 180 > 100.
      {[](v1::StudySpec* s) { *s = TahitiStudy(20); }, "limit of 100"},
  };
  for (const Case& bad : cases) {
    v1::StudySpec spec = TahitiStudy(2);
    bad.edit(&spec);
    auto r = http_->Post("/v1/studies", ToJson(spec), "application/json");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 400) << bad.message;
    EXPECT_THAT(r->body, HasSubstr(bad.message));
    v1::RunStudyRequest request;
    *request.mutable_spec() = spec;
    std::vector<v1::StudyEvent> events;
    const grpc::Status s = Stream(request, &events);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << bad.message;
    EXPECT_THAT(s.error_message(), HasSubstr(bad.message));
    EXPECT_TRUE(events.empty());
  }
  // A shard outside the schedule.
  v1::RunStudyRequest request;
  *request.mutable_spec() = TahitiStudy(2);
  request.add_departures(5);
  std::vector<v1::StudyEvent> events;
  EXPECT_EQ(Stream(request, &events).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  auto garbage = http_->Post("/v1/studies", "{not json", "application/json");
  ASSERT_TRUE(garbage);
  EXPECT_EQ(garbage->status, 400);
  EXPECT_EQ(GetJson("/v1/studies")["studies"].size(), 0u);  // nothing was created
}

TEST_F(ServerStudyTest, ResumesAfterARestartWithNothingSolvedTwice) {
  ServerConfig c = Config();
  c.workers = 1;
  Start(c);
  const int kDepartures = 40;
  auto r = http_->Post("/v1/studies", ToJson(TahitiStudy(kDepartures)), "application/json");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 202) << r->body;
  const std::string id = nlohmann::json::parse(r->body)["id"];
  // Let a few departures finish, then stop the server mid-study.
  const auto until = Clock::now() + std::chrono::seconds(60);
  while (Clock::now() < until && Metric("wxroute_study_departures_total{source=\"solved\"}") < 2) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  Stop();
  int64_t before = 0;
  {
    auto store = StudyStore::Open((dir_ / "studies.db").string());
    ASSERT_TRUE(store.ok()) << store.status();
    auto row = (*store)->Get(id);
    ASSERT_TRUE(row.ok());
    EXPECT_EQ(row->state, "running");  // resumes at the next start
    auto complete = (*store)->CompleteDepartures(id, 3);
    ASSERT_TRUE(complete.ok());
    before = int64_t(complete->size());
  }
  ASSERT_GE(before, 2);
  ASSERT_LT(before, kDepartures) << "the study finished before the server stopped";
  // Restart on the same files: the study carries on by itself.
  Start(c);
  const auto done = WaitDone(id);
  EXPECT_EQ(done["progress"]["state"], "done");
  EXPECT_EQ(done["progress"]["departuresDone"], std::to_string(kDepartures));
  EXPECT_EQ(Metric("wxroute_study_departures_total{source=\"solved\"}"), kDepartures - before);
  Stop();
  auto store = StudyStore::Open((dir_ / "studies.db").string());
  ASSERT_TRUE(store.ok());
  auto samples = (*store)->Load(id);
  ASSERT_TRUE(samples.ok());
  EXPECT_EQ(samples->size(), size_t(kDepartures * 3));
  EXPECT_EQ(*(*store)->CountSolves(id), kDepartures * 3 * 5);
}

TEST_F(ServerStudyTest, FollowingAStudyStreamsItsProgressAndCancelStopsIt) {
  ServerConfig c = Config();
  c.workers = 1;
  Start(c);
  v1::RunStudyRequest request;
  *request.mutable_spec() = TahitiStudy(3);
  std::vector<v1::StudyEvent> events;
  ASSERT_TRUE(Stream(request, &events).ok());
  int results = 0;
  for (const auto& e : events) results += e.has_result();
  EXPECT_EQ(results, 3);
  EXPECT_EQ(events.back().progress().state(), "done");
  // A longer one, cancelled through REST: it stops and says so.
  auto r = http_->Post("/v1/studies", ToJson(TahitiStudy(400)), "application/json");
  ASSERT_TRUE(r);
  const std::string id = nlohmann::json::parse(r->body)["id"];
  auto cancelled = http_->Post("/v1/studies/" + id + ":cancel", "", "application/json");
  ASSERT_TRUE(cancelled);
  EXPECT_EQ(cancelled->status, 200) << cancelled->body;
  EXPECT_EQ(nlohmann::json::parse(cancelled->body)["progress"]["state"], "cancelled");
}

TEST_F(ServerStudyTest, LandWindAndIsochrones) {
  Start(Config());
  // Tahiti at l: a closed polygon around Papeete's island that the coastline calls land.
  const auto land = GetJson("/v1/land?bbox=-150,-18,-149,-17.4&resolution=l");
  ASSERT_EQ(land["type"], "FeatureCollection");
  auto coast = Coastline::Load(CoastResolution::kLow, {-18.5, -17, -150.5, -148.5});
  ASSERT_TRUE(coast.ok()) << coast.status();
  const LatLon inland{-17.65, -149.45};
  ASSERT_TRUE((*coast)->IsLand(inland));
  bool inside = false;
  for (const auto& f : land["features"]) {
    if (f["geometry"]["type"] != "Polygon") continue;
    const auto& ring = f["geometry"]["coordinates"][0];
    bool in = false;  // even-odd ray cast
    for (size_t i = 0, j = ring.size() - 1; i < ring.size(); j = i++) {
      const double xi = ring[i][0], yi = ring[i][1], xj = ring[j][0], yj = ring[j][1];
      if ((yi > inland.lat_deg) != (yj > inland.lat_deg) &&
          inland.lon_deg < (xj - xi) * (inland.lat_deg - yi) / (yj - yi) + xi) {
        in = !in;
      }
    }
    inside = inside || in;
  }
  EXPECT_TRUE(inside);
  int status = 0;
  GetJson("/v1/land?bbox=-150,-18,-149", &status);
  EXPECT_EQ(status, 400);
  GetJson("/v1/land?bbox=-180,-80,180,80&resolution=i", &status);
  EXPECT_EQ(status, 400);

  // Wind: the dataset's own value at a grid point, as speed and the direction it comes from.
  const auto wind = GetJson(
      "/v1/datasets/tahiti-2000-07/wind?time=2000-07-02T00:00:00Z&bbox=-150,-18,-140,-10"
      "&step=2");
  ASSERT_EQ(wind["vectors"].size(), 6u * 5u);
  auto dataset = LoadDataset("tahiti-2000-07", WXROUTE_DATA_DIR);
  ASSERT_TRUE(dataset.ok());
  WeatherSample w;
  const double t = ParseUtcHours("2000-07-02T00:00Z").value();
  ASSERT_TRUE(
      (*dataset)->weather()->Sample(-14, -146, t, TimeInterpolation::kLinear, {false, false}, &w));
  bool found = false;
  for (const auto& v : wind["vectors"]) {
    if (v["lat"] != -14 || v["lon"] != -146) continue;
    found = true;
    EXPECT_NEAR(v["speedKn"].get<double>(), std::hypot(w.wind_u_mps, w.wind_v_mps) * 1.943844,
                1e-4);
    // From = towards + 180: a wind blowing towards the west (u < 0) comes from the east.
    const double towards = std::atan2(w.wind_u_mps, w.wind_v_mps) * 180 / std::numbers::pi;
    EXPECT_NEAR(std::fmod(v["fromDeg"].get<double>() - towards + 720, 360), 180, 1e-6);
  }
  EXPECT_TRUE(found);
  GetJson("/v1/datasets/tahiti-2000-07/wind?time=1990-01-01T00:00:00Z&bbox=-150,-18,-140,-10",
          &status);
  EXPECT_EQ(status, 400);  // outside the data: OUT_OF_RANGE
  GetJson("/v1/datasets/nope/wind?time=2000-07-02T00:00:00Z&bbox=-150,-18,-140,-10", &status);
  EXPECT_EQ(status, 404);

  // Isochrones: every 24 h, each point no further from the start than the fastest boat
  // (10.9 kn in the Boeck polar) could sail in that time.
  v1::SolveRouteRequest route = Route(-17.53, -149.83, -9.80, -139.03, 20, "tahiti-2000-07");
  route.mutable_isochrones()->set_every_hours(24);
  v1::SolveRouteResponse response;
  grpc::ClientContext ctx;
  ASSERT_TRUE(stub_->SolveRoute(&ctx, route, &response).ok());
  ASSERT_GE(response.isochrones_size(), 5);
  for (int i = 0; i < response.isochrones_size(); ++i) {
    const v1::Isochrone& iso = response.isochrones(i);
    EXPECT_DOUBLE_EQ(iso.hours(), 24.0 * (i + 1));
    EXPECT_GT(iso.points_size(), 0);
    for (const v1::LatLon& p : iso.points()) {
      const double nm = HaversineNm({-17.53, -149.83}, {p.lat(), p.lon()});
      EXPECT_LE(nm, iso.hours() * 10.9 + 1e-6);
    }
  }
  route.mutable_isochrones()->set_every_hours(-1);
  grpc::ClientContext bad;
  EXPECT_EQ(stub_->SolveRoute(&bad, route, &response).error_code(),
            grpc::StatusCode::INVALID_ARGUMENT);
}

}  // namespace
}  // namespace wxroute::server
