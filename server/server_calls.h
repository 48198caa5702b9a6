// The state of a running wxroute-server (WxrouteServer::Impl) and the call plumbing its two
// adapters share: the gRPC service (server/grpc_routing.h) and the REST routes
// (server/rest_routes.h) both authorise a request, run it inline (Quick) or on the worker pool
// (SubmitSolve, SubmitEnsemble), and leave one run-log row per request (Record, RecordRejected).
// The life cycle that builds and stops it is server/wxroute_server.cc.
#pragma once

#include <grpcpp/grpcpp.h>

#include <atomic>
#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "core/common/status.h"
#include "google/protobuf/message.h"
#include "server/data_cache.h"
#include "server/http_front.h"
#include "server/metrics.h"
#include "server/routing_service.h"
#include "server/run_log.h"
#include "server/server_config.h"
#include "server/study_service.h"
#include "server/worker_pool.h"
#include "server/wxroute_server.h"
#include "store/study_store.h"
#include "wxroute/v1/routing.grpc.pb.h"

namespace wxroute::server {

int64_t NowUnixMs();

// A study's run-log row before it runs: its route, dataset and polar, and its discretisation
// (the lattice, arc model and estimator its samples use and the grids of its ladder; left unset
// when the spec is refused). RunStudy and POST /v1/studies both start from it.
RunRecord StudyRunRecord(const v1::StudySpec& proto);

// Moves a value out of `result` into `out`, or returns its error.
template <typename T>
absl::Status Assign(StatusOr<T> result, T* out) {
  if (!result.ok()) return result.status();
  *out = std::move(*result);
  return absl::OkStatus();
}

class WxrouteServer::Impl {
 public:
  explicit Impl(ServerConfig c) : config(std::move(c)) {}

  // What every request leaves in the run log, whatever its outcome.
  struct Call {
    std::string method, transport, peer, request_json;
    int64_t received_ms = 0;
  };

  // "Bearer TOKEN"; the scheme is case-insensitive (RFC 7235), the token compared in constant
  // time.
  absl::Status Authorize(const std::string& authorization) const;

  // Rows for requests that failed authentication: at most kUnauthenticatedRowsBurst at once and
  // kUnauthenticatedRowsPerSecond on average (the run log keeps no body for them either); the
  // rest are counted in wxroute_unlogged_requests_total only.
  static constexpr double kUnauthenticatedRowsPerSecond = 10;
  static constexpr double kUnauthenticatedRowsBurst = 100;
  void RecordRejected(const Call& call, const absl::Status& s, RunRecord record = {});

  // Writes the run-log row (before the client is answered: nothing acknowledged is lost) and
  // counts the request. Returns the run id ("" if the log failed, which is logged).
  // When `log_error` is given, it receives the run log's failure (then the request must not be
  // acknowledged as done: its row is not stored).
  std::string Record(const Call& call, RunRecord record, const absl::Status& status,
                     absl::Status* log_error = nullptr);

  // Record's row for a request, and its count, without writing it.
  RunRecord RowFor(const Call& call, RunRecord record, const absl::Status& status);

  // Runs a solve on the worker pool; `reply` is called exactly once with the outcome (on a
  // worker, or at once when the queue is full or the server is stopping).
  void SubmitSolve(Call call, std::shared_ptr<v1::SolveRouteRequest> request,
                   std::shared_ptr<CancelToken> token,
                   std::function<void(absl::Status, v1::SolveRouteResponse&)> reply);

  // Runs a SolveEnsemble on the worker pool: one job prepares (checks, loads, plans), then
  // every member (and each performance solve) is a job of its own. A member job queues the
  // next one when it ends, so an ensemble takes turns with the other requests in the FIFO
  // queue; at most `workers` of its jobs are in the pool at once. No thread waits for the
  // others: the job that finishes last answers. Cancellation and deadlines reach every member
  // through the shared token; every job answers whatever it throws. `reply` is called exactly
  // once (on a worker, or at once when the queue is full or the server is stopping).
  void SubmitEnsemble(Call call, std::shared_ptr<v1::SolveEnsembleRequest> request,
                      std::shared_ptr<CancelToken> token,
                      std::function<void(absl::Status, v1::SolveEnsembleResponse&)> reply);

