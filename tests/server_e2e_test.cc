// End-to-end tests of wxroute-server inside this process: a WxrouteServer bound to loopback
// port 0, driven by the generated gRPC stub and a cpp-httplib client, with the SQLite run log
// read back through a second connection (and reopened after shutdown).
#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>
#include <httplib.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <future>
#include <latch>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "core/polar/polar_io.h"
#include "gmock/gmock.h"
#include "google/protobuf/util/json_util.h"
#include "google/protobuf/util/message_differencer.h"
#include "google/protobuf/util/time_util.h"
#include "gtest/gtest.h"
#include "nlohmann/json.hpp"
#include "server/run_log.h"
#include "server/server_config.h"
#include "server/wxroute_server.h"
#include "tests/server_fixture.h"
#include "tests/server_test_support.h"
#include "tests/temp_dir.h"
#include "wxroute/v1/routing.grpc.pb.h"

namespace wxroute::server {
namespace {

namespace fs = std::filesystem;
using ::google::protobuf::util::MessageDifferencer;
using ::google::protobuf::util::TimeUtil;
using ::testing::ContainsRegex;
using ::testing::HasSubstr;
using Clock = std::chrono::steady_clock;

constexpr char kTahiti[] = "tahiti-2000-07";
constexpr char kUniform[] = "uniform:tws=12,twd=90";
constexpr char kToken[] = "e2e-s3cret";

// Tahiti to the Marquesas over the ERA-Interim July 2000 fields; dn 10 solves in ~50 ms and
// converges (so the error bar has a GCI), dn 5 in ~100 ms.
v1::SolveRouteRequest TahitiRequest(double dn_nm) {
  return Route(-17.53, -149.83, -9.80, -139.03, dn_nm, kTahiti);
}
const std::string kTahitiKey = MakeRouteKey(-17.53, -149.83, -9.80, -139.03);

// A 40 nm hop in open sea in a uniform wind: a few ms.
v1::SolveRouteRequest UniformRequest() { return Route(-20.0, -150.0, -19.5, -149.4, 5, kUniform); }
const std::string kUniformKey = MakeRouteKey(-20.0, -150.0, -19.5, -149.4);

// Upolu to Moorea (1300 nm) at dn 3 in a synthetic field: several seconds of solving.
v1::SolveRouteRequest SlowRequest() {
  return Route(-13.917, -171.75, -17.53, -149.83, 3, "synthetic:seed=1");
}
const std::string kSlowKey = MakeRouteKey(-13.917, -171.75, -17.53, -149.83);

// Strict parse (unknown fields are errors): the REST answers must be the protobuf JSON mapping.
template <typename M>
M FromJson(const std::string& json) {
  M m;
  const auto s = google::protobuf::util::JsonStringToMessage(json, &m);
  EXPECT_TRUE(s.ok()) << s.ToString() << "\n" << json.substr(0, 2000);
  return m;
}

// A REST error body: {"code": "INVALID_ARGUMENT", "message": "..."}.
struct RestError {
  std::string code;
  std::string message;
};
RestError ParseError(const std::string& body) {
  const auto j = nlohmann::json::parse(body, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object()) return {"<not a JSON object>", body};
  return {j.value("code", "<no code>"), j.value("message", "<no message>")};
}

class ServerE2eTest : public ServerFixture {
 protected:
  void SetUp() override {
    ServerFixture::SetUp();
    db_path_ = Path("runs.db");
  }
  void TearDown() override {
    StopServer();  // before tmp_ goes
  }

  ServerConfig Config() const {
    ServerConfig c = ServerFixture::Config();
    c.db_path = db_path_;
    c.user_polar_dir = Path("polars");
    c.queue_capacity = 16;
    c.drain_ms = 5000;
    return c;
  }

  void StartServer(const ServerConfig& config) {
    ASSERT_NO_FATAL_FAILURE(Start(config));
    http_ = NewHttpClient();
    auto log = RunLog::Open(db_path_);  // a second connection, as another process would have
    ASSERT_TRUE(log.ok()) << log.status();
    log_ = std::move(*log);
  }

  void StopServer() {
    Stop();
    log_.reset();
  }

  std::unique_ptr<httplib::Client> NewHttpClient() const {
    return testing_support::LoopbackHttpClient(server_->http_port(), 60, 5);
  }

  static httplib::Headers Auth(const std::string& token) {
    httplib::Headers h;
    if (!token.empty()) h.emplace("Authorization", "Bearer " + token);
    return h;
  }

  grpc::Status Solve(const v1::SolveRouteRequest& request, v1::SolveRouteResponse* response,
                     int deadline_ms = 60000, const std::string& token = "") {
    grpc::ClientContext ctx;
    Prepare(&ctx, deadline_ms, token);
    return stub_->SolveRoute(&ctx, request, response);
  }

  // A unary call through the stub: Call(&v1::Routing::Stub::ListPolars, request, &response).
  template <typename Method, typename Request, typename Response>
  grpc::Status Call(Method method, const Request& request, Response* response,
                    const std::string& token = "") {
    grpc::ClientContext ctx;
    Prepare(&ctx, 20000, token);
    return (stub_.get()->*method)(&ctx, request, response);
  }

  httplib::Result PostSolve(const std::string& body, const std::string& token = "") {
    return http_->Post("/v1/routes:solve", Auth(token), body, "application/json");
  }

  int64_t RowCount() const {
    auto n = log_->Count();
    EXPECT_TRUE(n.ok()) << n.status();
    return n.ok() ? *n : -1;
  }

  std::vector<RunRecord> AllRows(const RunLog& log) const {
    std::vector<RunRecord> rows;
    RunQuery q;
    q.page_size = RunLog::kMaxPageSize;
    for (int page = 0; page < 100; ++page) {
      auto p = log.List(q);
      EXPECT_TRUE(p.ok()) << p.status();
      if (!p.ok()) break;
      rows.insert(rows.end(), p->runs.begin(), p->runs.end());
      if (p->next_page_token.empty()) break;
      q.page_token = p->next_page_token;
    }
    return rows;
  }

  // The rows that are not in `seen` yet (then added to it).
  std::vector<RunRecord> NewRows(std::set<std::string>* seen) const {
    std::vector<RunRecord> out;
    for (RunRecord& r : AllRows(*log_)) {
      if (seen->insert(r.id).second) out.push_back(std::move(r));
    }
    return out;
  }

  // Exactly one new row (else a failure and an empty record).
  RunRecord OneNewRow(std::set<std::string>* seen) const {
    std::vector<RunRecord> rows = NewRows(seen);
    EXPECT_EQ(rows.size(), 1u) << "expected exactly one new run-log row";
    return rows.size() == 1 ? rows[0] : RunRecord{};
  }

