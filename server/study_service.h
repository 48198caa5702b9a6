// Studies on the server: runs a study's departures on the worker pool (stored results are
// streamed from the store, never solved again), keeps background runs (REST POST /v1/studies,
// RunStudy without departures) that resume after a restart, and answers the study queries,
// statistics and figures. Both transports call it.
#pragma once

#include <atomic>
#include <condition_variable>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "absl/status/status.h"
#include "core/common/cancel.h"
#include "core/study/study.h"
#include "core/study/study_ensemble.h"
#include "core/study/study_runner.h"
#include "core/study/study_stats.h"
#include "server/routing_service.h"
#include "server/worker_pool.h"
#include "store/study_store.h"
#include "wxroute/v1/routing.pb.h"

namespace wxroute::server {

using store::StudyChunk;
using store::StudyRow;
using store::StudyStore;

class StudyService {
 public:
  // Called with each event; returns false when the receiver is gone (the run then stops, unless
  // it is a background run, which goes on without it).
  using Sink = std::function<bool(const v1::StudyEvent&)>;

  // Background studies are run in chunks of departures claimed under leases of `lease_ms` in the
  // store (docs/storage.md, "Studies across replicas"), so that any replica on the same store
  // takes over the chunks of one that died.
  static constexpr int64_t kDefaultLeaseMs = 30'000;
  StudyService(RoutingService* routing, StudyStore* store, WorkerPool* pool, int workers,
               StudyLimits limits, int64_t lease_ms = kDefaultLeaseMs);
  ~StudyService();

  // Validates a spec (InvalidArgument naming the field) into its normalised core form and id.
  StatusOr<StudySpec> ParseSpec(const v1::StudySpec& spec) const;

  // Solves `departures` of the study (empty: all of them), at most `workers` at a time, storing
  // each departure's samples before sending them; stored departures are sent first, from the
  // store. Ends with a progress event in state done (or cancelled). Errors: InvalidArgument for
  // a bad spec or departure index, NotFound for an unknown dataset or polar, Cancelled,
  // Unavailable when the server stops.
  absl::Status RunShard(const v1::RunStudyRequest& request, const CancelToken* cancel,
                        const Sink& sink);

  // Creates the study (or finds it: the id is the spec's hash) and runs it in the background
  // unless it is already running or done. Returns it with its progress.
  StatusOr<v1::Study> Start(const v1::StudySpec& spec);
  // Start, then follows the background run until it ends or `cancel` (the run goes on).
  absl::Status Follow(const v1::RunStudyRequest& request, const CancelToken* cancel,
                      const Sink& sink);
  StatusOr<v1::Study> Cancel(const std::string& id);

  // `view` "" or "full" (per-departure statistics too).
  StatusOr<v1::Study> Get(const std::string& id, const std::string& view);
  absl::Status List(v1::ListStudiesResponse* out);
  absl::Status ListResults(const v1::ListStudyResultsRequest& request,
                           v1::ListStudyResultsResponse* out);
  // A figure as SVG ("svg") or the numbers behind it ("csv"); also "results", "departures",
  // "factors" and "summary" as CSV. NotFound for an unknown name.
  StatusOr<std::string> Figure(const std::string& id, const std::string& name,
                               const std::string& ext);

  // Restarts the background studies that were queued or running when the server stopped, then
  // polls the store (every half lease) for running studies with a chunk to take: unclaimed, or
  // whose replica stopped renewing its lease.
  void ResumeAll();
  // Stops every run (stored results stay; background studies keep state "running" and resume
  // at the next start) and joins the threads. Idempotent.
  void Shutdown();

  // Departures solved and departures sent from the store, and grid solves, since start.
  int64_t departures_solved() const { return departures_solved_.load(); }
  int64_t departures_from_store() const { return departures_from_store_.load(); }
  int64_t solves() const { return solves_.load(); }

  // Runs `fn` on a thread the service joins at Shutdown.
  void Spawn(std::function<void()> fn);

 private:
  struct Background;
  struct Loaded {
    StudySpec spec;
    StudyRow row;
  };
  StatusOr<Loaded> Load(const std::string& id) const;
  // A study's stored samples and their statistics, computed once per change of the store
  // (StudyRow::updated_unix_ms moves with every stored departure): the study page's GetStudy
  // and its figure requests share one computation.
  struct Computed {
    int64_t updated_unix_ms = 0;
    std::vector<StudySample> samples;
    StudyStatistics stats;
    EnsembleStudyStatistics ensemble;  // an ensemble study's
  };
  // An ensemble study's weather, one per spec.members entry; empty for a deterministic study.
  StatusOr<std::vector<std::shared_ptr<const WeatherSource>>> MemberWeather(
      const StudySpec& spec) const;
  StatusOr<std::shared_ptr<const Computed>> Results(const std::string& id, const Loaded& loaded);
  // Stores the study's row unless it exists.
  Status Create(const StudySpec& spec, const std::string& id, const std::string& origin,
                const std::string& state);
  // Where a run's departures go (the store, then the receiver).
  class StreamSink;
  // What the solves of a run share (the polar, the weather, an ensemble's members), with the
  // dataset version recorded in the store: SolveStudyDeparture on them.
  StatusOr<StudyDepartureSolver> DepartureSolver(const StudySpec& spec, const std::string& id);
  // Runs `departures` (empty: all) on the pool (core/study/study_runner.h): stored ones
  // replayed first, then the rest solved; the events go to `sink`.
  absl::Status Execute(const StudySpec& spec, const std::string& id,
                       std::vector<int32_t> departures, bool progress_only,
                       const CancelToken* cancel, const Sink& sink);
  // A background run's events to its followers, progress from the store.
  class Fanout;
  void StartBackground(const StudySpec& spec, const std::string& id);
  // Runs one claimed chunk, renewing its lease; Cancelled when the lease is lost or the study is
  // no longer running in the store.
  absl::Status RunChunk(const StudySpec& spec, const std::string& id, const StudyChunk& chunk,
                        Background* bg, const Sink& sink);
  // The study's progress from the store (every replica's results).
  v1::StudyProgress StoredProgress(const StudySpec& spec, const StudyRow& row);
  void Poll();
  void FillStudy(const StudySpec& spec, const StudyRow& row, v1::Study* out);

  RoutingService* routing_;
  StudyStore* store_;
  WorkerPool* pool_;
  int workers_;
  StudyLimits limits_;
  int64_t lease_ms_;
  std::string owner_;  // this replica's name on its leases: host, pid and a random part

  mutable std::mutex mu_;
  std::condition_variable cv_;
  bool stopping_ = false;
  std::map<std::string, std::shared_ptr<Background>> background_;    // by study id
  std::map<std::string, std::shared_ptr<const Computed>> computed_;  // by study id, the latest
  std::vector<CancelToken*> active_;                                 // every running Execute
  std::vector<std::thread> threads_;
  std::atomic<int64_t> departures_solved_{0}, departures_from_store_{0}, solves_{0};
};

}  // namespace wxroute::server