  // Waits for the drain bound (or until `drained`), then cancels the running solves.
  void CancelAtDrainBound();

  // Runs a quick request inline and logs it, with what `fn` put in `record` when given.
  template <typename Fn>
  absl::Status Quick(Call call, Fn fn, RunRecord* record = nullptr) {
    absl::Status s = stopping.load() ? absl::UnavailableError("the server is shutting down") : fn();
    RecordRejected(call, s, record ? std::move(*record) : RunRecord{});
    return s;
  }

  // Ready: not stopping, and the gRPC listener answers a health check over loopback (this is
  // asked over HTTP, so both transports are accepting when it answers SERVING).
  absl::Status CheckGrpcServing();

  absl::Status ListRuns(const v1::ListRunsRequest& in, v1::ListRunsResponse* out);
  absl::Status GetRun(const v1::GetRunRequest& in, v1::Run* out);

  ServerConfig config;
  std::unique_ptr<RunLog> log;
  std::unique_ptr<DataCache> cache;
  MetricsRegistry registry;
  std::unique_ptr<ServerMetrics> metrics;
  std::unique_ptr<WorkerPool> pool;
  std::unique_ptr<RoutingService> service;
  std::unique_ptr<StudyStore> studies_store;
  std::unique_ptr<StudyService> studies;
  std::unique_ptr<v1::Routing::CallbackService> grpc_service;
  std::unique_ptr<grpc::Server> grpc_server;
  int grpc_port = 0;
  HttpFront http;
  std::vector<RegisteredRoute> rest_routes;  // as RegisterRestRoutes registered them
  std::thread http_thread;
  std::shared_ptr<grpc::Channel> self_channel;  // to our own gRPC port, for /readyz
  std::mutex unauthenticated_mu;
  double unauthenticated_tokens = kUnauthenticatedRowsBurst;  // guarded by unauthenticated_mu
  double unauthenticated_at = 0;                              // guarded by unauthenticated_mu
  std::atomic<int64_t> unlogged{0};
  int http_port = 0;
  int http_listen_fd = -1;  // the listening socket, seen through the socket-options hook
  std::atomic<bool> stopping{false};
  std::mutex running_mu;
  std::set<CancelToken*> running;  // guarded by running_mu
  std::condition_variable drained_cv;
  bool drained = false;  // guarded by running_mu: the pool has drained
  std::atomic<bool> drain_expired{false};
  std::mutex done_mu;
  std::condition_variable done_cv;
  bool done = false;
  std::once_flag shutdown_once;

 private:
  struct EnsembleState;  // one SolveEnsemble's plan, progress and answer (server_calls.cc)

  // The one way a pooled request is answered (server_calls.cc).
  template <typename Response>
  std::function<void(absl::Status, RunRecord)> Answerer(
      const Call& call, std::function<void(absl::Status, Response&)> reply,
      std::shared_ptr<Response> response);
  void SubmitOrRefuse(WorkerPool::Job job,
                      const std::function<void(absl::Status, RunRecord)>& answer);
  absl::Status WhyStopped(absl::Status s, const CancelToken& token, const char* what) const;
  WorkerPool::Job EnsembleJob(std::shared_ptr<EnsembleState> state);
  void EnsembleStep(const std::shared_ptr<EnsembleState>& state);
  void EndChain(const std::shared_ptr<EnsembleState>& state);
  // `fn` with anything it throws turned into a status, so that a job always answers.
  template <typename Fn>
  absl::Status Guarded(const char* what, Fn fn);
  // RoutingService::SolveRoute with anything it throws turned into a status, so that a job
  // always answers (the pool would swallow the exception and leave the caller waiting).
  absl::Status SolveGuarded(const v1::SolveRouteRequest& request, CancelToken* token,
                            v1::SolveRouteResponse* response, RunRecord* record);
  // The tokens of the running solves, so that Shutdown can stop them at the drain bound. A
  // solve that starts after that is stopped at once.
  void RegisterRunning(CancelToken* token);
  void UnregisterRunning(CancelToken* token);
};

}  // namespace wxroute::server