  // Polls the run log until `n` rows with this route key exist (solves stopped by a deadline
  // are logged when the worker notices, which is after the client has its answer).
  std::vector<RunRecord> WaitForRoute(const std::string& route_key, size_t n,
                                      int timeout_ms = 20000) const {
    RunQuery q;
    q.route_key = route_key;
    q.page_size = 100;
    const auto t0 = Clock::now();
    for (;;) {
      auto p = log_->List(q);
      EXPECT_TRUE(p.ok()) << p.status();
      if (!p.ok() || p->runs.size() >= n || MsSince(t0) > timeout_ms) {
        return p.ok() ? p->runs : std::vector<RunRecord>{};
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }

  std::string db_path_;
  std::unique_ptr<RunLog> log_;
};

// 1. The same route through both transports; successes and failures each leave one row.
TEST_F(ServerE2eTest, GrpcAndRestAgreeAndEveryRequestIsLogged) {
  ASSERT_NO_FATAL_FAILURE(StartServer(Config()));
  std::set<std::string> seen;
  const v1::SolveRouteRequest request = TahitiRequest(10);

  v1::SolveRouteResponse via_grpc;
  auto t0 = Clock::now();
  const grpc::Status gs = Solve(request, &via_grpc);
  const double grpc_ms = MsSince(t0);
  ASSERT_TRUE(gs.ok()) << CodeName(gs.error_code()) << ": " << gs.error_message();
  RunRecord row = OneNewRow(&seen);
  EXPECT_EQ(row.id, via_grpc.run_id());
  EXPECT_EQ(row.method, "SolveRoute");
  EXPECT_EQ(row.transport, "grpc");
  EXPECT_EQ(row.status_code, "OK");
  EXPECT_EQ(row.route_key, kTahitiKey);
  ASSERT_TRUE(row.voyage_hours.has_value());
  EXPECT_DOUBLE_EQ(*row.voyage_hours, via_grpc.voyage_hours());
  EXPECT_EQ(row.grids, 5);  // least squares over d_n x 1, 1.25, 1.5, 1.75, 2
  EXPECT_GT(row.arcs, 0);
  EXPECT_EQ(row.dataset_id, kTahiti);
  EXPECT_FALSE(row.dataset_sha256.empty());
  EXPECT_EQ(row.polar_id, "boeck-v2");
  EXPECT_THAT(row.peer, HasSubstr("127.0.0.1"));
  EXPECT_TRUE(
      MessageDifferencer::Equals(FromJson<v1::SolveRouteRequest>(row.request_json), request))
      << row.request_json;

  t0 = Clock::now();
  auto res = PostSolve(ToJson(request));
  const double rest_ms = MsSince(t0);
  ASSERT_TRUE(res) << httplib::to_string(res.error());
  ASSERT_EQ(res->status, 200) << res->body;
  EXPECT_THAT(res->get_header_value("Content-Type"), HasSubstr("application/json"));
  const auto via_rest = FromJson<v1::SolveRouteResponse>(res->body);
  row = OneNewRow(&seen);
  EXPECT_EQ(row.id, via_rest.run_id());
  EXPECT_EQ(row.transport, "http");
  EXPECT_EQ(row.status_code, "OK");
  EXPECT_EQ(row.request_json, ToJson(request));  // the body as received

  // The same answer.
  EXPECT_TRUE(via_grpc.reachable());
  EXPECT_TRUE(via_rest.reachable());
  EXPECT_FALSE(via_grpc.has_no_route());
  // "Moorea" is inland: moved off the land, and the answer says so.
  EXPECT_EQ(via_grpc.land().start_moved().reason(), "on_land");
  EXPECT_EQ(via_rest.land().start_moved().reason(), "on_land");
  EXPECT_EQ(via_grpc.land().finish_moved().reason(), "on_land");
  ASSERT_TRUE(via_grpc.has_voyage_hours());
  ASSERT_TRUE(via_rest.has_voyage_hours());
  EXPECT_DOUBLE_EQ(via_grpc.voyage_hours(), via_rest.voyage_hours());
  EXPECT_GT(via_grpc.voyage_hours(), 150.0);
  EXPECT_LT(via_grpc.voyage_hours(), 300.0);
  ASSERT_EQ(via_grpc.waypoints_size(), via_rest.waypoints_size());
  EXPECT_GT(via_grpc.waypoints_size(), 10);
  for (int i = 0; i < via_grpc.waypoints_size(); ++i) {
    EXPECT_DOUBLE_EQ(via_grpc.waypoints(i).lat(), via_rest.waypoints(i).lat()) << i;
    EXPECT_DOUBLE_EQ(via_grpc.waypoints(i).lon(), via_rest.waypoints(i).lon()) << i;
  }
  ASSERT_TRUE(via_grpc.error_bar().has_gci_fine()) << via_grpc.error_bar().convergence();
  ASSERT_TRUE(via_rest.error_bar().has_gci_fine()) << via_rest.error_bar().convergence();
  EXPECT_DOUBLE_EQ(via_grpc.error_bar().gci_fine(), via_rest.error_bar().gci_fine());
  EXPECT_EQ(via_grpc.error_bar().convergence(), via_rest.error_bar().convergence());
  ASSERT_EQ(via_grpc.error_bar().grids_size(), 5);
  ASSERT_EQ(via_rest.error_bar().grids_size(), 5);
  EXPECT_EQ(via_grpc.error_bar().estimator(), "least_squares");
  EXPECT_EQ(via_grpc.provenance().dataset_sha256_size(), 2);
  EXPECT_NE(via_grpc.run_id(), via_rest.run_id());

  // A bad request: INVALID_ARGUMENT naming the field, one row each.
  v1::SolveRouteRequest bad = request;
  bad.set_dn_nm(-1);
  v1::SolveRouteResponse unused;
  grpc::Status s = Solve(bad, &unused);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << s.error_message();
  EXPECT_THAT(s.error_message(), HasSubstr("dn_nm"));
  row = OneNewRow(&seen);
  EXPECT_EQ(row.transport, "grpc");
  EXPECT_EQ(row.status_code, "INVALID_ARGUMENT");
  EXPECT_THAT(row.status_message, HasSubstr("dn_nm"));
  EXPECT_EQ(row.route_key, kTahitiKey);

  res = PostSolve(ToJson(bad));
  ASSERT_TRUE(res) << httplib::to_string(res.error());
  EXPECT_EQ(res->status, 400);
  RestError e = ParseError(res->body);
  EXPECT_EQ(e.code, "INVALID_ARGUMENT");
  EXPECT_THAT(e.message, HasSubstr("dn_nm"));
  row = OneNewRow(&seen);
  EXPECT_EQ(row.transport, "http");
  EXPECT_EQ(row.status_code, "INVALID_ARGUMENT");

  // An unknown dataset: NOT_FOUND / 404.
  v1::SolveRouteRequest unknown = request;
  unknown.set_dataset_id("no-such-dataset");
  s = Solve(unknown, &unused);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::NOT_FOUND) << s.error_message();
  EXPECT_THAT(s.error_message(), HasSubstr("no-such-dataset"));
  row = OneNewRow(&seen);
  EXPECT_EQ(row.transport, "grpc");
  EXPECT_EQ(row.status_code, "NOT_FOUND");
  EXPECT_EQ(row.dataset_id, "no-such-dataset");

  res = PostSolve(ToJson(unknown));
  ASSERT_TRUE(res) << httplib::to_string(res.error());
  EXPECT_EQ(res->status, 404);
  EXPECT_EQ(ParseError(res->body).code, "NOT_FOUND");
  row = OneNewRow(&seen);
  EXPECT_EQ(row.transport, "http");
  EXPECT_EQ(row.status_code, "NOT_FOUND");

  // Garbage JSON: 400, logged with the body as sent.
  const std::string garbage = R"({"start": {"lat": -17.5, "lon": )";
  res = PostSolve(garbage);
  ASSERT_TRUE(res) << httplib::to_string(res.error());
  EXPECT_EQ(res->status, 400);
  e = ParseError(res->body);
  EXPECT_EQ(e.code, "INVALID_ARGUMENT");
  EXPECT_THAT(e.message, HasSubstr("SolveRouteRequest"));
  row = OneNewRow(&seen);
  EXPECT_EQ(row.transport, "http");
  EXPECT_EQ(row.status_code, "INVALID_ARGUMENT");
  EXPECT_EQ(row.request_json, garbage);
  EXPECT_EQ(row.route_key, "");

  // After shutdown the file holds exactly those 7 rows.
  StopServer();
  auto reopened = RunLog::Open(db_path_);
  ASSERT_TRUE(reopened.ok()) << reopened.status();
  std::map<std::string, int> tally;
  for (const RunRecord& r : AllRows(**reopened)) {
    EXPECT_EQ(r.method, "SolveRoute");
    ++tally[r.transport + " " + r.status_code];
  }
  const std::map<std::string, int> expected = {{"grpc OK", 1},
                                               {"http OK", 1},
                                               {"grpc INVALID_ARGUMENT", 1},
                                               {"http INVALID_ARGUMENT", 2},
                                               {"grpc NOT_FOUND", 1},
                                               {"http NOT_FOUND", 1}};
  EXPECT_EQ(tally, expected);
  std::printf("[ measured ] tahiti dn 10 solve (cold caches): gRPC %.0f ms; REST %.0f ms\n",
              grpc_ms, rest_ms);
}

// 2. A burst beyond workers + queue: each request answered OK or RESOURCE_EXHAUSTED, all logged.
TEST_F(ServerE2eTest, ConcurrentBurstIsAnsweredOkOrResourceExhaustedAndAllLogged) {
  ServerConfig config = Config();
  config.workers = 2;
  config.queue_capacity = 2;
  ASSERT_NO_FATAL_FAILURE(StartServer(config));
  const v1::SolveRouteRequest request = TahitiRequest(5);
  const std::string body = ToJson(request);
  {
    // Warm the dataset, grid and land caches so that the burst measures solves.
    v1::SolveRouteResponse warm;
    const grpc::Status s = Solve(request, &warm);
    ASSERT_TRUE(s.ok()) << s.error_message();
  }
  std::set<std::string> seen;
  ASSERT_EQ(NewRows(&seen).size(), 1u);

  constexpr int kRequests = 32;
  struct Outcome {
    std::string transport;
    std::string code;  // gRPC code name, "NO_ANSWER" when the transport failed
    int http_status = 0;
    std::string run_id;
    std::string detail;
    double ms = 0;
  };
  std::vector<Outcome> outcomes(kRequests);
  std::latch go(kRequests);
  std::vector<std::thread> threads;
  for (int i = 0; i < kRequests; ++i) {
    threads.emplace_back([&, i] {
      Outcome& o = outcomes[size_t(i)];
      if (i % 2 == 0) {
        o.transport = "grpc";
        v1::SolveRouteResponse response;
        grpc::ClientContext ctx;
        Prepare(&ctx, 60000);
        go.arrive_and_wait();
        const auto t0 = Clock::now();
        const grpc::Status s = stub_->SolveRoute(&ctx, request, &response);
        o.ms = MsSince(t0);
        o.code = CodeName(s.error_code());
        o.detail = s.error_message();
        o.run_id = response.run_id();
      } else {
        o.transport = "http";
        auto client = NewHttpClient();
        go.arrive_and_wait();
        const auto t0 = Clock::now();
        auto res = client->Post("/v1/routes:solve", body, "application/json");
        o.ms = MsSince(t0);
        if (!res) {
          o.code = "NO_ANSWER";
          o.detail = httplib::to_string(res.error());
          return;
        }
        o.http_status = res->status;
        if (res->status == 200) {
          o.code = "OK";
          o.run_id = FromJson<v1::SolveRouteResponse>(res->body).run_id();
        } else {
          const RestError e = ParseError(res->body);
          o.code = e.code;
          o.detail = e.message;
        }
      }
    });
  }
  for (std::thread& t : threads) t.join();

  int ok = 0;
  int exhausted = 0;
  std::vector<double> ok_ms, exhausted_ms;
  std::map<std::string, int> answered;
  std::set<std::string> ok_ids;
  for (const Outcome& o : outcomes) {
    ++answered[o.transport + " " + o.code];
    if (o.code == "OK") {
      ++ok;
      ok_ms.push_back(o.ms);
      EXPECT_FALSE(o.run_id.empty());
      EXPECT_TRUE(ok_ids.insert(o.run_id).second) << "duplicate run id " << o.run_id;
    } else if (o.code == "RESOURCE_EXHAUSTED") {
      ++exhausted;
      exhausted_ms.push_back(o.ms);
      if (o.transport == "http") {
        EXPECT_EQ(o.http_status, 429);
      }
      EXPECT_THAT(o.detail, HasSubstr("queue"));
    } else {
      ADD_FAILURE() << o.transport << " request answered " << o.code << " after " << o.ms
                    << " ms (HTTP " << o.http_status << "): " << o.detail;
    }
  }
  EXPECT_GE(ok, 2);
  EXPECT_GE(exhausted, 1);

  // Exactly one row per request, none twice, matching what the clients were told.
  const std::vector<RunRecord> rows = NewRows(&seen);
  EXPECT_EQ(rows.size(), size_t(kRequests));
  EXPECT_EQ(RowCount(), kRequests + 1);
  std::set<std::string> row_ids;
  std::map<std::string, int> logged;
  for (const RunRecord& r : rows) {
    EXPECT_TRUE(row_ids.insert(r.id).second) << "duplicate row " << r.id;
    ++logged[r.transport + " " + r.status_code];
    if (r.status_code == "OK") {
      EXPECT_TRUE(ok_ids.count(r.id)) << "an OK row no client was told about: " << r.id;
    } else {
      EXPECT_EQ(r.started_unix_ms, 0) << "a rejection never starts";
    }
  }
  EXPECT_EQ(logged, answered);

  std::sort(ok_ms.begin(), ok_ms.end());
  std::sort(exhausted_ms.begin(), exhausted_ms.end());
  if (!ok_ms.empty() && !exhausted_ms.empty()) {
    std::printf(
        "[ measured ] burst of %d on 2 workers + queue 2: %d OK (%.0f..%.0f ms), %d "
        "RESOURCE_EXHAUSTED (%.1f..%.1f ms)\n",
        kRequests, ok, ok_ms.front(), ok_ms.back(), exhausted, exhausted_ms.front(),
        exhausted_ms.back());
  }
}

// 3. Deadlines and client cancels stop the solve; the server keeps serving.
TEST_F(ServerE2eTest, ShortDeadlineIsDeadlineExceededAndTheServerStaysHealthy) {
  ServerConfig config = Config();
  config.http_timeout_ms = 150;  // the REST side's deadline
  ASSERT_NO_FATAL_FAILURE(StartServer(config));
  const v1::SolveRouteRequest slow = SlowRequest();

  v1::SolveRouteResponse response;
  grpc::ClientContext ctx;
  Prepare(&ctx, 50);
  auto t0 = Clock::now();
  grpc::Status s = stub_->SolveRoute(&ctx, slow, &response);
  const double client_ms = MsSince(t0);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED) << s.error_message();

