#include "server/wxroute_server.h"

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>
#include <grpcpp/impl/server_builder_option.h>
#include <grpcpp/impl/server_builder_plugin.h>
#include <spdlog/spdlog.h>
#include <sys/socket.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <future>
#include <thread>

#include "absl/strings/numbers.h"
#include "absl/strings/str_format.h"
#include "core/common/data_dir.h"
#include "server/grpc_routing.h"
#include "server/rest_routes.h"
#include "server/server_calls.h"
#include "store/store_url.h"

namespace wxroute::server {
namespace {

// Leaves gRPC reflection out of a server that needs a token (the reflection service cannot check
// it, and would hand the schema to anyone), and in otherwise. The plugin is process-wide once
// initialised, so each builder removes or adds it for itself.
class ReflectionOption final : public grpc::ServerBuilderOption {
 public:
  explicit ReflectionOption(bool enable) : enable_(enable) {}
  void UpdateArguments(grpc::ChannelArguments*) override {}
  void UpdatePlugins(std::vector<std::unique_ptr<grpc::ServerBuilderPlugin>>* plugins) override {
    std::erase_if(*plugins, [](const std::unique_ptr<grpc::ServerBuilderPlugin>& p) {
      return p->name() == "proto_server_reflection";
    });
    if (enable_)
      plugins->push_back(std::make_unique<grpc::reflection::ProtoServerReflectionPlugin>());
  }

 private:
  bool enable_;
};

// Splits "HOST:PORT" (an IPv6 host may be in brackets).
bool SplitListen(const std::string& listen, std::string* host, int* port) {
  const size_t colon = listen.rfind(':');
  if (colon == std::string::npos) return false;
  *host = listen.substr(0, colon);
  if (host->size() > 2 && host->front() == '[' && host->back() == ']') {
    *host = host->substr(1, host->size() - 2);
  }
  return absl::SimpleAtoi(listen.substr(colon + 1), port);
}

}  // namespace

absl::Status WxrouteServer::Impl::CheckGrpcServing() {
  if (stopping.load()) return absl::UnavailableError("the server is shutting down");
  // grpc.health.v1.Health/Check with an empty HealthCheckRequest; the answer
  // HealthCheckResponse{status = SERVING (1)} is the two bytes 08 01.
  grpc::Slice empty;
  grpc::ByteBuffer request(&empty, 1), response;  // a valid, empty message (not a null buffer)
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(2));
  grpc::GenericStub stub(self_channel);
  std::promise<grpc::Status> result;
  stub.UnaryCall(&ctx, "/grpc.health.v1.Health/Check", grpc::StubOptions(), &request, &response,
                 [&result](grpc::Status st) { result.set_value(std::move(st)); });
  const grpc::Status st = result.get_future().get();
  if (!st.ok()) {
    return absl::UnavailableError(absl::StrFormat("the gRPC listener (port %d) does not answer: %s",
                                                  grpc_port, st.error_message()));
  }
  std::vector<grpc::Slice> slices;
  std::string bytes;
  if (response.Dump(&slices).ok()) {
    for (const grpc::Slice& sl : slices) {
      bytes.append(reinterpret_cast<const char*>(sl.begin()), sl.size());
    }
  }
  if (bytes != std::string("\x08\x01", 2)) {
    return absl::UnavailableError("the gRPC health service does not report SERVING");
  }
  return absl::OkStatus();
}

