// The one study runner: the server's runs (RunStudy shards and background chunks) and the CLI's
// (`wxroute study --local` and over servers) all go through RunStudyPlan. It owns what they
// share: the plan of what is to do (departures replayed from a store first, then the rest),
// first failure wins, cancellation passed down to the solves, progress accounting (refinements
// beyond the ladder add to the total) and results handed to a sink, one at a time. Where a
// departure is solved is an executor's business: threads in this process (here), the server's
// worker pool (server/study_pool_executor.h), RunStudy shards on other servers
// (client/study_remote.h). No network, protobuf or SQL here.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <set>
#include <vector>

#include "core/common/cancel.h"
#include "core/common/status.h"
#include "core/study/study.h"

namespace wxroute {

// How far a run is. `done` and `total` count solves (grids), `departures_*` departures; rate is
// the solves this run solved per second since it started solving (stored ones excluded).
struct StudyRunProgress {
  int64_t done = 0;
  int64_t total = 0;
  int64_t departures_done = 0;
  int64_t departures_total = 0;
  double rate_per_second = 0;
  double eta_seconds = 0;
};

// What a run is to do.
struct StudyRunPlan {
  // Departures complete in the store: their samples are replayed to the sink first (in this
  // order), never solved again.
  std::vector<int32_t> stored;
  std::vector<int32_t> todo;  // departures to solve, in this order
  size_t ladder_size = 0;     // the spec's ladder: a failed sample counts as that many solves
  int64_t planned_per_departure = 0;  // samples x ladder: solves beyond it add to the total
  StudyRunProgress start;             // the progress before anything is replayed or solved
};

// The plan of solving `departures` (sorted, without repeats) of `spec` given the departures
// `complete` in a store: those are replayed, the others solved; totals are departures x samples
// x ladder, and nothing is done yet.
StudyRunPlan PlanStudyRun(const StudySpec& spec, const std::vector<int32_t>& departures,
                          const std::set<int32_t>& complete);

// Where departures are solved. Run solves `departures`, handing each outcome to `done` as it
// finishes (from any thread: the runner serialises), starts no departure once `cancel` is
// set, passes `cancel` down to the solves, and returns once every departure it started has
// reported. A departure that was not started is simply not reported.
class StudyExecutor {
 public:
  using Done = std::function<void(int32_t departure, StatusOr<std::vector<StudySample>> samples)>;
  virtual ~StudyExecutor() = default;
  virtual void Run(const std::vector<int32_t>& departures, const CancelToken& cancel,
                   const Done& done) = 0;
};

// Where results go. The runner calls it from one thread at a time, in this order: LoadStored
// once, Replayed for each stored departure, Started, then Put and Solved for each solved one.
class StudyRunSink {
 public:
  virtual ~StudyRunSink() = default;
  // The samples of the plan's stored departures, by departure (those missing replay nothing).
  virtual StatusOr<std::map<int32_t, std::vector<StudySample>>> LoadStored(
      const std::vector<int32_t>& /*stored*/) {
    return std::map<int32_t, std::vector<StudySample>>{};
  }
  // A stored departure, counted in `progress`. False: the receiver is gone (the run stops).
  virtual bool Replayed(int32_t /*departure*/, const std::vector<StudySample>& /*samples*/,
                        const StudyRunProgress& /*progress*/) {
    return true;
  }
  // The replay is over and solving starts. False: the receiver is gone.
  virtual bool Started(const StudyRunProgress& /*progress*/) { return true; }
  // Stores a solved departure before it is counted: true when it counts as newly done. An error
  // is the run's failure (when it is the first).
  virtual StatusOr<bool> Put(int32_t departure, const std::vector<StudySample>& samples) = 0;
  // A stored departure, counted in `progress` (`counted`: what Put said). False: the receiver
  // is gone.
  virtual bool Solved(int32_t /*departure*/, const std::vector<StudySample>& /*samples*/,
                      bool /*counted*/, const StudyRunProgress& /*progress*/) {
    return true;
  }
};

struct StudyRunOutcome {
  // The first failure: a departure's error (Cancelled ones while the run is being cancelled are
  // not failures), a LoadStored or Put error. Nothing reported after it is put.
  Status failure;
  // Every departure of the plan replayed or solved, and the run never cancelled.
  bool complete = false;
  StudyRunProgress progress;  // the last
};

// Runs `plan`: replays the stored departures, then solves the rest on `executor`, handing each
// to `sink`. Stops (cancelling the solves in flight) at the first failure, when a sink call says
// the receiver is gone, or when any of `cancels` (null entries ignored) is cancelled.
StudyRunOutcome RunStudyPlan(const StudyRunPlan& plan, StudyExecutor& executor, StudyRunSink& sink,
                             const std::vector<const CancelToken*>& cancels = {});

// Solves one departure, passing `cancel` down.
using StudyDepartureSolver =
    std::function<StatusOr<std::vector<StudySample>>(int32_t departure, const CancelToken& cancel)>;

// SolveStudyDeparture of `spec` in `context` (both must outlive the solver's use).
StudyDepartureSolver SolveDepartureIn(const StudySpec& spec, const StudyContext& context);

// Departures on `threads` threads of this process, each taking the next departure in order.
class StudyThreadsExecutor : public StudyExecutor {
 public:
  StudyThreadsExecutor(int threads, StudyDepartureSolver solve);
  void Run(const std::vector<int32_t>& departures, const CancelToken& cancel,
           const Done& done) override;

 private:
  int threads_;
  StudyDepartureSolver solve_;
};

}  // namespace wxroute