  // Still healthy while (or after) the stopped solve winds down.
  auto health = http_->Get("/healthz");
  ASSERT_TRUE(health) << httplib::to_string(health.error());
  EXPECT_EQ(health->status, 200);
  v1::SolveRouteResponse quick;
  s = Solve(UniformRequest(), &quick, 20000);
  EXPECT_TRUE(s.ok()) << s.error_message();

  std::vector<RunRecord> rows = WaitForRoute(kSlowKey, 1);
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0].transport, "grpc");
  EXPECT_EQ(rows[0].status_code, "DEADLINE_EXCEEDED") << rows[0].status_message;
  EXPECT_THAT(rows[0].status_message, HasSubstr("deadline"));
  EXPECT_FALSE(rows[0].voyage_hours.has_value());
  const int64_t grpc_stop_ms = rows[0].finished_unix_ms - rows[0].received_unix_ms;

  // REST: the server's own timeout (150 ms here) gives 504.
  t0 = Clock::now();
  auto res = PostSolve(ToJson(slow));
  const double rest_ms = MsSince(t0);
  ASSERT_TRUE(res) << httplib::to_string(res.error());
  EXPECT_EQ(res->status, 504) << res->body;
  EXPECT_EQ(ParseError(res->body).code, "DEADLINE_EXCEEDED");
  rows = WaitForRoute(kSlowKey, 2);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0].transport, "http");  // newest first
  EXPECT_EQ(rows[0].status_code, "DEADLINE_EXCEEDED");

  // A client that gives up (no deadline passed): CANCELLED.
  grpc::ClientContext cancel_ctx;
  Prepare(&cancel_ctx, 60000);
  std::thread canceller([&cancel_ctx] {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    cancel_ctx.TryCancel();
  });
  t0 = Clock::now();
  s = stub_->SolveRoute(&cancel_ctx, slow, &response);
  const double cancel_ms = MsSince(t0);
  canceller.join();
  EXPECT_EQ(s.error_code(), grpc::StatusCode::CANCELLED) << s.error_message();
  rows = WaitForRoute(kSlowKey, 3);
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(rows[0].transport, "grpc");
  EXPECT_EQ(rows[0].status_code, "CANCELLED") << rows[0].status_message;
  const int64_t cancel_stop_ms = rows[0].finished_unix_ms - rows[0].received_unix_ms;

  // And the server still answers.
  s = Solve(UniformRequest(), &quick, 20000);
  EXPECT_TRUE(s.ok()) << s.error_message();
  std::printf(
      "[ measured ] 50 ms deadline: client answer in %.0f ms, server stopped the solve after "
      "%lld ms; REST 150 ms timeout: 504 in %.0f ms; client cancel at 100 ms: answer in %.0f ms, "
      "solve stopped after %lld ms\n",
      client_ms, static_cast<long long>(grpc_stop_ms), rest_ms, cancel_ms,
      static_cast<long long>(cancel_stop_ms));
}

