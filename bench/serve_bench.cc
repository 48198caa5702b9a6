// Serving figures for bench/RESULTS.md: an in-process wxroute-server on loopback, driven with
// the project's own gRPC stubs. Serving overhead (parse, cache look-up, serialise, run log)
// above the solve; requests per second at d_n = 20 nm with the environment cached; p50/p99
// latency under 16 concurrent clients. Then the speeds the tests do not assert (a test checks
// what happens, a benchmark how fast): how soon a deadline, a client cancel and the drain bound
// stop a running solve, how long the worker pool takes to refuse a job, and durable run-log
// inserts per second.
#include <grpcpp/grpcpp.h>
#include <spawn.h>
#include <stdlib.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <latch>
#include <memory>
#include <optional>
#include <thread>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "api/timestamps.h"
#include "core/common/data_dir.h"
#include "core/common/time_utc.h"
#include "core/polar/polar_catalog.h"
#include "core/router/router.h"
#include "core/weather/dataset.h"
#include "google/protobuf/util/time_util.h"
#include "server/routing_service.h"
#include "server/run_log.h"
#include "server/worker_pool.h"
#include "server/wxroute_server.h"
#include "wxroute/v1/routing.grpc.pb.h"

namespace {

using Clock = std::chrono::steady_clock;
double MsSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}
double Percentile(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, size_t(p * double(v.size())))];
}

// The request's lattice ("" = the default), from --lattice.
std::string g_lattice;

wxroute::v1::SolveRouteRequest Request() {
  wxroute::v1::SolveRouteRequest r;
  if (!g_lattice.empty()) r.mutable_options()->set_lattice(g_lattice);
  r.mutable_start()->set_lat(-17.53);
  r.mutable_start()->set_lon(-149.83);
  r.mutable_finish()->set_lat(-9.80);
  r.mutable_finish()->set_lon(-139.03);
  *r.mutable_departure() = wxroute::api::ToTimestamp(*wxroute::ParseUtcHours("2000-07-01T00:00Z"));
  r.set_dn_nm(20);
  r.set_dataset_id("tahiti-2000-07");
  r.set_polar_id("boeck-v2");
  return r;
}

// Upolu -> Moorea at d_n 3 nm in a synthetic field: well over a second of solving, to be
// stopped in the middle.
wxroute::v1::SolveRouteRequest SlowRequest() {
  wxroute::v1::SolveRouteRequest r = Request();
  r.mutable_start()->set_lat(-13.917);
  r.mutable_start()->set_lon(-171.75);
  r.mutable_finish()->set_lat(-17.53);
  r.mutable_finish()->set_lon(-149.83);
  r.set_dn_nm(3);
  r.set_dataset_id("synthetic:seed=1");
  return r;
}

grpc::Status Solve(wxroute::v1::Routing::Stub& stub, const wxroute::v1::SolveRouteRequest& request,
                   std::chrono::milliseconds deadline, grpc::ClientContext* ctx = nullptr) {
  grpc::ClientContext own;
  if (ctx == nullptr) ctx = &own;
  ctx->set_deadline(std::chrono::system_clock::now() + deadline);
  wxroute::v1::SolveRouteResponse response;
  return stub.SolveRoute(ctx, request, &response);
}

