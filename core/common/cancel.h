// A cancellation token passed down into long solves. The owner (a CLI signal handler, a gRPC
// deadline or client cancel, an HTTP timeout) calls Cancel(); the solver checks it every rank.
#pragma once

#include <atomic>
#include <chrono>

namespace wxroute {

class CancelToken {
 public:
  CancelToken() = default;
  CancelToken(const CancelToken&) = delete;
  CancelToken& operator=(const CancelToken&) = delete;

  void Cancel() { cancelled_.store(true, std::memory_order_relaxed); }
  // A deadline after which the token counts as cancelled.
  void SetDeadline(std::chrono::steady_clock::time_point deadline) {
    deadline_ns_.store(deadline.time_since_epoch().count(), std::memory_order_relaxed);
  }
  // True when a deadline was set and has passed (as opposed to an explicit Cancel()).
  bool DeadlinePassed() const {
    const auto d = deadline_ns_.load(std::memory_order_relaxed);
    return d != 0 && std::chrono::steady_clock::now().time_since_epoch().count() >= d;
  }
  bool IsCancelled() const {
    if (cancelled_.load(std::memory_order_relaxed)) return true;
    const auto d = deadline_ns_.load(std::memory_order_relaxed);
    return d != 0 && std::chrono::steady_clock::now().time_since_epoch().count() >= d;
  }

 private:
  std::atomic<bool> cancelled_{false};
  std::atomic<std::chrono::steady_clock::rep> deadline_ns_{0};
};

}  // namespace wxroute