// 4. A configured bearer token is required on both transports.
TEST_F(ServerE2eTest, BearerTokenIsRequiredWhenConfigured) {
  ServerConfig config = Config();
  config.bearer_token = kToken;
  ASSERT_NO_FATAL_FAILURE(StartServer(config));
  const v1::SolveRouteRequest request = UniformRequest();

  v1::SolveRouteResponse response;
  grpc::Status s = Solve(request, &response);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::UNAUTHENTICATED) << s.error_message();
  EXPECT_THAT(s.error_message(), HasSubstr("bearer token"));
  s = Solve(request, &response, 20000, "not-the-token");
  EXPECT_EQ(s.error_code(), grpc::StatusCode::UNAUTHENTICATED) << s.error_message();
  EXPECT_THAT(s.error_message(), HasSubstr("wrong"));
  {
    grpc::ClientContext ctx;  // the token without the scheme
    Prepare(&ctx, 20000);
    ctx.AddMetadata("authorization", kToken);
    s = stub_->SolveRoute(&ctx, request, &response);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::UNAUTHENTICATED) << s.error_message();
  }
  s = Solve(request, &response, 20000, kToken);
  EXPECT_TRUE(s.ok()) << s.error_message();
  EXPECT_TRUE(response.has_voyage_hours());

  v1::ListDatasetsResponse datasets;
  s = Call(&v1::Routing::Stub::ListDatasets, v1::ListDatasetsRequest(), &datasets);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(datasets.datasets_size(), 0);
  s = Call(&v1::Routing::Stub::ListDatasets, v1::ListDatasetsRequest(), &datasets, "wrong");
  EXPECT_EQ(s.error_code(), grpc::StatusCode::UNAUTHENTICATED);
  s = Call(&v1::Routing::Stub::ListDatasets, v1::ListDatasetsRequest(), &datasets, kToken);
  EXPECT_TRUE(s.ok()) << s.error_message();
  EXPECT_GT(datasets.datasets_size(), 0);

  const std::string body = ToJson(request);
  auto res = PostSolve(body);
  ASSERT_TRUE(res) << httplib::to_string(res.error());
  EXPECT_EQ(res->status, 401);
  EXPECT_EQ(ParseError(res->body).code, "UNAUTHENTICATED");
  res = PostSolve(body, "wrong");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 401);
  res = http_->Post("/v1/routes:solve", {{"Authorization", "Basic ZTJlOnMzY3JldA=="}}, body,
                    "application/json");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 401);
  res = PostSolve(body, kToken);
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 200) << res->body;

  for (const char* path : {"/v1/datasets", "/v1/polars", "/v1/runs", "/metrics"}) {
    res = http_->Get(path);
    ASSERT_TRUE(res) << path;
    EXPECT_EQ(res->status, 401) << path;
    res = http_->Get(path, Auth("wrong"));
    ASSERT_TRUE(res) << path;
    EXPECT_EQ(res->status, 401) << path;
    res = http_->Get(path, Auth(kToken));
    ASSERT_TRUE(res) << path;
    EXPECT_EQ(res->status, 200) << path << ": " << res->body;
  }
  res = http_->Get("/healthz");  // open: load balancers probe it without credentials
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 200);

  // Refusals are logged too: everything but /metrics and /healthz is one row.
  StopServer();
  auto reopened = RunLog::Open(db_path_);
  ASSERT_TRUE(reopened.ok()) << reopened.status();
  std::map<std::string, int> tally;
  for (const RunRecord& r : AllRows(**reopened)) ++tally[r.transport + " " + r.status_code];
  const std::map<std::string, int> expected = {
      {"grpc UNAUTHENTICATED", 5}, {"grpc OK", 2}, {"http UNAUTHENTICATED", 9}, {"http OK", 4}};
  EXPECT_EQ(tally, expected);
}

