#include "core/study/study_runner.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>
#include <utility>

namespace wxroute {
namespace {

using Clock = std::chrono::steady_clock;

// How often a caller's cancel is passed on to the run's own token (the solves check that one).
constexpr auto kCancelPollEvery = std::chrono::milliseconds(20);

// One run's state; every member but `token` is guarded by `mu`.
class Run {
 public:
  Run(const StudyRunPlan& plan, StudyRunSink& sink) : plan_(plan), sink_(sink) {
    progress_ = plan.start;
  }

  CancelToken& token() { return token_; }

  // The stored departures, counted and handed on. False when they could not be loaded.
  bool Replay() {
    std::lock_guard lock(mu_);
    if (!plan_.stored.empty()) {
      auto samples = sink_.LoadStored(plan_.stored);
      if (!samples.ok()) {
        failure_ = samples.status();
        return false;
      }
      for (int32_t d : plan_.stored) {
        const std::vector<StudySample>& list = (*samples)[d];
        Count(list);
        if (!sink_.Replayed(d, list, progress_)) token_.Cancel();
      }
    }
    if (!sink_.Started(progress_)) token_.Cancel();
    started_ = Clock::now();
    return true;
  }

  // One departure's outcome from the executor.
  void Done(int32_t d, StatusOr<std::vector<StudySample>> result) {
    std::lock_guard lock(mu_);
    if (!failure_.ok()) return;  // first failure wins: nothing after it is put
    if (!result.ok()) {
      // A solve stopped by this run's own cancel is not a failure; any other error is.
      if (absl::IsCancelled(result.status()) && token_.IsCancelled()) return;
      failure_ = result.status();
      token_.Cancel();
      return;
    }
    if (!finished_.insert(d).second) return;  // reported twice: the first one stands
    StatusOr<bool> counted = sink_.Put(d, *result);
    if (!counted.ok()) {
      failure_ = counted.status();
      token_.Cancel();
      return;
    }
    if (*counted) {
      solved_now_ += Count(*result);
      const double seconds = std::chrono::duration<double>(Clock::now() - started_).count();
      if (seconds > 0) {
        progress_.rate_per_second = double(solved_now_) / seconds;
        progress_.eta_seconds =
            double(progress_.total - progress_.done) / std::max(1e-9, progress_.rate_per_second);
      }
    }
    if (!sink_.Solved(d, *result, *counted, progress_)) token_.Cancel();
  }

  StudyRunOutcome Outcome() {
    std::lock_guard lock(mu_);
    StudyRunOutcome out;
    out.failure = failure_;
    out.complete = failure_.ok() && !token_.IsCancelled() && AllSolved();
    if (out.complete) progress_.eta_seconds = 0;
    out.progress = progress_;
    return out;
  }

 private:
  // A departure done: its solves (refinements beyond the ladder add to the total).
  int64_t Count(const std::vector<StudySample>& samples) {
    const int64_t n = AttemptedSolves(samples, plan_.ladder_size);
    progress_.done += n;
    progress_.total += std::max<int64_t>(0, n - plan_.planned_per_departure);
    progress_.departures_done += 1;
    return n;
  }
  bool AllSolved() const {
    for (int32_t d : plan_.todo) {
      if (!finished_.count(d)) return false;
    }
    return true;
  }

  const StudyRunPlan& plan_;
  StudyRunSink& sink_;
  CancelToken token_;
  std::mutex mu_;
  Status failure_ = absl::OkStatus();
  StudyRunProgress progress_;
  std::set<int32_t> finished_;
  Clock::time_point started_ = Clock::now();
  int64_t solved_now_ = 0;
};

bool AnyCancelled(const std::vector<const CancelToken*>& tokens) {
  for (const CancelToken* t : tokens) {
    if (t != nullptr && t->IsCancelled()) return true;
  }
  return false;
}

// Passes the `parents`' cancel on to `child` until destroyed.
class CancelRelay {
 public:
  CancelRelay(const std::vector<const CancelToken*>& parents, CancelToken* child) {
    if (AnyCancelled(parents)) child->Cancel();
    if (std::all_of(parents.begin(), parents.end(), [](const CancelToken* t) { return !t; })) {
      return;
    }
    thread_ = std::thread([this, parents, child] {
      std::unique_lock lock(mu_);
      while (!stop_) {
        if (AnyCancelled(parents)) child->Cancel();
        cv_.wait_for(lock, kCancelPollEvery);
      }
    });
  }
  ~CancelRelay() {
    if (!thread_.joinable()) return;
    {
      std::lock_guard lock(mu_);
      stop_ = true;
    }
    cv_.notify_all();
    thread_.join();
  }
  CancelRelay(const CancelRelay&) = delete;
  CancelRelay& operator=(const CancelRelay&) = delete;

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  bool stop_ = false;
  std::thread thread_;
};

}  // namespace

StudyRunPlan PlanStudyRun(const StudySpec& spec, const std::vector<int32_t>& departures,
                          const std::set<int32_t>& complete) {
  StudyRunPlan plan;
  plan.ladder_size = spec.ladder_nm.size();
  plan.planned_per_departure = SamplesPerDeparture(spec) * int64_t(spec.ladder_nm.size());
  for (int32_t d : departures) (complete.count(d) ? plan.stored : plan.todo).push_back(d);
  plan.start.total = int64_t(departures.size()) * plan.planned_per_departure;
  plan.start.departures_total = int64_t(departures.size());
  return plan;
}

StudyRunOutcome RunStudyPlan(const StudyRunPlan& plan, StudyExecutor& executor, StudyRunSink& sink,
                             const std::vector<const CancelToken*>& cancels) {
  Run run(plan, sink);
  CancelRelay relay(cancels, &run.token());
  if (run.Replay() && !plan.todo.empty() && !run.token().IsCancelled()) {
    executor.Run(plan.todo, run.token(),
                 [&run](int32_t d, StatusOr<std::vector<StudySample>> samples) {
                   run.Done(d, std::move(samples));
                 });
  }
  return run.Outcome();
}

StudyDepartureSolver SolveDepartureIn(const StudySpec& spec, const StudyContext& context) {
  return [&spec, &context](int32_t departure, const CancelToken& cancel) {
    return SolveStudyDeparture(spec, departure, context, &cancel);
  };
}

StudyThreadsExecutor::StudyThreadsExecutor(int threads, StudyDepartureSolver solve)
    : threads_(std::max(1, threads)), solve_(std::move(solve)) {}

void StudyThreadsExecutor::Run(const std::vector<int32_t>& departures, const CancelToken& cancel,
                               const Done& done) {
  std::atomic<size_t> next{0};
  auto work = [&] {
    while (!cancel.IsCancelled()) {
      const size_t i = next.fetch_add(1);
      if (i >= departures.size()) return;
      done(departures[i], solve_(departures[i], cancel));
    }
  };
  std::vector<std::thread> pool;
  for (int t = 0; t < threads_; ++t) pool.emplace_back(work);
  for (std::thread& t : pool) t.join();
}

}  // namespace wxroute
