// The server's study executor (core/study/study_runner.h): departures as jobs on the worker pool
// the route requests share, at most `workers` of them at a time. A job refused because the
// queue is full is offered again shortly; one refused because the server stops, or dropped at
// its shutdown, reports Unavailable.
#pragma once

#include <functional>
#include <memory>
#include <vector>

#include "core/study/study_runner.h"
#include "server/worker_pool.h"

namespace wxroute::server {

class StudyPoolExecutor : public StudyExecutor {
 public:
  // `stopping` tells whether the server is shutting down (a refused job is then final).
  StudyPoolExecutor(WorkerPool* pool, int workers, StudyDepartureSolver solve,
                    std::function<bool()> stopping);
  // Outcomes are handed to `done` on the calling thread (the stream's), never on the pool's.
  void Run(const std::vector<int32_t>& departures, const CancelToken& cancel,
           const Done& done) override;

 private:
  WorkerPool* pool_;
  int workers_;
  std::shared_ptr<const StudyDepartureSolver> solve_;
  std::function<bool()> stopping_;
};

}  // namespace wxroute::server
