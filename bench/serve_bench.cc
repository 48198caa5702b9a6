// Serving figures for bench/RESULTS.md: an in-process wxroute-server on loopback, driven with
// the project's own gRPC stubs. Serving overhead (parse, cache look-up, serialise, run log)
// above the solve; requests per second at d_n = 20 nm with the environment cached; p50/p99
// latency under 16 concurrent clients.
#include <grpcpp/grpcpp.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <thread>
#include <vector>

#include "core/common/data_dir.h"
#include "core/common/time_utc.h"
#include "core/polar/polar_catalog.h"
#include "core/router/router.h"
#include "core/weather/dataset.h"
#include "google/protobuf/util/time_util.h"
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

wxroute::v1::SolveRouteRequest Request() {
  wxroute::v1::SolveRouteRequest r;
  r.mutable_start()->set_lat(-17.53);
  r.mutable_start()->set_lon(-149.83);
  r.mutable_finish()->set_lat(-9.80);
  r.mutable_finish()->set_lon(-139.03);
  *r.mutable_departure() = google::protobuf::util::TimeUtil::MillisecondsToTimestamp(
      std::llround(*wxroute::ParseUtcHours("2000-07-01T00:00Z") * 3.6e6));
  r.set_dn_nm(20);
  r.set_dataset_id("tahiti-2000-07");
  r.set_polar_id("boeck-v2");
  return r;
}

}  // namespace

int main() {
  using namespace wxroute;
  const std::string dir = "/tmp/wxroute_serve_bench";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  server::ServerConfig config;
  config.grpc_listen = "127.0.0.1:0";
  config.http_listen = "127.0.0.1:0";
  config.db_path = dir + "/runs.db";
  config.workers = 2;
  config.queue_capacity = 64;
  auto srv = server::WxrouteServer::Start(config);
  if (!srv.ok()) {
    std::fprintf(stderr, "%s\n", std::string(srv.status().message()).c_str());
    return 1;
  }
  const std::string address = "127.0.0.1:" + std::to_string((*srv)->grpc_port());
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
  RouteRequest local;
  local.start = {-17.53, -149.83};
  local.finish = {-9.80, -139.03};
  local.departure_hours = *ParseUtcHours("2000-07-01T00:00Z");
  local.dn_nm = 20;
  (void)router.Solve(local, polar, *dataset->weather());
  std::vector<double> solo_local, solo_served;
  for (int i = 0; i < 41; ++i) {
    auto t0 = Clock::now();
    (void)router.Solve(local, polar, *dataset->weather());
    solo_local.push_back(MsSince(t0));
    t0 = Clock::now();
    (void)call(*stub);
    solo_served.push_back(MsSince(t0));
  }
  const double p50_local = Percentile(solo_local, 0.5), p50_served = Percentile(solo_served, 0.5);
  std::printf(
      "wxroute serve_bench: Moorea -> Hiva Oa, tahiti-2000-07, d_n 20 nm with error bars "
      "(%.2f h), 2 workers\n\n",
      first.voyage_hours());
  std::printf(
      "one client, median of 41: in-process solve %.2f ms, through gRPC %.2f ms: serving "
      "overhead %.2f ms\n",
      p50_local, p50_served, p50_served - p50_local);

  for (int clients : {1, 4, 16}) {
    const int per_client = clients == 16 ? 25 : 50;
    std::vector<std::vector<double>> lat(clients);
    std::atomic<int> errors{0};
    const auto t0 = Clock::now();
    std::vector<std::thread> threads;
    for (int c = 0; c < clients; ++c) {
      threads.emplace_back([&, c] {
        auto s =
            v1::Routing::NewStub(grpc::CreateChannel(address, grpc::InsecureChannelCredentials()));
        for (int i = 0; i < per_client; ++i) {
          const auto t = Clock::now();
          grpc::ClientContext ctx;
          ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
          v1::SolveRouteResponse response;
          if (!s->SolveRoute(&ctx, request, &response).ok()) ++errors;
          lat[c].push_back(MsSince(t));
        }
      });
    }
    for (auto& t : threads) t.join();
    const double wall = MsSince(t0) / 1000.0;
    std::vector<double> all;
    for (auto& v : lat) all.insert(all.end(), v.begin(), v.end());
    std::printf(
        "%2d concurrent clients: %4zu requests in %.2f s = %6.1f requests/s; latency p50 "
        "%.1f ms, p99 %.1f ms; %d errors\n",
        clients, all.size(), wall, double(all.size()) / wall, Percentile(all, 0.5),
        Percentile(all, 0.99), errors.load());
  }
  (*srv)->Shutdown();
  std::filesystem::remove_all(dir);
  return 0;
}