// 5a. Datasets and polars, PutPolar's checks, on both transports.
TEST_F(ServerE2eTest, DatasetsAndPolarsOnBothTransports) {
  ASSERT_NO_FATAL_FAILURE(StartServer(Config()));

  v1::ListDatasetsResponse datasets;
  grpc::Status s = Call(&v1::Routing::Stub::ListDatasets, v1::ListDatasetsRequest(), &datasets);
  ASSERT_TRUE(s.ok()) << s.error_message();
  const v1::DatasetInfo* tahiti = nullptr;
  for (const v1::DatasetInfo& d : datasets.datasets()) {
    if (d.id() == kTahiti) tahiti = &d;
  }
  ASSERT_NE(tahiti, nullptr);
  EXPECT_FALSE(tahiti->description().empty());
  std::set<std::string> kinds;
  for (const v1::FieldInfo& f : tahiti->fields()) {
    kinds.insert(f.kind());
    EXPECT_GT(f.nlat(), 1);
    EXPECT_GT(f.steps(), 1);
    EXPECT_LT(f.lat_min(), f.lat_max());
  }
  EXPECT_TRUE(kinds.count("wind"));
  EXPECT_TRUE(kinds.count("waves"));
  EXPECT_EQ(tahiti->sha256_size(), 2);
  auto res = http_->Get("/v1/datasets");
  ASSERT_TRUE(res) << httplib::to_string(res.error());
  ASSERT_EQ(res->status, 200);
  EXPECT_TRUE(MessageDifferencer::Equals(FromJson<v1::ListDatasetsResponse>(res->body), datasets));

  v1::ListPolarsResponse polars;
  s = Call(&v1::Routing::Stub::ListPolars, v1::ListPolarsRequest(), &polars);
  ASSERT_TRUE(s.ok()) << s.error_message();
  std::map<std::string, v1::PolarInfo> by_id;
  for (const v1::PolarInfo& p : polars.polars()) by_id[p.id()] = p;
  ASSERT_TRUE(by_id.count("boeck-v2"));
  EXPECT_FALSE(by_id["boeck-v2"].user());
  EXPECT_GT(by_id["boeck-v2"].max_speed_kn(), 5.0);
  EXPECT_EQ(by_id["boeck-v2"].sha256().size(), 64u);
  res = http_->Get("/v1/polars");
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 200);
  EXPECT_TRUE(MessageDifferencer::Equals(FromJson<v1::ListPolarsResponse>(res->body), polars));

  // A good polar through each transport.
  const std::string good = "TWA\\TWS;6;10\n45;5.0;6.0\n90;6.5;7.5\n150;5.5;7.0\n";
  v1::PutPolarRequest put;
  put.set_id("e2e-grpc");
  put.set_text(good);
  v1::PutPolarResponse stored;
  s = Call(&v1::Routing::Stub::PutPolar, put, &stored);
  ASSERT_TRUE(s.ok()) << s.error_message();
  EXPECT_EQ(stored.polar().id(), "e2e-grpc");
  EXPECT_TRUE(stored.polar().user());
  EXPECT_EQ(stored.polar().twa_count(), 3);
  EXPECT_EQ(stored.polar().tws_count(), 2);
  EXPECT_DOUBLE_EQ(stored.polar().max_speed_kn(), 7.5);
  EXPECT_EQ(stored.polar().sha256().size(), 64u);
  res = http_->Put("/v1/polars/e2e-http", good, "text/plain");
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 200) << res->body;
  const auto stored_http = FromJson<v1::PutPolarResponse>(res->body);
  EXPECT_EQ(stored_http.polar().id(), "e2e-http");
  EXPECT_TRUE(stored_http.polar().user());
  EXPECT_EQ(stored_http.polar().sha256(), stored.polar().sha256());  // same text

  // A bad polar: INVALID_ARGUMENT listing line:col of each defect; nothing stored.
  const std::string broken = "TWA\\TWS;6;10\n45;abc;6.0\n90;6.5;7.5\n150;5.5;7.0\n";
  put.set_id("e2e-bad");
  put.set_text(broken);
  s = Call(&v1::Routing::Stub::PutPolar, put, &stored);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(s.error_message(), ContainsRegex("[0-9]+:[0-9]+: "));
  res = http_->Put("/v1/polars/e2e-bad", broken, "text/plain");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 400);
  RestError e = ParseError(res->body);
  EXPECT_EQ(e.code, "INVALID_ARGUMENT");
  EXPECT_THAT(e.message, ContainsRegex("[0-9]+:[0-9]+: "));

  // A shipped id cannot be replaced.
  put.set_id("boeck-v2");
  put.set_text(good);
  s = Call(&v1::Routing::Stub::PutPolar, put, &stored);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::FAILED_PRECONDITION) << s.error_message();
  EXPECT_THAT(s.error_message(), HasSubstr("shipped"));
  res = http_->Put("/v1/polars/boeck-v2", good, "text/plain");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 400);
  EXPECT_EQ(ParseError(res->body).code, "FAILED_PRECONDITION");
  // Nor can an id that is a path.
  put.set_id("../escape");
  s = Call(&v1::Routing::Stub::PutPolar, put, &stored);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << s.error_message();

  // The uploads are listed (as user polars) on both transports; the bad one is not.
  polars.Clear();
  s = Call(&v1::Routing::Stub::ListPolars, v1::ListPolarsRequest(), &polars);
  ASSERT_TRUE(s.ok());
  by_id.clear();
  for (const v1::PolarInfo& p : polars.polars()) by_id[p.id()] = p;
  ASSERT_TRUE(by_id.count("e2e-grpc"));
  ASSERT_TRUE(by_id.count("e2e-http"));
  EXPECT_TRUE(by_id["e2e-grpc"].user());
  EXPECT_TRUE(by_id["e2e-http"].user());
  EXPECT_FALSE(by_id.count("e2e-bad"));
  EXPECT_FALSE(by_id["boeck-v2"].user());
  res = http_->Get("/v1/polars");
  ASSERT_TRUE(res);
  EXPECT_TRUE(MessageDifferencer::Equals(FromJson<v1::ListPolarsResponse>(res->body), polars));

  // A solve can use the uploaded polar; an unknown one is NOT_FOUND.
  v1::SolveRouteRequest route = UniformRequest();
  route.set_polar_id("e2e-grpc");
  v1::SolveRouteResponse solved;
  s = Solve(route, &solved);
  ASSERT_TRUE(s.ok()) << s.error_message();
  EXPECT_EQ(solved.provenance().polar_id(), "e2e-grpc");
  EXPECT_EQ(solved.provenance().polar_sha256(), stored_http.polar().sha256());
  route.set_polar_id("e2e-bad");
  s = Solve(route, &solved);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::NOT_FOUND) << s.error_message();
  EXPECT_THAT(s.error_message(), HasSubstr("polar_id"));
}