// The newest run-log row of the slow route once there are `n`, waiting at most 20 s.
std::optional<wxroute::server::RunRecord> NthSlowRow(const wxroute::server::RunLog& log, size_t n) {
  wxroute::server::RunQuery q;
  q.route_key = wxroute::server::MakeRouteKey(-13.917, -171.75, -17.53, -149.83);
  for (const auto t0 = Clock::now(); MsSince(t0) < 20000;) {
    auto page = log.List(q);
    if (page.ok() && page->runs.size() >= n) return page->runs.front();
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return std::nullopt;
}

// 50 ms deadlines and client cancels at 100 ms on the slow route: when the client has its
// answer, and when the server had stopped the solve (its run-log row's finish).
void StopFigures(const std::string& address, const std::string& db_path) {
  using wxroute::v1::Routing;
  auto stub = Routing::NewStub(grpc::CreateChannel(address, grpc::InsecureChannelCredentials()));
  auto log = wxroute::server::RunLog::Open(db_path);
  if (!log.ok()) {
    std::fprintf(stderr, "%s\n", std::string(log.status().message()).c_str());
    std::exit(1);
  }
  const wxroute::v1::SolveRouteRequest slow = SlowRequest();
  (void)Solve(*stub, slow, std::chrono::milliseconds(50));  // builds and caches its grids
  size_t rows = 1;
  if (!NthSlowRow(**log, rows)) std::exit(1);
  std::vector<double> deadline_client, deadline_stop, cancel_client, cancel_stop;
  for (int i = 0; i < 5; ++i) {
    auto t0 = Clock::now();
    grpc::Status st = Solve(*stub, slow, std::chrono::milliseconds(50));
    deadline_client.push_back(MsSince(t0));
    auto row = NthSlowRow(**log, ++rows);
    if (st.error_code() != grpc::StatusCode::DEADLINE_EXCEEDED || !row) std::exit(1);
    deadline_stop.push_back(double(row->finished_unix_ms - row->received_unix_ms));

    grpc::ClientContext ctx;
    std::thread canceller([&ctx] {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      ctx.TryCancel();
    });
    t0 = Clock::now();
    st = Solve(*stub, slow, std::chrono::seconds(60), &ctx);
    cancel_client.push_back(MsSince(t0));
    canceller.join();
    row = NthSlowRow(**log, ++rows);
    if (st.error_code() != grpc::StatusCode::CANCELLED || !row) std::exit(1);
    cancel_stop.push_back(double(row->finished_unix_ms - row->received_unix_ms));
  }
  std::printf(
      "\nstopping a running solve (Upolu -> Moorea, d_n 3, synthetic), median of 5:\n"
      "  50 ms deadline: client answered after %.0f ms, solve stopped %.0f ms after receipt\n"
      "  client cancel at 100 ms: client answered after %.0f ms, solve stopped after %.0f ms\n",
      Percentile(deadline_client, 0.5), Percentile(deadline_stop, 0.5),
      Percentile(cancel_client, 0.5), Percentile(cancel_stop, 0.5));
}

// An in-process server on loopback ports 0 with its run log at config.db_path (exits on failure).
std::unique_ptr<wxroute::server::WxrouteServer> StartServer(wxroute::server::ServerConfig config) {
  config.grpc_listen = "127.0.0.1:0";
  config.http_listen = "127.0.0.1:0";
  auto srv = wxroute::server::WxrouteServer::Start(config);
  if (!srv.ok()) {
    std::fprintf(stderr, "%s\n", std::string(srv.status().message()).c_str());
    std::exit(1);
  }
  return *std::move(srv);
}

// A server with one worker and a 150 ms drain bound, shut down while the slow solve runs.
void DrainFigure(const std::string& dir) {
  using namespace wxroute;
  server::ServerConfig config;
  config.workers = 1;
  config.drain_ms = 150;
  config.db_path = dir + "/drain.db";
  auto srv = StartServer(config);
  auto stub = v1::Routing::NewStub(grpc::CreateChannel(
      "127.0.0.1:" + std::to_string(srv->grpc_port()), grpc::InsecureChannelCredentials()));
  auto log = server::RunLog::Open(config.db_path);
  if (!log.ok()) std::exit(1);
  (void)Solve(*stub, SlowRequest(), std::chrono::milliseconds(50));  // grids cached
  if (!NthSlowRow(**log, 1)) std::exit(1);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // the worker is free again
  grpc::Status slow_status;
  double slow_ms = 0;
  std::thread slow([&] {
    const auto t0 = Clock::now();
    slow_status = Solve(*stub, SlowRequest(), std::chrono::seconds(60));
    slow_ms = MsSince(t0);
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // in its ranks by now
  const auto t0 = Clock::now();
  srv->Shutdown();
  const double shutdown_ms = MsSince(t0);
  slow.join();
  std::printf(
      "shutdown with a running solve, drain bound %lld ms: Shutdown returned after %.0f ms; the "
      "solve's client answered after %.0f ms (status %d: %s)\n",
      static_cast<long long>(config.drain_ms), shutdown_ms, slow_ms,
      static_cast<int>(slow_status.error_code()), slow_status.error_message().c_str());
}

// TrySubmit on a full pool (2 workers busy, 4 queued): the time to refuse, over 10000 calls.
void RejectionFigure() {
  wxroute::server::WorkerPool pool(2, 4);
  std::latch release(1);
  for (int i = 0; i < 6; ++i) (void)pool.TrySubmit([&release] { release.wait(); });
  std::vector<double> us;
  for (int i = 0; i < 10000; ++i) {
    const auto t0 = Clock::now();
    const bool accepted = pool.TrySubmit([] {});
    us.push_back(MsSince(t0) * 1000);
    if (accepted) std::exit(1);
  }
  release.count_down();
  pool.Shutdown(std::chrono::seconds(30));
  std::printf(
      "worker pool full (2 running, 4 queued): TrySubmit refuses in p50 %.2f us, p99 %.2f "
      "us, max %.1f us (10000 calls)\n",
      Percentile(us, 0.5), Percentile(us, 0.99), Percentile(us, 1.0));
}

// Durable single-row inserts (WAL, synchronous=FULL) into a fresh run log in `dir`.
void InsertRateFigure(const std::string& dir) {
  auto log = wxroute::server::RunLog::Open(dir + "/rate.db");
  if (!log.ok()) std::exit(1);
  constexpr int kRows = 400;
  const auto t0 = Clock::now();
  for (int i = 0; i < kRows; ++i) {
    wxroute::server::RunRecord r;  // a solve's row, the request JSON of a small route
    r.method = "SolveRoute";
    r.transport = "grpc";
    r.received_unix_ms = r.started_unix_ms = r.finished_unix_ms = 1'700'000'000'000 + i;
    r.request_json = R"({"start":{"lat":50.1,"lon":-1.2},"finish":{"lat":43.3,"lon":-9.0}})";
    r.status_code = "OK";
    r.voyage_hours = 71.25 + i;
    if (!(*log)->Insert(r).ok()) std::exit(1);
  }
  const double seconds = MsSince(t0) / 1000;
  std::printf("run log: %d durable inserts (WAL, synchronous=FULL) in %.3f s: %.0f rows/s on %s\n",
              kRows, seconds, kRows / seconds, dir.c_str());
}

// ---- Throughput -----------------------------------------------------------------------------

struct DriveResult {
  int requests = 0;
  int errors = 0;
  int mismatches = 0;  // answers whose voyage_hours differ from the first one's
  double wall_s = 0;
  double p50_ms = 0, p99_ms = 0;
};

// `clients` concurrent clients, `total` requests in all (each client sends its share one after
// the other), on one channel per client. The sync client is one thread per client blocked in
// SolveRoute; the async client keeps `clients` calls in flight from gRPC's callback threads
// (no thread per client). Every answer's voyage_hours is checked against `expect_hours`.
DriveResult Drive(const std::string& address, int clients, int total, bool async_client,
                  double expect_hours) {
  using namespace wxroute;
  const v1::SolveRouteRequest request = Request();
  std::vector<std::unique_ptr<v1::Routing::Stub>> stubs;
  for (int c = 0; c < clients; ++c) {
    grpc::ChannelArguments args;
    args.SetInt("wxroute_bench_channel", c);  // one connection per client, not a shared one
    stubs.push_back(v1::Routing::NewStub(
        grpc::CreateCustomChannel(address, grpc::InsecureChannelCredentials(), args)));
  }
  std::vector<std::vector<double>> lat(clients);
  std::atomic<int> errors{0}, mismatches{0};
  auto check = [&](const grpc::Status& st, const v1::SolveRouteResponse& r) {
    if (!st.ok()) {
      if (errors.fetch_add(1) == 0)
        std::fprintf(stderr, "SolveRoute: %s\n", st.error_message().c_str());
    } else if (r.voyage_hours() != expect_hours) {
      mismatches.fetch_add(1);
    }
  };
  const auto t0 = Clock::now();
  if (!async_client) {
    std::vector<std::thread> threads;
    for (int c = 0; c < clients; ++c) {
      threads.emplace_back([&, c] {
        for (int i = c; i < total; i += clients) {
          const auto t = Clock::now();
          grpc::ClientContext ctx;
          ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
          v1::SolveRouteResponse response;
          check(stubs[c]->SolveRoute(&ctx, request, &response), response);
          lat[c].push_back(MsSince(t));
        }
      });
    }
    for (auto& t : threads) t.join();
  } else {
    // Each client is a chain of calls: the callback of one starts the next.
    struct Chain {
      v1::Routing::Stub* stub;
      int left;
      std::vector<double>* lat;
      std::unique_ptr<grpc::ClientContext> ctx;
      v1::SolveRouteResponse response;
      Clock::time_point t;
    };
    std::latch done(clients);
    std::vector<Chain> chains(clients);
    std::function<void(Chain&)> start = [&](Chain& ch) {
      ch.ctx = std::make_unique<grpc::ClientContext>();
      ch.ctx->set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
      ch.response.Clear();
      ch.t = Clock::now();
      ch.stub->async()->SolveRoute(ch.ctx.get(), &request, &ch.response,
                                   [&, &ch = ch](grpc::Status st) {
                                     ch.lat->push_back(MsSince(ch.t));
                                     check(st, ch.response);
                                     if (--ch.left > 0) {
                                       start(ch);
                                     } else {
                                       done.count_down();
                                     }
                                   });
    };
    for (int c = 0; c < clients; ++c) {
      chains[c].stub = stubs[c].get();
      chains[c].left = total / clients + (c < total % clients ? 1 : 0);
      chains[c].lat = &lat[c];
      if (chains[c].left == 0) {
        done.count_down();
        continue;
      }
    }
    for (int c = 0; c < clients; ++c) {
      if (chains[c].left > 0) start(chains[c]);
    }
    done.wait();
  }
  DriveResult out;
  out.wall_s = MsSince(t0) / 1000.0;
  std::vector<double> all;
  for (auto& v : lat) all.insert(all.end(), v.begin(), v.end());
  out.requests = static_cast<int>(all.size());
  out.errors = errors.load();
  out.mismatches = mismatches.load();
  out.p50_ms = Percentile(all, 0.5);
  out.p99_ms = Percentile(all, 0.99);
  return out;
}

double ProcessCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return double(ts.tv_sec) * 1e3 + double(ts.tv_nsec) / 1e6;
}

// Runs Drive in a child process (this binary again, with --drive), so that the server's CPU
// (this process) and the clients' (the child's) are measured apart: both share the machine's
// cores, as a client on the same host would. Returns the child's result and CPU time.
bool DriveInChild(const char* self, const std::string& address, int clients, int total,
                  bool async_client, double expect_hours, DriveResult* result,
                  double* child_cpu_ms) {
  int fds[2];
  if (pipe(fds) != 0) return false;
  const std::string c = std::to_string(clients), n = std::to_string(total);
  const std::string h = absl::StrFormat("%.17g", expect_hours);
  std::vector<std::string> argv_s = {self,
                                     "--drive",
                                     address,
                                     "--clients",
                                     c,
                                     "--requests",
                                     n,
                                     "--expect",
                                     h,
                                     "--client",
                                     async_client ? "async" : "sync"};
  if (!g_lattice.empty()) {
    argv_s.push_back("--lattice");
    argv_s.push_back(g_lattice);
  }
  std::vector<char*> argv;
  for (auto& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, fds[1], 1);
  posix_spawn_file_actions_addclose(&actions, fds[0]);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, "/proc/self/exe", &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  close(fds[1]);
  if (rc != 0) {
    close(fds[0]);
    return false;
  }
  std::string text;
  char buf[512];
  for (ssize_t k; (k = read(fds[0], buf, sizeof buf)) > 0;) text.append(buf, size_t(k));
  close(fds[0]);
  int status = 0;
  rusage ru{};
  if (wait4(pid, &status, 0, &ru) != pid || !WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    return false;
  }
  *child_cpu_ms = double(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) * 1e3 +
                  double(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec) / 1e3;
  return std::sscanf(text.c_str(), "%d %d %d %lf %lf %lf", &result->requests, &result->errors,
                     &result->mismatches, &result->wall_s, &result->p50_ms, &result->p99_ms) == 6;
}

void Usage() {
  std::printf(
      "usage: serve_bench [--clients LIST] [--requests N] [--client sync|async] [--rounds R]\n"
      "                   [--lattice NAME] [--throughput-only]\n"
      "  An in-process wxroute-server (2 workers, queue 64, SQLite run log in a temporary\n"
      "  directory) on loopback; Moorea -> Hiva Oa, tahiti-2000-07, d_n 20 with error bars.\n"
      "  --clients LIST     concurrent clients, comma-separated (default 1,4,16)\n"
      "  --requests N       requests per throughput run (default 2000)\n"
      "  --client KIND      sync: a thread per client blocked in SolveRoute (default);\n"
      "                     async: the callback stub, the calls in flight without threads\n"
      "  --rounds R         throughput runs per client count (default 1)\n"
      "  --lattice NAME     the request's options.lattice (default: the server's, converging)\n"
      "  --throughput-only  skip the stop, drain, rejection and insert figures\n"
      "  The clients run in a child process: the server's CPU (this process) and the clients'\n"
      "  are reported apart, per request, with the rate that CPU allows on 2 idle cores.\n");
}

}  // namespace

int main(int argc, char** argv) {
  using namespace wxroute;
  std::vector<int> client_counts = {1, 4, 16};
  int requests = 2000, rounds = 1;
  bool async_client = false, throughput_only = false;
  std::string drive;
  double expect = 0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "%s needs a value (see --help)\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    auto number = [&](int lo, int hi) {
      const std::string v = value();
      int n = 0;
      if (!absl::SimpleAtoi(v, &n) || n < lo || n > hi) {
        std::fprintf(stderr, "%s must be a whole number from %d to %d, not \"%s\"\n", a.c_str(), lo,
                     hi, v.c_str());
        std::exit(2);
      }
      return n;
    };
    if (a == "--help" || a == "-h") {
      Usage();
      return 0;
    } else if (a == "--clients") {
      client_counts.clear();
      const std::string v = value();
      for (absl::string_view part : absl::StrSplit(v, ',')) {
        int n = 0;
        if (!absl::SimpleAtoi(part, &n) || n < 1 || n > 256) {
          std::fprintf(stderr, "--clients takes numbers from 1 to 256, not \"%s\"\n", v.c_str());
          return 2;
        }
        client_counts.push_back(n);
      }
    } else if (a == "--requests") {
      requests = number(1, 1'000'000);
    } else if (a == "--rounds") {
      rounds = number(1, 100);
    } else if (a == "--client") {
      const std::string v = value();
      if (v != "sync" && v != "async") {
        std::fprintf(stderr, "--client is sync or async, not \"%s\"\n", v.c_str());
        return 2;
      }
      async_client = v == "async";
    } else if (a == "--lattice") {
      g_lattice = value();
    } else if (a == "--throughput-only") {
      throughput_only = true;
    } else if (a == "--drive") {
      drive = value();
    } else if (a == "--expect") {
      if (!absl::SimpleAtod(value(), &expect)) return 2;
    } else {
      std::fprintf(stderr, "unknown argument \"%s\" (see --help)\n", a.c_str());
      return 2;
    }
  }
  if (!drive.empty()) {  // the child: drive the server, print one line of figures
    const DriveResult r = Drive(drive, client_counts.front(), requests, async_client, expect);
    std::printf("%d %d %d %.6f %.6f %.6f\n", r.requests, r.errors, r.mismatches, r.wall_s, r.p50_ms,
                r.p99_ms);
    return 0;
  }

  // A directory of its own (mkdtemp), removed at the end.
  const char* tmp = std::getenv("TMPDIR");
  std::string pattern =
      std::string(tmp != nullptr && *tmp != '\0' ? tmp : "/tmp") + "/wxroute_serve_bench.XXXXXX";
  if (mkdtemp(pattern.data()) == nullptr) {
    std::perror(pattern.c_str());
    return 1;
  }
  const std::string dir = pattern;
  server::ServerConfig config;
  config.workers = 2;
  config.queue_capacity = 64;
  config.db_path = dir + "/runs.db";
  auto srv = StartServer(config);
  const std::string address = "127.0.0.1:" + std::to_string(srv->grpc_port());
  auto channel = grpc::CreateChannel(address, grpc::InsecureChannelCredentials());
  auto stub = v1::Routing::NewStub(channel);
  const v1::SolveRouteRequest request = Request();
  auto call = [&](v1::Routing::Stub& s) {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
    v1::SolveRouteResponse response;
    const grpc::Status st = s.SolveRoute(&ctx, request, &response);
    if (!st.ok()) {
      std::fprintf(stderr, "SolveRoute: %s\n", st.error_message().c_str());
      std::exit(1);
    }
    return response;
  };
  // Warm the caches (dataset, polar, grids, land).
  const v1::SolveRouteResponse first = call(*stub);

  // The same solve in process, environment cached: the floor the server adds to.
  auto dataset = *LoadDataset("tahiti-2000-07", DefaultDataDir());
  auto polar = *LoadPolar("boeck-v2", DefaultDataDir());
  Router router;
  // The server's own conversion of the request, so that the same solve is timed.
  auto converted = server::RoutingService::ToRouteRequest(request, server::ServiceLimits{});
  if (!converted.ok()) {
    std::fprintf(stderr, "%s\n", std::string(converted.status().message()).c_str());
    return 1;
  }
  RouteRequest local = *converted;
  (void)router.Solve(local, polar, *dataset->weather());
  std::vector<double> solo_local, solo_served, cpu_local;
  for (int i = 0; i < 41; ++i) {
    auto t0 = Clock::now();
    double c0 = ProcessCpuMs();
    (void)router.Solve(local, polar, *dataset->weather());
    solo_local.push_back(MsSince(t0));
    cpu_local.push_back(ProcessCpuMs() - c0);
    t0 = Clock::now();
    (void)call(*stub);
    solo_served.push_back(MsSince(t0));
  }
  const double p50_local = Percentile(solo_local, 0.5), p50_served = Percentile(solo_served, 0.5);
  std::printf(
      "wxroute serve_bench: Moorea -> Hiva Oa, tahiti-2000-07, d_n 20 nm with error bars "
      "(%.2f h), 2 workers, %s client\n\n",
      first.voyage_hours(), async_client ? "async" : "sync");
  std::printf("the answer: %zu bytes, %d waypoints, %d grids, %d isochrones, %lld arcs\n",
              first.ByteSizeLong(), first.waypoints_size(), first.error_bar().grids_size(),
              first.isochrones_size(), static_cast<long long>(first.stats().arcs_evaluated()));
  std::printf(
      "one client, median of 41: in-process solve %.2f ms (CPU %.2f ms), through gRPC %.2f ms: "
      "serving overhead %.2f ms\n",
      p50_local, Percentile(cpu_local, 0.5), p50_served, p50_served - p50_local);

  double load[3] = {0, 0, 0};
  for (int clients : client_counts) {
    for (int round = 0; round < rounds; ++round) {
      DriveResult r;
      double client_cpu = 0;
      const double c0 = ProcessCpuMs();
      if (!DriveInChild(argv[0], address, clients, requests, async_client, first.voyage_hours(), &r,
                        &client_cpu)) {
        std::fprintf(stderr, "the client process failed\n");
        return 1;
      }
      const double server_cpu = (ProcessCpuMs() - c0) / r.requests;
      client_cpu /= r.requests;
      getloadavg(load, 3);
      std::printf(
          "%2d clients: %5d requests in %.2f s = %6.1f requests/s; p50 %.1f ms, p99 %.1f ms; "
          "%d errors, %d answers differing; CPU per request: server %.3f ms, clients %.3f ms "
          "(2 idle cores: %.0f requests/s, %.0f with the clients elsewhere); load %.1f\n",
          clients, r.requests, r.wall_s, double(r.requests) / r.wall_s, r.p50_ms, r.p99_ms,
          r.errors, r.mismatches, server_cpu, client_cpu, 2000.0 / (server_cpu + client_cpu),
          2000.0 / server_cpu, load[0]);
      std::fflush(stdout);
    }
  }
  if (!throughput_only) {
    StopFigures(address, config.db_path);
    srv->Shutdown();
    DrainFigure(dir);
    RejectionFigure();
    InsertRateFigure(dir);
  } else {
    srv->Shutdown();
  }
  std::filesystem::remove_all(dir);
  return 0;
}
