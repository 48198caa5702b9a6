#include "server/study_pool_executor.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <new>
#include <utility>

#include "absl/strings/str_format.h"

namespace wxroute::server {
namespace {

using Outcome = std::pair<int32_t, StatusOr<std::vector<StudySample>>>;

// Where the pool's jobs leave their outcomes for the calling thread.
struct Pipe {
  std::mutex mu;
  std::condition_variable cv;
  std::deque<Outcome> completed;

  void Push(int32_t d, StatusOr<std::vector<StudySample>> result) {
    std::lock_guard lock(mu);
    completed.emplace_back(d, std::move(result));
    cv.notify_all();
  }
};

// One departure, whatever it throws (the executor waits for every job's report).
StatusOr<std::vector<StudySample>> SolveCatching(const StudyDepartureSolver& solve, int32_t d,
                                                 const CancelToken& cancel) {
  try {
    return solve(d, cancel);
  } catch (const std::bad_alloc&) {
    return absl::ResourceExhaustedError(
        absl::StrFormat("departure %d ran out of memory; use coarser grid spacings", d));
  } catch (const std::exception& e) {
    spdlog::error("study departure {} threw: {}", d, e.what());
    return absl::InternalError(
        absl::StrFormat("departure %d failed with an internal error (logged)", d));
  }
}

}  // namespace

StudyPoolExecutor::StudyPoolExecutor(WorkerPool* pool, int workers, StudyDepartureSolver solve,
                                     std::function<bool()> stopping)
    : pool_(pool),
      workers_(std::max(1, workers)),
      solve_(std::make_shared<const StudyDepartureSolver>(std::move(solve))),
      stopping_(std::move(stopping)) {}

void StudyPoolExecutor::Run(const std::vector<int32_t>& departures, const CancelToken& cancel,
                            const Done& done) {
  auto pipe = std::make_shared<Pipe>();
  std::deque<int32_t> pending(departures.begin(), departures.end());
  int in_flight = 0;
  bool refused = false;  // the server stopped: nothing more is submitted
  while (true) {
    while (!cancel.IsCancelled() && !refused && in_flight < workers_ && !pending.empty()) {
      const int32_t d = pending.front();
      WorkerPool::Job job;
      job.run = [pipe, solve = solve_, d, token = &cancel] {
        pipe->Push(d, SolveCatching(*solve, d, *token));
      };
      job.on_drop = [pipe, d] {
        pipe->Push(d, absl::UnavailableError("the server is shutting down"));
      };
      if (!pool_->TrySubmit(std::move(job))) {
        if (stopping_()) {
          refused = true;
          done(d, absl::UnavailableError("the server is shutting down"));
        }
        break;  // the queue is full (route requests): try again after a short wait
      }
      pending.pop_front();
      ++in_flight;
    }
    if (in_flight == 0 && (pending.empty() || cancel.IsCancelled() || refused)) break;
    std::deque<Outcome> finished;
    {
      std::unique_lock lock(pipe->mu);
      pipe->cv.wait_for(lock, std::chrono::milliseconds(50),
                        [&] { return !pipe->completed.empty(); });
      finished.swap(pipe->completed);
    }
    for (auto& [d, result] : finished) {
      --in_flight;
      done(d, std::move(result));
    }
  }
}

}  // namespace wxroute::server