// Beat and run angles in the request, the TWA range sailed in the answer, and the linter's
// warnings when a polar is stored, on both transports; the run log keeps the angles asked for.
TEST_F(ServerE2eTest, RequestAnglesSailedTwaAndPolarWarnings) {
  ASSERT_NO_FATAL_FAILURE(StartServer(Config()));
  // A polar whose first row is TWA 0 at 0 kn: the linter warns, the store keeps it.
  const std::string ramp = "TWA\\TWS;6;10\n0;0;0\n60;5.0;6.0\n90;6.5;7.5\n150;5.5;7.0\n";
  std::vector<std::string> expected;
  for (const PolarDefect& w : LintPolarText(ramp, "e2e-ramp.csv").warnings) {
    expected.push_back(FormatPolarDefect(w));
  }
  ASSERT_EQ(expected.size(), 1u);
  EXPECT_THAT(expected[0], ::testing::ContainsRegex("^e2e-ramp\\.csv:2:[0-9]+: warning: "));
  v1::PutPolarRequest put;
  put.set_id("e2e-ramp");
  put.set_text(ramp);
  v1::PutPolarResponse stored;
  grpc::Status s = Call(&v1::Routing::Stub::PutPolar, put, &stored);
  ASSERT_TRUE(s.ok()) << s.error_message();
  EXPECT_THAT(stored.warnings(), ::testing::ElementsAreArray(expected));
  auto res = http_->Put("/v1/polars/e2e-ramp", ramp, "text/plain");
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 200) << res->body;
  EXPECT_THAT(FromJson<v1::PutPolarResponse>(res->body).warnings(),
              ::testing::ElementsAreArray(expected));
  // A clean polar has none.
  put.set_id("e2e-clean");
  put.set_text("TWA\\TWS;6;10\n45;5.0;6.0\n90;6.5;7.5\n150;5.5;7.0\n");
  s = Call(&v1::Routing::Stub::PutPolar, put, &stored);
  ASSERT_TRUE(s.ok()) << s.error_message();
  EXPECT_EQ(stored.warnings_size(), 0);

  // Dead upwind in a uniform northerly: the polar tacks at its first row (45), and at 55 when
  // the request says so; the answer reports the range and where the angle came from.
  v1::SolveRouteRequest up = Route(-20.0, -150.0, -19.0, -150.0, 5, "uniform:tws=10,twd=0");
  up.set_polar_id("e2e-clean");
  up.mutable_error_bars()->set_disabled(true);
  up.mutable_options()->set_land_resolution("off");
  v1::SolveRouteResponse own;
  s = Solve(up, &own);
  ASSERT_TRUE(s.ok()) << s.error_message();
  ASSERT_TRUE(own.reachable());
  ASSERT_TRUE(own.has_sailed_twa());
  EXPECT_NEAR(own.sailed_twa().min_deg(), 45, 0.5);
  EXPECT_DOUBLE_EQ(own.sailed_twa().polar_from_deg(), 45);
  EXPECT_DOUBLE_EQ(own.sailed_twa().polar_to_deg(), 180);
  EXPECT_DOUBLE_EQ(own.sailed_twa().tws_min_kn(), 10);
  EXPECT_EQ(own.sailed_twa().angles_source(), "none");
  v1::SolveRouteRequest angled = up;
  angled.mutable_options()->set_beat_angle_deg(55);
  angled.mutable_options()->set_run_angle_deg(150);
  v1::SolveRouteResponse by_grpc;
  s = Solve(angled, &by_grpc);
  ASSERT_TRUE(s.ok()) << s.error_message();
  ASSERT_TRUE(by_grpc.reachable());
  EXPECT_NEAR(by_grpc.sailed_twa().min_deg(), 55, 0.5);
  EXPECT_NEAR(by_grpc.sailed_twa().max_deg(), 55, 0.5);
  EXPECT_DOUBLE_EQ(by_grpc.sailed_twa().polar_from_deg(), 55);
  EXPECT_EQ(by_grpc.sailed_twa().angles_source(), "request");
  EXPECT_THAT(by_grpc.sailed_twa().angles_note(), HasSubstr("beat 55 deg and run 150 deg"));
  EXPECT_GT(by_grpc.voyage_hours(), own.voyage_hours());  // tacking wider is slower upwind
  res = PostSolve(ToJson(angled));
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 200) << res->body;
  const auto by_rest = FromJson<v1::SolveRouteResponse>(res->body);
  EXPECT_EQ(by_rest.voyage_hours(), by_grpc.voyage_hours());
  EXPECT_TRUE(MessageDifferencer::Equals(by_rest.sailed_twa(), by_grpc.sailed_twa()));
  // The run log keeps the request with its angles.
  v1::GetRunRequest get;
  get.set_id(by_grpc.run_id());
  v1::Run run;
  s = Call(&v1::Routing::Stub::GetRun, get, &run);
  ASSERT_TRUE(s.ok()) << s.error_message();
  EXPECT_THAT(run.request_json(), HasSubstr("\"beatAngleDeg\":55"));
  EXPECT_THAT(run.request_json(), HasSubstr("\"runAngleDeg\":150"));

  // Out of range: INVALID_ARGUMENT naming the field and the range, on both transports.
  v1::SolveRouteRequest bad = up;
  bad.mutable_options()->set_beat_angle_deg(100);
  v1::SolveRouteResponse none;
  s = Solve(bad, &none);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(s.error_message(), HasSubstr("beat_angle_deg"));
  EXPECT_THAT(s.error_message(), HasSubstr("20 to 90 degrees"));
  bad = up;
  bad.mutable_options()->set_beat_angle_deg(80);
  bad.mutable_options()->set_run_angle_deg(70);
  res = PostSolve(ToJson(bad));
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 400);
  EXPECT_EQ(ParseError(res->body).code, "INVALID_ARGUMENT");
  EXPECT_THAT(ParseError(res->body).message, HasSubstr("run_angle_deg"));
  EXPECT_THAT(ParseError(res->body).message, HasSubstr("90 to 180 degrees"));
  nlohmann::json nan_request = nlohmann::json::parse(ToJson(up));
  nan_request["options"]["beatAngleDeg"] = "NaN";
  res = PostSolve(nan_request.dump());
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 400) << res->body;
  EXPECT_THAT(ParseError(res->body).message, HasSubstr("beat_angle_deg (--beat-angle) = nan"));
}

// The run log records the discretisation and estimator: the paper's method is logged as such,
// and a request that solves nothing has none.
TEST_F(ServerE2eTest, RunsRecordTheDiscretisation) {
  ASSERT_NO_FATAL_FAILURE(StartServer(Config()));
  const v1::SolveRouteRequest request = UniformRequest();
  v1::GetRunRequest get;
  grpc::Status s;
  // The paper's method, logged as such: paper lattice and arcs, Celik's GCI on three grids.
  v1::SolveRouteRequest paper = request;
  paper.mutable_options()->set_lattice("paper");
  v1::SolveRouteResponse paper_response;
  s = Solve(paper, &paper_response);
  ASSERT_TRUE(s.ok()) << s.error_message();
  get.set_id(paper_response.run_id());
  v1::Run paper_run;
  s = Call(&v1::Routing::Stub::GetRun, get, &paper_run);
  ASSERT_TRUE(s.ok()) << s.error_message();
  EXPECT_EQ(paper_run.lattice(), "paper");
  EXPECT_EQ(paper_run.arc_model(), "paper");
  EXPECT_EQ(paper_run.estimator(), "gci3");
  EXPECT_EQ(paper_run.ladder_grids(), 3);
  EXPECT_EQ(paper_run.arc_weather(), "start");
  // A request that solves nothing has no discretisation.
  v1::ListRunsRequest polars_only;
  polars_only.set_page_size(1000);
  v1::ListRunsResponse all;
  s = Call(&v1::Routing::Stub::ListRuns, polars_only, &all);
  ASSERT_TRUE(s.ok()) << s.error_message();
  for (const v1::Run& r : all.runs()) {
    if (r.method() != "SolveRoute") {
      EXPECT_FALSE(r.has_lattice()) << r.method();
    }
  }
  auto res = http_->Get("/v1/runs/" + paper_response.run_id());
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 200) << res->body;
  EXPECT_THAT(res->body, HasSubstr("\"estimator\":\"gci3\""));
}

