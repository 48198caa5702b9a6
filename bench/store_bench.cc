// Durable run-log inserts per second with concurrent writers on each backend: a SQLite file in a
// temporary directory, and a PostgreSQL server started here as in the tests (tests/pg_fixture.h:
// initdb in a temporary directory, fsync on, as `nobody` when root) or the database given by
// --pg URL. Every Insert returns only once its group commit is synced. Prints the figures
// recorded in bench/RESULTS.md.
//
//   store_bench [--writers 16] [--seconds 5] [--pg postgresql://USER@HOST:PORT/DB]
#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "server/run_log.h"
#include "tests/pg_fixture.h"
#include "tests/temp_dir.h"

namespace {

using wxroute::server::MakeRouteKey;
using wxroute::server::RunLog;
using wxroute::server::RunRecord;

// A solve's row as the server writes it (a 400-byte request).
RunRecord Row(int i) {
  RunRecord r;
  r.method = "SolveRoute";
  r.transport = "http";
  r.received_unix_ms = 1'700'000'000'000 + i;
  r.started_unix_ms = r.received_unix_ms + 1;
  r.finished_unix_ms = r.received_unix_ms + 60;
  r.peer = "ipv4:127.0.0.1:53522";
  r.request_json = std::string(R"({"start":{"lat":-17.53,"lon":-149.83},"finish":{"lat":-9.8,)") +
                   R"("lon":-139.03},"departure":"2000-07-01T00:00:00Z","dnNm":20,)" +
                   R"("datasetId":"tahiti-2000-07","polarId":"first40"})" + std::string(250, ' ');
  r.status_code = "OK";
  r.route_key = MakeRouteKey(-17.53, -149.83, -9.8, -139.03);
  r.voyage_hours = 208.4;
  r.gci_fine = 0.01;
  r.half_width_hours = 1.0;
  r.convergence = "monotone";
  r.grids = 5;
  r.arcs = 123456789;
  r.solve_ms = 55.0;
  r.dataset_id = "tahiti-2000-07";
  r.dataset_sha256 = std::string(64, 'a');
  r.polar_id = "first40";
  r.polar_sha256 = std::string(64, 'b');
  r.server_version = "bench";
  r.lattice = "converging";
  r.arc_model = "hull";
  r.estimator = "least_squares";
  r.ladder_grids = 5;
  r.arc_weather = "trapezoid";
  return r;
}

void Run(const char* name, RunLog& log, int writers, double seconds) {
  std::atomic<bool> stop{false};
  std::atomic<int64_t> failed{0};
  std::vector<std::vector<double>> latencies(static_cast<size_t>(writers));
  std::vector<std::thread> threads;
  const RunLog::CommitStats before = log.commit_stats();
  const auto t0 = std::chrono::steady_clock::now();
  for (int w = 0; w < writers; ++w) {
    threads.emplace_back([&, w] {
      for (int i = 0; !stop.load(std::memory_order_relaxed); ++i) {
        const auto s = std::chrono::steady_clock::now();
        if (!log.Insert(Row(w * 10'000'000 + i)).ok()) ++failed;
        latencies[static_cast<size_t>(w)].push_back(
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - s)
                .count());
      }
    });
  }
  std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
  stop = true;
  for (std::thread& t : threads) t.join();
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::vector<double> all;
  for (const auto& l : latencies) all.insert(all.end(), l.begin(), l.end());
  std::sort(all.begin(), all.end());
  const RunLog::CommitStats after = log.commit_stats();
  const int64_t rows = after.rows - before.rows;
  const int64_t batches = after.batches - before.batches;
  auto pct = [&](double p) {
    return all.empty() ? 0.0 : all[std::min(all.size() - 1, size_t(p * double(all.size())))];
  };
  std::printf(
      "%-10s %2d writers: %8.0f durable inserts/s (%lld in %.1f s, %lld failed), %lld commits, "
      "%.1f rows per commit, latency p50 %.2f ms p99 %.2f ms\n",
      name, writers, double(rows) / elapsed, static_cast<long long>(rows), elapsed,
      static_cast<long long>(failed.load()), static_cast<long long>(batches),
      batches > 0 ? double(rows) / double(batches) : 0.0, pct(0.5), pct(0.99));
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  int writers = 16;
  double seconds = 5;
  std::string pg_url;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (std::strcmp(argv[i], "--writers") == 0)
      writers = std::clamp(std::atoi(argv[i + 1]), 1, 256);
    if (std::strcmp(argv[i], "--seconds") == 0) {
      seconds = std::clamp(std::atof(argv[i + 1]), 0.5, 600.0);
    }
    if (std::strcmp(argv[i], "--pg") == 0) pg_url = argv[i + 1];
  }
  spdlog::set_level(spdlog::level::warn);
  wxroute::testing_support::ScopedTempDir dir("store_bench");

  {
    auto log = RunLog::Open(dir.File("runs.db"));
    if (!log.ok()) {
      std::fprintf(stderr, "sqlite: %s\n", std::string(log.status().message()).c_str());
      return 1;
    }
    Run("sqlite", **log, 1, seconds);
    Run("sqlite", **log, writers, seconds);
  }

  std::unique_ptr<wxroute::testing_support::PostgresServer> pg;
  std::string password;
  if (pg_url.empty()) {
    std::string error;
    pg = wxroute::testing_support::PostgresServer::Start(&error);
    if (pg == nullptr) {
      std::fprintf(stderr, "postgresql: cannot start a server: %s\n", error.c_str());
      return 1;
    }
    pg_url = pg->Url();
    password = wxroute::testing_support::PostgresServer::kPassword;
  }
  auto log = RunLog::Open(pg_url, password);
  if (!log.ok()) {
    std::fprintf(stderr, "postgresql: %s\n", std::string(log.status().message()).c_str());
    return 1;
  }
  Run("postgresql", **log, 1, seconds);
  Run("postgresql", **log, writers, seconds);
  return 0;
}
