// A background study on one server with its embedded SQLite study store, run in several lease
// chunks (docs/storage.md, "Studies across replicas"): it runs from start to end by itself, its
// progress only moves forward and, while it runs, carries the rate and the ETA the web page shows;
// and a server started on a store whose leases are held by a process that was killed (so could
// not give them up) finishes the study without waiting for them to expire. The lease period is an
// hour: a chunk left waiting on a lease would hold the study past every deadline here.
#include <grpcpp/grpcpp.h>
#include <httplib.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "api/study_convert.h"
#include "google/protobuf/util/time_util.h"
#include "gtest/gtest.h"
#include "nlohmann/json.hpp"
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
using Clock = std::chrono::steady_clock;

constexpr int64_t kHourLease = 3'600'000;

// TahitiStudy on a three-grid ladder, every 6 h from `minute` past midnight (a distinct minute is
// a distinct study). 40 departures: 5 chunks of 8.
v1::StudySpec Study(int departures, int minute = 0) {
  v1::StudySpec s = TahitiStudy(departures, {0.9, 1.0, 1.1}, minute);
  for (double d : {10.0, 15.0, 20.0}) s.add_ladder_nm(d);
  return s;
}

class ServerStudyProgressTest : public ServerFixture {
 protected:
  ServerConfig Config() const {
    ServerConfig c = ServerFixture::Config();
    c.study_lease_ms = kHourLease;
    return c;
  }
  void Start() { ServerFixture::Start(Config()); }
  nlohmann::json Get(const std::string& id) {
    auto r = http_->Get("/v1/studies/" + id);
    EXPECT_TRUE(r);
    if (!r) return {};
    EXPECT_EQ(r->status, 200) << r->body;
    return nlohmann::json::parse(r->body, nullptr, false);
  }
  // Polls GET /v1/studies/{id} until its state is final (a generous bound: the study takes
  // seconds), checking that done and departures done never go back.
  nlohmann::json WaitDone(const std::string& id) {
    nlohmann::json j;
    int64_t done = 0, departures = 0;
    const auto until = Clock::now() + std::chrono::seconds(240);
    while (Clock::now() < until) {
      j = Get(id);
      const auto& p = j["progress"];
      const int64_t d = std::stoll(p.value("done", "0"));
      const int64_t dd = std::stoll(p.value("departuresDone", "0"));
      EXPECT_GE(d, done) << p.dump();
      EXPECT_GE(dd, departures) << p.dump();
      done = std::max(done, d);
      departures = std::max(departures, dd);
      const std::string state = p.value("state", "");
      if (state == "done" || state == "failed" || state == "cancelled") return j;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    ADD_FAILURE() << "study " << id << " did not finish: " << j.dump();
    return j;
  }
};

TEST_F(ServerStudyProgressTest, OneServerRunsEveryChunkToTheEndWithRateAndEta) {
  Start();
  const int kDepartures = 40;
  v1::RunStudyRequest request;  // no departures: follow the background study
  *request.mutable_spec() = Study(kDepartures);
  request.set_progress_only(true);
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(240));
  auto reader = stub_->RunStudy(&ctx, request);
  v1::StudyEvent e;
  std::vector<v1::StudyProgress> progress;
  std::string id;
  bool asked_while_running = false;
  while (reader->Read(&e)) {
    if (!e.has_progress()) continue;
    id = e.study_id();
    progress.push_back(e.progress());
    // What GET /v1/studies/{id} (the page's poll) says meanwhile: the same rate and ETA.
    if (!asked_while_running && e.progress().state() == "running" &&
        e.progress().departures_done() >= 2) {
      const nlohmann::json j = Get(id);
      if (j["progress"].value("state", "") == "running") {
        asked_while_running = true;
        EXPECT_GT(j["progress"].value("ratePerSecond", 0.0), 0) << j["progress"].dump();
        EXPECT_GT(j["progress"].value("etaSeconds", 0.0), 0) << j["progress"].dump();
      }
    }
  }
  const grpc::Status status = reader->Finish();
  ASSERT_TRUE(status.ok()) << status.error_message();
  ASSERT_FALSE(progress.empty());
  int with_results = 0;
  for (size_t i = 0; i < progress.size(); ++i) {
    const v1::StudyProgress& p = progress[i];
    EXPECT_EQ(p.total(), kDepartures * 3 * 3) << i;
    EXPECT_EQ(p.departures_total(), kDepartures) << i;
    if (i > 0) {  // only forward
      EXPECT_GE(p.done(), progress[i - 1].done()) << i;
      EXPECT_GE(p.departures_done(), progress[i - 1].departures_done()) << i;
    }
    if (p.state() == "running" && p.done() > 0 && p.done() < p.total()) {
      ++with_results;
      EXPECT_GT(p.rate_per_second(), 0) << i << ": " << p.ShortDebugString();
      EXPECT_GT(p.eta_seconds(), 0) << i << ": " << p.ShortDebugString();
    }
  }
  EXPECT_GT(with_results, 0);
  const v1::StudyProgress& last = progress.back();
  EXPECT_EQ(last.state(), "done");
  EXPECT_EQ(last.done(), last.total());
  EXPECT_EQ(last.departures_done(), kDepartures);
  const nlohmann::json j = WaitDone(id);
  EXPECT_EQ(j["progress"]["state"], "done");
  EXPECT_EQ(j["progress"]["done"], std::to_string(kDepartures * 9));
  EXPECT_EQ(j["progress"]["departuresDone"], std::to_string(kDepartures));
}

TEST_F(ServerStudyProgressTest, LeasesLeftByAKilledProcessDoNotHoldTheStudyBack) {
  Start();
  const int kDepartures = 40;
  auto r = http_->Post("/v1/studies", ToJson(Study(kDepartures, 1)), "application/json");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 202) << r->body;
  const std::string id = nlohmann::json::parse(r->body)["id"];
  // Stopped at once (it gives its leases up), then a process that dies without giving them up is
  // played: it claims two of the chunks for an hour.
  Stop();
  {
    auto store = StudyStore::Open((dir_ / "studies.db").string());
    ASSERT_TRUE(store.ok()) << store.status();
    auto row = (*store)->Get(id);
    ASSERT_TRUE(row.ok()) << row.status();
    ASSERT_EQ(row->state, "running");
    for (int i = 0; i < 2; ++i) {
      auto chunk = (*store)->ClaimChunk(id, kDepartures, 8, "killed-host:12345:0", kHourLease);
      ASSERT_TRUE(chunk.ok()) << chunk.status();
      ASSERT_TRUE(chunk->has_value()) << "no chunk left to claim";
    }
  }
  // The next server on the file finishes it, those chunks included.
  Start();
  const nlohmann::json j = WaitDone(id);
  EXPECT_EQ(j["progress"]["state"], "done") << j.dump();
  EXPECT_EQ(j["progress"]["departuresDone"], std::to_string(kDepartures));
  Stop();
  auto store = StudyStore::Open((dir_ / "studies.db").string());
  ASSERT_TRUE(store.ok());
  EXPECT_EQ(*(*store)->CountSolves(id), kDepartures * 9);
}

}  // namespace
}  // namespace wxroute::server