// 5b. GetRun and ListRuns (filters and paging) on both transports.
TEST_F(ServerE2eTest, RunsGetAndPagingOnBothTransports) {
  ASSERT_NO_FATAL_FAILURE(StartServer(Config()));
  const v1::SolveRouteRequest request = UniformRequest();
  v1::SolveRouteResponse first;
  grpc::Status s = Solve(request, &first);
  ASSERT_TRUE(s.ok()) << s.error_message();
  v1::SolveRouteResponse second;
  s = Solve(request, &second);
  ASSERT_TRUE(s.ok()) << s.error_message();
  auto res = PostSolve(ToJson(request));
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 200) << res->body;
  // A start just south of the equator: its route key must read "0.000", as MakeRouteKey
  // writes it (and a client would build it), not "-0.000".
  v1::SolveRouteRequest near_zero = Route(-0.0001, -150.0, 0.5, -149.5, -1, kUniform);
  v1::SolveRouteResponse unused;
  s = Solve(near_zero, &unused);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);

  // GetRun: the same record on both transports.
  v1::GetRunRequest get;
  get.set_id(first.run_id());
  v1::Run run;
  s = Call(&v1::Routing::Stub::GetRun, get, &run);
  ASSERT_TRUE(s.ok()) << s.error_message();
  EXPECT_EQ(run.id(), first.run_id());
  EXPECT_EQ(run.method(), "SolveRoute");
  EXPECT_EQ(run.transport(), "grpc");
  EXPECT_EQ(run.status_code(), "OK");
  EXPECT_EQ(run.route_key(), kUniformKey);
  ASSERT_TRUE(run.has_voyage_hours());
  EXPECT_DOUBLE_EQ(run.voyage_hours(), first.voyage_hours());
  EXPECT_EQ(run.grids(), 5);
  // The discretisation and estimator of the default method.
  EXPECT_EQ(run.lattice(), "converging");
  EXPECT_EQ(run.arc_model(), "hull");
  EXPECT_EQ(run.estimator(), "least_squares");
  EXPECT_EQ(run.ladder_grids(), 5);
  EXPECT_EQ(run.arc_weather(), "trapezoid");
  EXPECT_GT(run.arcs(), 0);
  EXPECT_EQ(run.dataset_id(), kUniform);
  EXPECT_EQ(run.polar_id(), "boeck-v2");
  EXPECT_FALSE(run.server_version().empty());
  EXPECT_THAT(run.peer(), HasSubstr("127.0.0.1"));
  ASSERT_TRUE(run.has_received() && run.has_started() && run.has_finished());
  EXPECT_LE(TimeUtil::TimestampToMilliseconds(run.received()),
            TimeUtil::TimestampToMilliseconds(run.started()));
  EXPECT_LE(TimeUtil::TimestampToMilliseconds(run.started()),
            TimeUtil::TimestampToMilliseconds(run.finished()));
  EXPECT_TRUE(
      MessageDifferencer::Equals(FromJson<v1::SolveRouteRequest>(run.request_json()), request));
  res = http_->Get("/v1/runs/" + first.run_id());
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 200) << res->body;
  EXPECT_TRUE(MessageDifferencer::Equals(FromJson<v1::Run>(res->body), run));
  EXPECT_THAT(res->body, HasSubstr("\"lattice\":\"converging\""));
  EXPECT_THAT(res->body, HasSubstr("\"ladderGrids\":5"));

  get.set_id("0123456789abcdef0123456789abcdef");
  s = Call(&v1::Routing::Stub::GetRun, get, &run);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::NOT_FOUND) << s.error_message();
  res = http_->Get("/v1/runs/0123456789abcdef0123456789abcdef");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 404);
  EXPECT_EQ(ParseError(res->body).code, "NOT_FOUND");
  get.set_id("");
  s = Call(&v1::Routing::Stub::GetRun, get, &run);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);

  // Paging through gRPC with pages of 2: every row once, newest first. A ListRuns call logs
  // its own row after reading, and newer rows never enter later pages, so the pages hold
  // exactly the rows that existed before the first page.
  const int64_t total = RowCount();
  ASSERT_EQ(total, 9);
  std::vector<std::string> grpc_ids;
  v1::ListRunsRequest list;
  list.set_page_size(2);
  int64_t last_received = INT64_MAX;
  int grpc_pages = 0;
  for (int page = 0; page < 50; ++page) {
    v1::ListRunsResponse out;
    s = Call(&v1::Routing::Stub::ListRuns, list, &out);
    ++grpc_pages;
    ASSERT_TRUE(s.ok()) << s.error_message();
    EXPECT_LE(out.runs_size(), 2);
    for (const v1::Run& r : out.runs()) {
      grpc_ids.push_back(r.id());
      const int64_t received = TimeUtil::TimestampToMilliseconds(r.received());
      EXPECT_LE(received, last_received) << "not newest first";
      last_received = received;
    }
    if (out.next_page_token().empty()) break;
    list.set_page_token(out.next_page_token());
  }
  EXPECT_EQ(grpc_ids.size(), size_t(total));
  EXPECT_EQ(std::set<std::string>(grpc_ids.begin(), grpc_ids.end()).size(), grpc_ids.size());

  // The same through REST: the rows the gRPC pages logged come first, then the same list.
  std::vector<std::string> rest_ids;
  std::vector<std::string> rest_methods;
  httplib::Params params = {{"pageSize", "2"}};
  for (int page = 0; page < 50; ++page) {
    res = http_->Get("/v1/runs", params, httplib::Headers());
    ASSERT_TRUE(res);
    ASSERT_EQ(res->status, 200) << res->body;
    const auto out = FromJson<v1::ListRunsResponse>(res->body);
    EXPECT_LE(out.runs_size(), 2);
    for (const v1::Run& r : out.runs()) {
      rest_ids.push_back(r.id());
      rest_methods.push_back(r.method() + " " + r.transport());
    }
    if (out.next_page_token().empty()) break;
    params = {{"pageSize", "2"}, {"pageToken", out.next_page_token()}};
  }
  // (Rows received in the same millisecond are ordered by id, so the new rows need not all
  // come first: compare the extra rows as a set, the old ones in order.)
  ASSERT_EQ(rest_ids.size(), grpc_ids.size() + size_t(grpc_pages));
  EXPECT_EQ(std::set<std::string>(rest_ids.begin(), rest_ids.end()).size(), rest_ids.size());
  const std::set<std::string> old_ids(grpc_ids.begin(), grpc_ids.end());
  std::vector<std::string> old_in_rest;
  for (size_t i = 0; i < rest_ids.size(); ++i) {
    if (old_ids.count(rest_ids[i])) {
      old_in_rest.push_back(rest_ids[i]);
    } else {
      EXPECT_EQ(rest_methods[i], "ListRuns grpc");
    }
  }
  EXPECT_EQ(old_in_rest, grpc_ids);

  // Filters: route key and status on both transports.
  v1::ListRunsRequest filtered;
  filtered.set_route_key(kUniformKey);
  filtered.set_status_code("OK");
  v1::ListRunsResponse out;
  s = Call(&v1::Routing::Stub::ListRuns, filtered, &out);
  ASSERT_TRUE(s.ok()) << s.error_message();
  EXPECT_EQ(out.runs_size(), 3);
  for (const v1::Run& r : out.runs()) EXPECT_EQ(r.status_code(), "OK");
  res = http_->Get("/v1/runs", httplib::Params{{"routeKey", kUniformKey}, {"statusCode", "OK"}},
                   httplib::Headers());
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 200) << res->body;
  EXPECT_TRUE(MessageDifferencer::Equals(FromJson<v1::ListRunsResponse>(res->body), out));

  filtered.Clear();
  filtered.set_route_key(MakeRouteKey(-0.0001, -150.0, 0.5, -149.5));  // "0.000,-150.000>..."
  s = Call(&v1::Routing::Stub::ListRuns, filtered, &out);
  ASSERT_TRUE(s.ok()) << s.error_message();
  ASSERT_EQ(out.runs_size(), 1) << "route key " << filtered.route_key();
  EXPECT_EQ(out.runs(0).status_code(), "INVALID_ARGUMENT");

  filtered.Clear();
  filtered.set_status_code("NOT_FOUND");
  s = Call(&v1::Routing::Stub::ListRuns, filtered, &out);
  ASSERT_TRUE(s.ok());
  ASSERT_EQ(out.runs_size(), 2);  // the two unknown GetRun ids
  for (const v1::Run& r : out.runs()) EXPECT_EQ(r.method(), "GetRun");

  // Time range: nothing is received in the future or in 1999.
  res = http_->Get("/v1/runs", httplib::Params{{"receivedFrom", "2100-01-01T00:00:00Z"}},
                   httplib::Headers());
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 200) << res->body;
  EXPECT_EQ(FromJson<v1::ListRunsResponse>(res->body).runs_size(), 0);
  res = http_->Get("/v1/runs", httplib::Params{{"receivedTo", "1999-12-31T00:00:00Z"}},
                   httplib::Headers());
  ASSERT_TRUE(res);
  EXPECT_EQ(FromJson<v1::ListRunsResponse>(res->body).runs_size(), 0);

  // Bad paging parameters.
  list.Clear();
  list.set_page_token("not-a-token");
  s = Call(&v1::Routing::Stub::ListRuns, list, &out);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  list.Clear();
  list.set_page_size(5000);
  s = Call(&v1::Routing::Stub::ListRuns, list, &out);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  for (const httplib::Params& p : std::vector<httplib::Params>{{{"pageToken", "not-a-token"}},
                                                               {{"pageSize", "abc"}},
                                                               {{"pageSize", "5000"}},
                                                               {{"receivedFrom", "yesterday"}}}) {
    res = http_->Get("/v1/runs", p, httplib::Headers());
    ASSERT_TRUE(res);
    EXPECT_EQ(res->status, 400) << p.begin()->first << "=" << p.begin()->second;
    EXPECT_EQ(ParseError(res->body).code, "INVALID_ARGUMENT");
  }
}

