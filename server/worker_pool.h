// A fixed pool of worker threads fed by a bounded FIFO queue: the server's admission control.
//
// At most `workers + queue_capacity` jobs are in the pool at once (running or waiting). A job
// offered beyond that is refused at once by TrySubmit (the caller answers RESOURCE_EXHAUSTED /
// HTTP 429), never blocked on. Jobs run in submission order. Every accepted job either runs
// exactly once or, if Shutdown's drain bound runs out before it started, is dropped: its
// `on_drop` is called exactly once instead, so a waiting request can still be answered and
// logged.
//
// A running job cannot be pre-empted: Shutdown waits for it. Long jobs (solves) should carry a
// CancelToken (core/common/cancel.h) that the owner cancels when the drain bound is near.
//
// Thread safety: every member function may be called from any thread, except that Shutdown
// (and the destructor) must not be called from inside a job (it joins the workers).
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace wxroute::server {

class WorkerPool {
 public:
  struct Job {
    std::function<void()> run;      // required
    std::function<void()> on_drop;  // optional: called instead of run if the job is dropped
  };

  // Starts `workers` threads (at least 1) with room for `queue_capacity` waiting jobs (may be
  // 0: then a job is accepted only when a worker is free).
  WorkerPool(int workers, size_t queue_capacity);
  // Shutdown(0 ms) if Shutdown was not called: queued jobs are dropped, running ones finish.
  ~WorkerPool();

  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  // Queues `job` if the pool has room and is not shutting down; returns false at once
  // otherwise (the job is then destroyed without being run or dropped). A job without `run`
  // is refused. Never blocks on running jobs. An exception thrown by a job is logged and
  // swallowed (the worker lives on).
  bool TrySubmit(Job job);
  // The same for a job without an on_drop.
  bool TrySubmit(std::function<void()> run);

  // Stops accepting jobs, waits up to `drain_bound` for the queued and running jobs to finish,
  // then drops the jobs still queued (calling their on_drop, in queue order, on this thread),
  // waits for the running jobs and joins the workers. No job runs after it returns. Returns
  // the number of jobs dropped. Later calls return 0 at once.
  size_t Shutdown(std::chrono::milliseconds drain_bound);

  // Jobs accepted and not yet started (a snapshot). May briefly exceed queue_capacity() by the
  // number of idle workers that are still waking up to take a job.
  size_t queue_depth() const;
  // Workers running a job now (a snapshot).
  int busy_workers() const;
  int workers() const { return static_cast<int>(threads_.size()); }
  size_t queue_capacity() const { return queue_capacity_; }

 private:
  void WorkerLoop();

  const size_t queue_capacity_;
  std::vector<std::thread> threads_;

  mutable std::mutex mu_;
  std::condition_variable work_cv_;  // a job was queued, or stop_
  std::condition_variable idle_cv_;  // a job finished (for Shutdown's drain)
  std::deque<Job> queue_;
  int busy_ = 0;
  bool accepting_ = true;
  bool stop_ = false;

  std::mutex shutdown_mu_;  // serialises Shutdown calls
  bool shut_down_ = false;  // guarded by shutdown_mu_
};

}  // namespace wxroute::server
