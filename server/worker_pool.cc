#include "server/worker_pool.h"

#include <algorithm>
#include <exception>
#include <utility>

#include "spdlog/spdlog.h"

namespace wxroute::server {
namespace {

// Runs `fn`, logging and swallowing anything it throws: a job must not take its worker down.
void RunGuarded(const std::function<void()>& fn, const char* what) {
  try {
    fn();
  } catch (const std::exception& e) {
    spdlog::error("worker pool: a job's {} threw: {}", what, e.what());
  } catch (...) {
    spdlog::error("worker pool: a job's {} threw a non-standard exception", what);
  }
}

}  // namespace

WorkerPool::WorkerPool(int workers, size_t queue_capacity) : queue_capacity_(queue_capacity) {
  const int n = std::max(1, workers);
  threads_.reserve(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) threads_.emplace_back([this] { WorkerLoop(); });
}

WorkerPool::~WorkerPool() { Shutdown(std::chrono::milliseconds(0)); }

bool WorkerPool::TrySubmit(Job job) {
  if (!job.run) return false;
  {
    std::lock_guard<std::mutex> lock(mu_);
    // Jobs in the pool (running + queued) are bounded by workers + capacity. Counting the
    // running ones rather than bounding the queue alone means a burst that arrives before the
    // idle workers have taken their first jobs is admitted exactly as a slow trickle would be.
    if (!accepting_ ||
        queue_.size() + static_cast<size_t>(busy_) >= threads_.size() + queue_capacity_) {
      return false;
    }
    queue_.push_back(std::move(job));
  }
  work_cv_.notify_one();
  return true;
}

bool WorkerPool::TrySubmit(std::function<void()> run) {
  return TrySubmit(Job{std::move(run), nullptr});
}

void WorkerPool::WorkerLoop() {
  std::unique_lock<std::mutex> lock(mu_);
  for (;;) {
    work_cv_.wait(lock, [this] { return stop_ || !queue_.empty(); });
    if (stop_) return;  // Shutdown empties the queue before it sets stop_
    Job job = std::move(queue_.front());
    queue_.pop_front();
    ++busy_;
    lock.unlock();
    RunGuarded(job.run, "run");
    job = Job{};  // destroy the job's captures outside the lock
    lock.lock();
    --busy_;
    idle_cv_.notify_all();
  }
}

size_t WorkerPool::Shutdown(std::chrono::milliseconds drain_bound) {
  std::lock_guard<std::mutex> once(shutdown_mu_);
  if (shut_down_) return 0;
  shut_down_ = true;

  std::deque<Job> dropped;
  {
    std::unique_lock<std::mutex> lock(mu_);
    accepting_ = false;
    // Saturate the bound so that a huge one cannot overflow the clock.
    const auto bound = std::clamp(drain_bound, std::chrono::milliseconds(0),
                                  std::chrono::milliseconds(std::chrono::hours(24 * 365)));
    idle_cv_.wait_until(lock, std::chrono::steady_clock::now() + bound,
                        [this] { return queue_.empty() && busy_ == 0; });
    dropped.swap(queue_);
    stop_ = true;
  }
  work_cv_.notify_all();
  for (const Job& job : dropped) {
    if (job.on_drop) RunGuarded(job.on_drop, "on_drop");
  }
  for (std::thread& t : threads_) t.join();
  return dropped.size();
}

size_t WorkerPool::queue_depth() const {
  std::lock_guard<std::mutex> lock(mu_);
  return queue_.size();
}

int WorkerPool::busy_workers() const {
  std::lock_guard<std::mutex> lock(mu_);
  return busy_;
}

}  // namespace wxroute::server