// 5c. /healthz, the gRPC health service, /metrics and unknown endpoints.
TEST_F(ServerE2eTest, HealthAndMetrics) {
  ASSERT_NO_FATAL_FAILURE(StartServer(Config()));
  auto res = http_->Get("/healthz");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 200);
  EXPECT_THAT(res->body, HasSubstr("\"SERVING\""));

  int serving = -1;
  grpc::Status s = HealthCheck(channel_, "", 5000, &serving);
  ASSERT_TRUE(s.ok()) << CodeName(s.error_code()) << ": " << s.error_message();
  EXPECT_EQ(serving, 1) << "SERVING";
  s = HealthCheck(channel_, "no.such.Service", 5000, &serving);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::NOT_FOUND);

  const v1::SolveRouteRequest request = UniformRequest();
  v1::SolveRouteResponse response;
  ASSERT_TRUE(Solve(request, &response).ok());
  ASSERT_TRUE(Solve(request, &response).ok());
  v1::SolveRouteRequest bad = request;
  bad.set_dn_nm(-1);
  EXPECT_EQ(Solve(bad, &response).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  res = PostSolve(ToJson(request));
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 200);

  // A worker counts as busy until its job returns, a moment after the client has its answer:
  // wait (bounded) for the gauge to settle before reading the page.
  for (const auto t0 = Clock::now();;) {
    res = http_->Get("/metrics");
    ASSERT_TRUE(res);
    ASSERT_EQ(res->status, 200);
    if (res->body.find("wxroute_busy_workers 0\n") != std::string::npos) break;
    ASSERT_LT(MsSince(t0), 10000.0) << "a worker stayed busy:\n" << res->body;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  EXPECT_THAT(res->get_header_value("Content-Type"), HasSubstr("text/plain"));
  const std::string& m = res->body;
  EXPECT_THAT(m, HasSubstr("# TYPE wxroute_requests_total counter"));
  EXPECT_THAT(m, HasSubstr("wxroute_requests_total{method=\"SolveRoute\",code=\"OK\","
                           "transport=\"grpc\"} 2\n"));
  EXPECT_THAT(m, HasSubstr("wxroute_requests_total{method=\"SolveRoute\",code=\"OK\","
                           "transport=\"http\"} 1\n"));
  EXPECT_THAT(m, HasSubstr("wxroute_requests_total{method=\"SolveRoute\",code=\"INVALID_ARGUMENT\","
                           "transport=\"grpc\"} 1\n"));
  EXPECT_THAT(m, HasSubstr("wxroute_queue_depth 0\n"));
  EXPECT_THAT(m, HasSubstr("wxroute_busy_workers 0\n"));
  EXPECT_THAT(m, HasSubstr("wxroute_solve_seconds_count 4\n"));  // the bad one ran too

  res = http_->Get("/v1/nothing-here");
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 404);
  EXPECT_EQ(ParseError(res->body).code, "NOT_FOUND");
}

// Shutdown: NOT_SERVING and refusals while draining; a solve still running when the drain
// bound runs out is stopped (answered UNAVAILABLE, logged) instead of holding shutdown up.
TEST_F(ServerE2eTest, ShutdownRefusesNewWorkAndStopsSolvesAtTheDrainBound) {
  ServerConfig config = Config();
  config.workers = 1;
  config.drain_ms = 150;  // far less than the slow solve needs (over a second)
  ASSERT_NO_FATAL_FAILURE(StartServer(config));
  v1::SolveRouteResponse unused;
  // Build and cache the slow route's grids (a short deadline stops it at the first rank), so
  // that the solve below is in its cancellable ranks when the drain bound runs out. On a loaded
  // machine a 50 ms deadline can expire before the call reaches the server (no row is written
  // then), so the deadline doubles until the server has seen and logged one.
  size_t warm_rows = 0;
  for (int deadline_ms = 50; warm_rows == 0; deadline_ms *= 2) {
    ASSERT_LE(deadline_ms, 800) << "no short solve of the slow route reached the server";
    const grpc::Status s = Solve(SlowRequest(), &unused, deadline_ms);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED);
    warm_rows = WaitForRoute(kSlowKey, 1).size();
  }

  grpc::Status slow_status;
  double slow_ms = 0;
  std::thread slow([&] {
    v1::SolveRouteResponse r;
    const auto t0 = Clock::now();
    slow_status = Solve(SlowRequest(), &r, 60000);
    slow_ms = MsSince(t0);
  });
  // Wait until the slow solve is running.
  const auto wait0 = Clock::now();
  for (;;) {
    auto res = http_->Get("/metrics");
    ASSERT_TRUE(res);
    if (res->body.find("wxroute_busy_workers 1\n") != std::string::npos) break;
    ASSERT_LT(MsSince(wait0), 10000.0) << "the slow solve never started";
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }

  const auto t0 = Clock::now();
  double shutdown_ms = 0;
  std::thread stopper([&] {
    server_->Shutdown();
    shutdown_ms = MsSince(t0);
  });
  for (;;) {
    auto res = http_->Get("/healthz");
    ASSERT_TRUE(res) << httplib::to_string(res.error());
    if (res->status == 503) {
      EXPECT_THAT(res->body, HasSubstr("NOT_SERVING"));
      break;
    }
    ASSERT_LT(MsSince(t0), 2000.0) << "/healthz never said NOT_SERVING";
  }
  int serving = -1;
  grpc::Status s = HealthCheck(channel_, "", 5000, &serving);
  EXPECT_TRUE(s.ok()) << s.error_message();
  EXPECT_EQ(serving, 2) << "NOT_SERVING";
  s = Solve(UniformRequest(), &unused, 5000);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::UNAVAILABLE) << s.error_message();
  EXPECT_THAT(s.error_message(), HasSubstr("shutting down"));
  v1::ListPolarsResponse polars;
  s = Call(&v1::Routing::Stub::ListPolars, v1::ListPolarsRequest(), &polars);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::UNAVAILABLE);
  auto res = PostSolve(ToJson(UniformRequest()));
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 503);
  EXPECT_EQ(ParseError(res->body).code, "UNAVAILABLE");
  const double refusals_done_ms = MsSince(t0);

  stopper.join();
  slow.join();
  // Stopped at the drain bound, not run to its end (how soon is a figure, printed below and by
  // bench/serve_bench).
  EXPECT_EQ(slow_status.error_code(), grpc::StatusCode::UNAVAILABLE) << slow_status.error_message();

  std::vector<RunRecord> rows = WaitForRoute(kSlowKey, warm_rows + 1, 1000);
  ASSERT_EQ(rows.size(), warm_rows + 1);
  EXPECT_EQ(rows[0].status_code, "UNAVAILABLE") << rows[0].status_message;
  EXPECT_THAT(rows[0].status_message, HasSubstr("drain"));
  EXPECT_GT(rows[0].started_unix_ms, 0);
  RunQuery q;
  q.status_code = "UNAVAILABLE";
  auto refused = log_->List(q);
  ASSERT_TRUE(refused.ok());
  EXPECT_EQ(refused->runs.size(), 4u);  // the slow solve and the three refusals
  std::printf(
      "[ measured ] shutdown with a running solve, drain bound %lld ms: refusals checked by "
      "%.0f ms, Shutdown returned after %.0f ms, the solve's client answered after %.0f ms\n",
      static_cast<long long>(config.drain_ms), refusals_done_ms, shutdown_ms, slow_ms);
}

}  // namespace
}  // namespace wxroute::server