namespace {

using Impl = WxrouteServer::Impl;

// The stores and caches: the run log, the data cache (datasets and polars), the worker pool
// and their gauges. Local files (user polars, the default SQLite study store) sit next to a
// SQLite run log, or in the working directory when the run log is a PostgreSQL database: that
// folder goes to `local_dir`.
absl::Status OpenRunLogAndCaches(Impl& s, const std::string& db_password,
                                 std::filesystem::path* local_dir) {
  const ServerConfig& config = s.config;
  auto log = RunLog::Open(config.db_path, db_password);
  if (!log.ok()) return log.status();
  s.log = std::move(*log);
  spdlog::info("run log: {} ({})", s.log->path(), s.log->backend());
  *local_dir = store::IsPostgresUrl(config.db_path)
                   ? std::filesystem::current_path()
                   : std::filesystem::absolute(store::ParseStoreLocation(config.db_path)->target)
                         .parent_path();
  const std::string data_dir = config.data_dir.empty() ? DefaultDataDir() : config.data_dir;
  std::string polar_dir = config.user_polar_dir;
  if (polar_dir.empty()) polar_dir = (*local_dir / "polars").string();
  s.cache = std::make_unique<DataCache>(data_dir, polar_dir, config.cache_bytes);
  s.metrics = std::make_unique<ServerMetrics>(s.registry);
  s.pool = std::make_unique<WorkerPool>(config.workers, size_t(config.queue_capacity));
  WorkerPool* pool = s.pool.get();
  DataCache* cache = s.cache.get();
  s.metrics->queue_depth.Bind({}, [pool] { return double(pool->queue_depth()); });
  s.metrics->busy_workers.Bind({}, [pool] { return double(pool->busy_workers()); });
  for (const char* kind : {"dataset", "polar"}) {
    const bool ds = std::string(kind) == "dataset";
    auto stats = [cache, ds] { return ds ? cache->DatasetStats() : cache->PolarStats(); };
    s.metrics->cache_hits.Bind({kind}, [stats] { return double(stats().hits); });
    s.metrics->cache_misses.Bind({kind}, [stats] { return double(stats().misses); });
    s.metrics->cache_evictions.Bind({kind}, [stats] { return double(stats().evictions); });
    s.metrics->cache_bytes.Bind({kind}, [stats] { return double(stats().bytes); });
  }
  return absl::OkStatus();
}

// The routing service over the cache, and the study service over its store. The study store
// defaults to the run log's PostgreSQL database, or to studies.db next to a SQLite run log.
absl::Status OpenServices(Impl& s, const std::string& db_password,
                          const std::filesystem::path& local_dir) {
  const ServerConfig& config = s.config;
  ServiceLimits limits;
  limits.max_arcs_per_grid = config.max_arcs_per_grid;
  limits.max_request_bytes = size_t(config.max_request_bytes);
  s.service = std::make_unique<RoutingService>(s.cache.get(), limits);
  std::string study_db = config.study_db_path;
  if (study_db.empty()) {
    study_db =
        store::IsPostgresUrl(config.db_path) ? config.db_path : (local_dir / "studies.db").string();
  }
  auto store = StudyStore::Open(study_db, db_password);
  if (!store.ok()) return store.status();
  s.studies_store = std::move(*store);
  StudyLimits study_limits;
  study_limits.max_solves = config.max_study_solves;
  // A study's grids are solved with the router's default budget (StudyRouteRequest), so the
  // check before storing may not allow more than that.
  study_limits.max_arcs_per_grid = std::min<int64_t>(config.max_arcs_per_grid, kDefaultMaxArcs);
  s.studies = std::make_unique<StudyService>(s.service.get(), s.studies_store.get(), s.pool.get(),
                                             config.workers, study_limits, config.study_lease_ms);
  return absl::OkStatus();
}

// The gRPC server (health SERVING, reflection only without a token), and the loopback channel
// to it that /readyz asks.
absl::Status StartGrpc(Impl& s) {
  const ServerConfig& config = s.config;
  grpc::EnableDefaultHealthCheckService(true);
  s.grpc_service = NewGrpcRouting(&s);
  grpc::ServerBuilder builder;
  builder.SetOption(std::make_unique<ReflectionOption>(config.bearer_token.empty()));
  builder.AddListeningPort(config.grpc_listen, grpc::InsecureServerCredentials(), &s.grpc_port);
  builder.RegisterService(s.grpc_service.get());
  builder.SetMaxReceiveMessageSize(int(config.max_request_bytes));
  s.grpc_server = builder.BuildAndStart();
  if (!s.grpc_server || s.grpc_port == 0) {
    return absl::UnavailableError(absl::StrFormat(
        "cannot listen for gRPC on %s (in use, or not a local address?)", config.grpc_listen));
  }
  s.grpc_server->GetHealthCheckService()->SetServingStatus(true);
  std::string host;
  int unused = 0;
  SplitListen(config.grpc_listen, &host, &unused);
  if (host.empty() || host == "0.0.0.0") host = "127.0.0.1";
  if (host == "::") host = "::1";
  if (host.find(':') != std::string::npos) host = "[" + host + "]";
  grpc::ChannelArguments args;
  args.SetInt(GRPC_ARG_ENABLE_HTTP_PROXY, 0);
  s.self_channel = grpc::CreateCustomChannel(absl::StrFormat("%s:%d", host, s.grpc_port),
                                             grpc::InsecureChannelCredentials(), args);
  return absl::OkStatus();
}

// The REST routes, bound to their port (not served yet). On failure the gRPC server is stopped.
absl::Status BindHttp(Impl& s) {
  const ServerConfig& config = s.config;
  RegisterRestRoutes(s);
  std::string host;
  int port = 0;
  if (!SplitListen(config.http_listen, &host, &port)) {
    return InvalidArgument("http_listen \"%s\" is not HOST:PORT", config.http_listen);
  }
  s.http_port =
      port == 0 ? s.http.bind_to_any_port(host) : (s.http.bind_to_port(host, port) ? port : -1);
  if (s.http_port <= 0) {
    s.grpc_server->Shutdown();
    return absl::UnavailableError(absl::StrFormat(
        "cannot listen for HTTP on %s (in use, or not a local address?)", config.http_listen));
  }
  // cpp-httplib 0.11 listens with a backlog of 5: a burst of new connections overflows it and
  // the kernel drops or resets some of them, unanswered and unlogged. Listening again on the
  // bound socket raises the backlog (Linux updates it in place).
  if (s.http_listen_fd >= 0 && ::listen(s.http_listen_fd, SOMAXCONN) != 0) {
    spdlog::warn("cannot raise the HTTP listen backlog: {}", std::strerror(errno));
  }
  return absl::OkStatus();
}

// The gauges and counters of the studies and of the REST connections.
void BindServingMetrics(Impl& s) {
  StudyService* st = s.studies.get();
  s.metrics->study_departures.Bind({"solved"}, [st] { return double(st->departures_solved()); });
  s.metrics->study_departures.Bind({"stored"},
                                   [st] { return double(st->departures_from_store()); });
  s.metrics->study_solves.Bind({}, [st] { return double(st->solves()); });
  HttpFront* front = &s.http;
  Impl* raw = &s;
  s.registry.AddGauge("wxroute_http_open_connections", "REST connections open, idle ones included")
      .Bind({}, [front] { return double(front->open_connections()); });
  s.registry
      .AddCounter("wxroute_http_refused_connections_total",
                  "REST connections answered 503 because http_max_connections were open")
      .Bind({}, [front] { return double(front->refused_connections()); });
  s.registry
      .AddCounter("wxroute_unlogged_requests_total",
                  "Requests that failed authentication beyond the run log's rate for them")
      .Bind({}, [raw] { return double(raw->unlogged.load()); });
}

// Serves the bound REST port on its own thread.
void ServeHttp(Impl& s) {
  const ServerConfig& config = s.config;
  HttpFrontOptions http_options;
  http_options.threads = config.http_threads;
  http_options.max_connections = config.http_max_connections;
  http_options.keep_alive_ms = config.http_keep_alive_ms;
  http_options.header_timeout_ms = config.http_header_timeout_ms;
  http_options.read_timeout_ms = config.http_read_timeout_ms;
  Impl* raw = &s;
  s.http_thread = std::thread([raw, http_options] { raw->http.Serve(http_options); });
}

}  // namespace

