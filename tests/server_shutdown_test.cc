// wxroute-server as a subprocess: SIGTERM in the middle of a load drains it (health goes
// NOT_SERVING, new requests are refused, nothing hangs), it exits 0 within the drain bound,
// and its run log on disk holds a row for every request a client got an answer for, every
// acknowledged run id included.
#include <fcntl.h>
#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>
#include <httplib.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <future>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "absl/status/status.h"
#include "gmock/gmock.h"
#include "google/protobuf/util/json_util.h"
#include "google/protobuf/util/time_util.h"
#include "gtest/gtest.h"
#include "nlohmann/json.hpp"
#include "server/run_log.h"
#include "tests/http_client.h"
#include "tests/process_support.h"
#include "tests/server_test_support.h"
#include "tests/temp_dir.h"
#include "wxroute/v1/routing.grpc.pb.h"

extern char** environ;

namespace wxroute::server {
namespace {

namespace fs = std::filesystem;
using ::google::protobuf::util::TimeUtil;
using ::testing::HasSubstr;
using Clock = std::chrono::steady_clock;

using testing_support::ReadFile;
using testing_support::ServerBinary;

// The server's own refusals while it stops (as opposed to a transport failure, which the
// server never saw and never logged).
bool IsServerShutdownAnswer(const std::string& message) {
  return message.rfind("the server ", 0) == 0 && message.find("shut") != std::string::npos;
}

// A wxroute-server child process, killed (SIGKILL) and reaped if the test ends early.
class ServerProcess {
 public:
  ~ServerProcess() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
  }

  // Starts `argv` with stdout and stderr going to `log_path`; the child gets the default
  // dispositions and an empty mask for the signals the server waits for.
  bool Start(const std::vector<std::string>& argv, const std::string& log_path) {
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log_path.c_str(),
                                     O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
    posix_spawnattr_t attr;
    posix_spawnattr_init(&attr);
    sigset_t none;
    sigemptyset(&none);
    sigset_t defaults;
    sigemptyset(&defaults);
    sigaddset(&defaults, SIGTERM);
    sigaddset(&defaults, SIGINT);
    sigaddset(&defaults, SIGPIPE);
    posix_spawnattr_setsigmask(&attr, &none);
    posix_spawnattr_setsigdefault(&attr, &defaults);
    posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF);
    std::vector<char*> args;
    for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    const int rc = posix_spawn(&pid_, argv[0].c_str(), &actions, &attr, args.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    posix_spawnattr_destroy(&attr);
    if (rc != 0) pid_ = -1;
    return rc == 0;
  }

  void Signal(int sig) const { ::kill(pid_, sig); }

  // True once the child has exited (its wait status in *status), polling up to timeout_ms.
  bool WaitExit(int timeout_ms, int* status) {
    const auto t0 = Clock::now();
    for (;;) {
      const pid_t r = ::waitpid(pid_, status, WNOHANG);
      if (r == pid_) {
        pid_ = -1;
        return true;
      }
      if (MsSince(t0) > timeout_ms) return false;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  }

  bool Exited() {
    int status = 0;
    return WaitExit(0, &status);
  }

 private:
  pid_t pid_ = -1;
};

class ServerShutdownTest : public ::testing::Test {
 protected:
  void SetUp() override {
    db_path_ = (dir_ / "runs.db").string();
    log_path_ = (dir_ / "server.log").string();
  }
  void TearDown() override {
    if (HasFailure()) {
      std::printf("---- wxroute-server output ----\n%s\n-------------------------------\n",
                  ReadFile(log_path_).c_str());
    }
    process_.reset();  // before tmp_ goes
  }