StatusOr<std::unique_ptr<WxrouteServer>> WxrouteServer::Start(const ServerConfig& config) {
  if (Status s = ValidateServerConfig(config); !s.ok()) return s;
  auto impl = std::make_unique<Impl>(config);
  spdlog::info("wxroute-server {} starting: {}", WXROUTE_VERSION, DescribeServerConfig(config));
  std::string db_password;
  if (!config.db_password_file.empty()) {
    auto password = store::ReadPasswordFile(config.db_password_file);
    if (!password.ok()) return password.status();
    db_password = *std::move(password);
  }
  std::filesystem::path local_dir;
  if (Status s = OpenRunLogAndCaches(*impl, db_password, &local_dir); !s.ok()) return s;
  if (Status s = OpenServices(*impl, db_password, local_dir); !s.ok()) return s;
  if (Status s = StartGrpc(*impl); !s.ok()) return s;
  if (Status s = BindHttp(*impl); !s.ok()) return s;
  BindServingMetrics(*impl);
  impl->studies->ResumeAll();
  ServeHttp(*impl);
  spdlog::info("serving gRPC on port {} and REST on port {} with {} workers", impl->grpc_port,
               impl->http_port, config.workers);
  return std::unique_ptr<WxrouteServer>(new WxrouteServer(std::move(impl)));
}

WxrouteServer::WxrouteServer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

WxrouteServer::~WxrouteServer() { Shutdown(); }

int WxrouteServer::grpc_port() const { return impl_->grpc_port; }
int WxrouteServer::http_port() const { return impl_->http_port; }

const std::vector<RegisteredRoute>& WxrouteServer::rest_routes() const {
  return impl_->rest_routes;
}

void WxrouteServer::Shutdown() {
  std::call_once(impl_->shutdown_once, [this] {
    Impl& s = *impl_;
    spdlog::info("shutting down: NOT_SERVING, draining for up to {} ms", s.config.drain_ms);
    s.grpc_server->GetHealthCheckService()->SetServingStatus(false);
    s.stopping.store(true);
    // Running and queued solves finish (or are answered UNAVAILABLE) before the transports go.
    // At the drain bound the pool drops what is queued and the solves still running are
    // cancelled, so shutdown takes the bound plus one rank, not the rest of the longest solve.
    // Studies stop at once: what they solved is stored and they resume at the next start.
    s.studies->Shutdown();
    std::thread canceller([&s] { s.CancelAtDrainBound(); });
    s.pool->Shutdown(std::chrono::milliseconds(s.config.drain_ms));
    {
      std::lock_guard lock(s.running_mu);
      s.drained = true;
    }
    s.drained_cv.notify_all();
    canceller.join();
    s.grpc_server->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(2));
    s.http.Stop();
    if (s.http_thread.joinable()) s.http_thread.join();
    spdlog::info("stopped");
    std::lock_guard lock(s.done_mu);
    s.done = true;
    s.done_cv.notify_all();
  });
}

void WxrouteServer::Wait() {
  std::unique_lock lock(impl_->done_mu);
  impl_->done_cv.wait(lock, [this] { return impl_->done; });
}

}  // namespace wxroute::server