  // Starts the binary on loopback port 0 and waits for its port file and /healthz.
  void StartServer(int workers, int queue, int drain_ms) {
    const std::string binary = ServerBinary();
    ASSERT_TRUE(fs::exists(binary)) << binary;
    const std::string port_file = (dir_ / "ports").string();
    process_ = std::make_unique<ServerProcess>();
    ASSERT_TRUE(
        process_->Start({binary, "--grpc-listen", "127.0.0.1:0", "--http-listen", "127.0.0.1:0",
                         "--port-file", port_file, "--db", db_path_, "--data-dir", WXROUTE_DATA_DIR,
                         "--workers", std::to_string(workers), "--queue", std::to_string(queue),
                         "--drain-ms", std::to_string(drain_ms)},
                        log_path_));
    const auto t0 = Clock::now();
    for (;;) {
      const std::string text = ReadFile(port_file);
      if (!text.empty() && text.back() == '\n' &&
          std::sscanf(text.c_str(), "%d %d", &grpc_port_, &http_port_) == 2) {
        break;
      }
      ASSERT_FALSE(process_->Exited()) << "wxroute-server exited during start-up";
      ASSERT_LT(MsSince(t0), 20000.0) << "no port file";
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    ASSERT_GT(grpc_port_, 0);
    ASSERT_GT(http_port_, 0);
    for (;;) {
      auto res = testing_support::LoopbackHttpClient(http_port_, 2, 1)->Get("/healthz");
      if (res && res->status == 200) break;
      ASSERT_LT(MsSince(t0), 20000.0) << "/healthz never answered 200";
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }

  std::shared_ptr<grpc::Channel> NewChannel() const {
    return grpc::CreateChannel("127.0.0.1:" + std::to_string(grpc_port_),
                               grpc::InsecureChannelCredentials());
  }
  std::unique_ptr<httplib::Client> NewHttpClient(int read_timeout_s) const {
    return testing_support::LoopbackHttpClient(http_port_, read_timeout_s, 2, 5);
  }

  const testing_support::ScopedTempDir tmp_;
  const fs::path dir_{tmp_.path()};
  std::string db_path_;
  std::string log_path_;
  std::unique_ptr<ServerProcess> process_;
  int grpc_port_ = 0;
  int http_port_ = 0;
};

TEST_F(ServerShutdownTest, SigtermMidLoadDrainsAndLosesNothingAcknowledged) {
  constexpr int kDrainMs = 10000;
  ASSERT_NO_FATAL_FAILURE(StartServer(/*workers=*/2, /*queue=*/8, kDrainMs));
  // Tahiti to the Marquesas at dn 5: about 100 ms a solve.
  const v1::SolveRouteRequest request = Route(-17.53, -149.83, -9.80, -139.03, 5, "tahiti-2000-07");
  const std::string body = ToJson(request);
  constexpr int kThreads = 4;
  constexpr int kPerThread = 10;
  constexpr int kCallDeadlineMs = 20000;  // every call has one: nothing may hang

  struct Outcome {
    std::string transport;
    bool answered = false;  // the server answered (OK or an error of its own)
    std::string code;       // gRPC code name; "NO_ANSWER" for a REST transport failure
    std::string message;
    std::string run_id;
    bool sent_after_refusal_seen = false;
    bool done_before_sigterm = false;
    double ms = 0;
  };
  std::mutex mu;
  std::vector<Outcome> outcomes;
  std::atomic<int> completed{0};
  std::atomic<bool> sigterm_sent{false};
  std::atomic<bool> refusal_seen{false};  // the probe saw /healthz 503 or the port closed

  auto record = [&](Outcome o) {
    o.done_before_sigterm = !sigterm_sent.load();
    std::lock_guard lock(mu);
    outcomes.push_back(std::move(o));
    completed.fetch_add(1);
  };
  std::vector<std::thread> clients;
  for (int t = 0; t < kThreads; ++t) {
    clients.emplace_back([&, t] {
      const bool grpc_client = t % 2 == 0;
      auto channel = NewChannel();
      auto stub = v1::Routing::NewStub(channel);
      auto http = NewHttpClient(kCallDeadlineMs / 1000);
      for (int i = 0; i < kPerThread; ++i) {
        Outcome o;
        o.sent_after_refusal_seen = refusal_seen.load();
        const auto t0 = Clock::now();
        if (grpc_client) {
          o.transport = "grpc";
          grpc::ClientContext ctx;
          Prepare(&ctx, kCallDeadlineMs);
          v1::SolveRouteResponse response;
          const grpc::Status s = stub->SolveRoute(&ctx, request, &response);
          o.code = CodeName(s.error_code());
          o.message = s.error_message();
          o.run_id = response.run_id();
          // UNAVAILABLE from the transport (refused connection, GOAWAY) and CANCELLED (a stream
          // reset by gRPC while the server stops) never reached the service: not answers.
          o.answered = s.ok() || IsServerShutdownAnswer(o.message) ||
                       (s.error_code() != grpc::StatusCode::UNAVAILABLE &&
                        s.error_code() != grpc::StatusCode::CANCELLED &&
                        s.error_code() != grpc::StatusCode::DEADLINE_EXCEEDED);
        } else {
          o.transport = "http";
          auto res = http->Post("/v1/routes:solve", body, "application/json");
          if (!res) {
            o.code = "NO_ANSWER";
            o.message = httplib::to_string(res.error());
          } else {
            o.answered = true;
            if (res->status == 200) {
              o.code = "OK";
              v1::SolveRouteResponse response;
              EXPECT_TRUE(google::protobuf::util::JsonStringToMessage(res->body, &response).ok());
              o.run_id = response.run_id();
            } else {
              const auto j = nlohmann::json::parse(res->body, nullptr, false);
              o.code = j.is_object() ? j.value("code", "?") : "?";
              o.message = j.is_object() ? j.value("message", "") : res->body;
            }
          }
        }
        o.ms = MsSince(t0);
        record(std::move(o));
      }
    });
  }

  // SIGTERM once a third of the load has been answered.
  const auto load0 = Clock::now();
  while (completed.load() < kThreads * kPerThread / 3 && MsSince(load0) < 30000) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  sigterm_sent.store(true);
  const auto term0 = Clock::now();
  process_->Signal(SIGTERM);

  // Probe health while it drains: /healthz 503 and gRPC NOT_SERVING, until the ports close.
  bool saw_http_503 = false;
  bool saw_grpc_not_serving = false;
  bool saw_http_closed = false;
  double first_refusal_ms = -1;
  {
    auto channel = NewChannel();
    auto http = NewHttpClient(2);
    http->set_connection_timeout(0, 200000);
    while (MsSince(term0) < kDrainMs + 5000.0) {
      auto res = http->Get("/healthz");
      if (!res || res->status == 503) {
        (res ? saw_http_503 : saw_http_closed) = true;
        if (!refusal_seen.exchange(true)) first_refusal_ms = MsSince(term0);
      } else {
        EXPECT_EQ(res->status, 200);
      }
      int serving = -1;
      if (HealthCheck(channel, "", 200, &serving).ok() && serving == 2) saw_grpc_not_serving = true;
      if (saw_http_closed) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  }

  int status = 0;
  const bool exited = process_->WaitExit(kDrainMs + 5000, &status);
  const double exit_ms = MsSince(term0);
  for (std::thread& c : clients) c.join();
  ASSERT_TRUE(exited) << "wxroute-server still running " << exit_ms << " ms after SIGTERM";
  ASSERT_TRUE(WIFEXITED(status)) << "wait status " << status;
  EXPECT_EQ(WEXITSTATUS(status), 0);
  EXPECT_TRUE(saw_http_503 || saw_http_closed);
  EXPECT_TRUE(saw_http_closed) << "the HTTP port still answers after exit?";

  // After the exit: calls fail fast, they never hang.
  {
    auto stub = v1::Routing::NewStub(NewChannel());
    grpc::ClientContext ctx;
    Prepare(&ctx, 3000);
    v1::SolveRouteResponse response;
    const grpc::Status s = stub->SolveRoute(&ctx, request, &response);
    // Refused, not held until the 3 s deadline.
    EXPECT_EQ(s.error_code(), grpc::StatusCode::UNAVAILABLE) << s.error_message();
    auto res = NewHttpClient(2)->Post("/v1/routes:solve", body, "application/json");
    EXPECT_FALSE(res);
  }

  // The run log: a row for each answer, every acknowledged run id among them.
  auto log = RunLog::Open(db_path_);
  ASSERT_TRUE(log.ok()) << log.status();
  ASSERT_EQ(outcomes.size(), size_t(kThreads * kPerThread));
  std::map<std::string, int> answered;
  int ok = 0, refused_by_server = 0, transport_failures = 0, ok_before = 0;
  std::vector<double> ok_ms;
  for (const Outcome& o : outcomes) {
    EXPECT_NE(o.code, "DEADLINE_EXCEEDED") << "a call hung until its deadline";
    if (o.done_before_sigterm) {
      EXPECT_EQ(o.code, "OK") << o.transport << ": " << o.message;
    }
    if (o.sent_after_refusal_seen) {
      EXPECT_NE(o.code, "OK") << "a solve was accepted after the server said NOT_SERVING";
      if (o.answered) {
        EXPECT_EQ(o.code, "UNAVAILABLE") << o.message;
      }
    }
    if (!o.answered) {
      ++transport_failures;
      continue;
    }
    ++answered[o.transport + " " + o.code];
    if (o.code == "OK") {
      ++ok;
      ok_ms.push_back(o.ms);
      if (o.done_before_sigterm) ++ok_before;
      auto row = (*log)->Get(o.run_id);
      ASSERT_TRUE(row.ok()) << "acknowledged run " << o.run_id << " is missing: " << row.status();
      EXPECT_EQ(row->status_code, "OK");
      EXPECT_EQ(row->transport, o.transport);
      EXPECT_TRUE(row->voyage_hours.has_value());
    } else {
      ++refused_by_server;
    }
  }
  auto count = (*log)->Count();
  ASSERT_TRUE(count.ok());
  int answered_total = 0;
  for (const auto& [key, n] : answered) answered_total += n;
  EXPECT_EQ(*count, answered_total);
  std::map<std::string, int> logged;
  RunQuery q;
  q.page_size = 1000;
  auto page = (*log)->List(q);
  ASSERT_TRUE(page.ok());
  for (const RunRecord& r : page->runs) {
    EXPECT_EQ(r.method, "SolveRoute");
    ++logged[r.transport + " " + r.status_code];
  }
  EXPECT_EQ(logged, answered);
  EXPECT_GE(ok, kThreads * kPerThread / 3);

  std::sort(ok_ms.begin(), ok_ms.end());
  std::printf(
      "[ measured ] %d solves from %d threads, SIGTERM after %d answers: %d OK (%d before "
      "SIGTERM; median %.0f ms), %d refused by the server, %d transport failures; /healthz "
      "refusal after %.0f ms (503 seen: %s, gRPC NOT_SERVING seen: %s); exit 0 after %.0f ms; "
      "%lld rows\n",
      kThreads * kPerThread, kThreads, kThreads * kPerThread / 3, ok, ok_before,
      ok_ms.empty() ? 0.0 : ok_ms[ok_ms.size() / 2], refused_by_server, transport_failures,
      first_refusal_ms, saw_http_503 ? "yes" : "no", saw_grpc_not_serving ? "yes" : "no", exit_ms,
      static_cast<long long>(*count));
}

// A solve still running when the drain bound runs out is stopped (answered UNAVAILABLE and
// logged), so the process exits soon after the bound instead of when the solve would end.
TEST_F(ServerShutdownTest, DrainBoundStopsALongSolve) {
  constexpr int kDrainMs = 200;
  ASSERT_NO_FATAL_FAILURE(StartServer(/*workers=*/1, /*queue=*/4, kDrainMs));
  // Upolu to Moorea at dn 3 in a synthetic field: well over a second of solving.
  const v1::SolveRouteRequest slow =
      Route(-13.917, -171.75, -17.53, -149.83, 3, "synthetic:seed=1");
  auto channel = NewChannel();
  auto stub = v1::Routing::NewStub(channel);
  auto http = NewHttpClient(5);
  {
    // Build and cache its grids first (a 50 ms deadline stops it at the first rank).
    grpc::ClientContext ctx;
    Prepare(&ctx, 50);
    v1::SolveRouteResponse r;
    EXPECT_EQ(stub->SolveRoute(&ctx, slow, &r).error_code(), grpc::StatusCode::DEADLINE_EXCEEDED);
    // The client's deadline can pass before the server's job has even started, so "no busy
    // worker" alone proves nothing: wait until the server has answered that job (its count in
    // wxroute_requests_total, taken when the job ends), then until the worker is free again.
    const auto t0 = Clock::now();
    bool answered = false;
    for (;;) {
      auto res = http->Get("/metrics");
      ASSERT_TRUE(res);
      const bool answered_before = answered;  // busy 0 counts only in a later scrape
      answered = answered ||
                 res->body.find(
                     "wxroute_requests_total{method=\"SolveRoute\","
                     "code=\"DEADLINE_EXCEEDED\",transport=\"grpc\"} 1\n") != std::string::npos;
      if (answered_before && res->body.find("wxroute_busy_workers 0\n") != std::string::npos) break;
      ASSERT_LT(MsSince(t0), 20000.0) << "the first solve was never answered: " << res->body;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
  grpc::Status slow_status;
  std::thread client([&] {
    grpc::ClientContext ctx;
    Prepare(&ctx, 30000);
    v1::SolveRouteResponse r;
    slow_status = stub->SolveRoute(&ctx, slow, &r);
  });
  const auto t0 = Clock::now();
  for (;;) {
    auto res = http->Get("/metrics");
    ASSERT_TRUE(res);
    if (res->body.find("wxroute_busy_workers 1\n") != std::string::npos) break;
    ASSERT_LT(MsSince(t0), 10000.0) << "the slow solve never started";
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  const auto term0 = Clock::now();
  process_->Signal(SIGTERM);
  // Keep this client's channel busy while waiting: an idle gRPC client acks the server's
  // shutdown GOAWAY ping only at its next backup poll (seconds), and the server would wait
  // for that up to its 2 s transport grace.
  int status = 0;
  bool exited = false;
  while (!exited && MsSince(term0) < 20000.0) {
    int serving = -1;
    (void)HealthCheck(channel, "", 100, &serving);
    exited = process_->WaitExit(5, &status);
  }
  const double exit_ms = MsSince(term0);
  client.join();
  ASSERT_TRUE(exited);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
  // Stopped at the drain bound (not run to its end): answered UNAVAILABLE, naming the drain.
  EXPECT_EQ(slow_status.error_code(), grpc::StatusCode::UNAVAILABLE) << slow_status.error_message();
  EXPECT_THAT(slow_status.error_message(), HasSubstr("drain"));
  std::printf("[ measured ] drain bound %d ms with a running solve: exit 0 after %.0f ms\n",
              kDrainMs, exit_ms);

  auto log = RunLog::Open(db_path_);
  ASSERT_TRUE(log.ok()) << log.status();
  RunQuery q;
  q.route_key = MakeRouteKey(-13.917, -171.75, -17.53, -149.83);
  auto page = (*log)->List(q);
  ASSERT_TRUE(page.ok());
  ASSERT_EQ(page->runs.size(), 2u);
  EXPECT_EQ(page->runs[0].status_code, "UNAVAILABLE") << page->runs[0].status_message;
  EXPECT_EQ(page->runs[1].status_code, "DEADLINE_EXCEEDED");
  std::printf("[ measured ] drain bound %d ms with a running solve: exit 0 after %.0f ms\n",
              kDrainMs, exit_ms);
}

}  // namespace
}  // namespace wxroute::server
