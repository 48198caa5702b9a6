// The server's worker pool: admission control, FIFO order, draining and dropping on Shutdown.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <latch>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <vector>

#include "gtest/gtest.h"
#include "server/worker_pool.h"
#include "tests/wait_until.h"

namespace wxroute::server {
namespace {

using std::chrono::milliseconds;
using Clock = std::chrono::steady_clock;

// Polls `done` every millisecond for up to 10 s.
template <typename F>
bool WaitFor(F done) {
  return testing_support::WaitUntil(done, std::chrono::seconds(10), milliseconds(1));
}

TEST(WorkerPool, BurstAdmitsExactlyWorkersPlusQueueAndRejectsTheRestAtOnce) {
  constexpr int kWorkers = 2;
  constexpr size_t kQueue = 4;
  constexpr int kThreads = 8;
  constexpr int kPerThread = 4;
  constexpr int kJobs = kThreads * kPerThread;
  WorkerPool pool(kWorkers, kQueue);

  std::latch start(kThreads);
  std::latch release(1);
  std::vector<std::atomic<int>> runs(kJobs);
  std::vector<char> accepted(kJobs, 0);

  std::vector<std::thread> submitters;
  for (int t = 0; t < kThreads; ++t) {
    submitters.emplace_back([&, t] {
      start.arrive_and_wait();
      for (int k = 0; k < kPerThread; ++k) {
        const int id = t * kPerThread + k;
        accepted[id] = pool.TrySubmit([&runs, &release, id] {  // each thread its own elements
          runs[id].fetch_add(1);
          release.wait();
        });
      }
    });
  }
  for (std::thread& t : submitters) t.join();

  // While the jobs are blocked: exactly 2 running + 4 queued were accepted.
  const int n_accepted = static_cast<int>(std::count(accepted.begin(), accepted.end(), 1));
  EXPECT_EQ(n_accepted, kWorkers + static_cast<int>(kQueue));
  ASSERT_TRUE(WaitFor([&] { return pool.busy_workers() == kWorkers; }));
  EXPECT_EQ(pool.queue_depth(), kQueue);
  EXPECT_FALSE(pool.TrySubmit([] {}));  // still full

  // Rejections do not wait for the blocked jobs: if they did, this test could not get here (the
  // jobs are released only after every submission returned). How long a rejection takes is a
  // figure of bench/serve_bench, not a check.
  release.count_down();
  EXPECT_EQ(pool.Shutdown(std::chrono::seconds(30)), 0u);
  for (int id = 0; id < kJobs; ++id) {
    EXPECT_EQ(runs[id].load(), accepted[id] ? 1 : 0) << "job " << id;
  }
}

TEST(WorkerPool, RunsJobsInSubmissionOrder) {
  WorkerPool pool(1, 16);
  std::latch gate(1);
  std::mutex mu;
  std::vector<int> order;
  ASSERT_TRUE(pool.TrySubmit([&] { gate.wait(); }));
  for (int i = 0; i < 10; ++i) {
    ASSERT_TRUE(pool.TrySubmit([&, i] {
      std::lock_guard<std::mutex> lock(mu);
      order.push_back(i);
    }));
  }
  gate.count_down();
  EXPECT_EQ(pool.Shutdown(std::chrono::seconds(30)), 0u);
  EXPECT_EQ(order, (std::vector<int>{0, 1, 2, 3, 4, 5, 6, 7, 8, 9}));
}

TEST(WorkerPool, ShutdownDrainsQueuedAndRunningJobs) {
  WorkerPool pool(2, 8);
  std::atomic<int> done{0};
  std::atomic<int> dropped{0};
  for (int i = 0; i < 10; ++i) {
    ASSERT_TRUE(pool.TrySubmit(WorkerPool::Job{[&] {
                                                 std::this_thread::sleep_for(milliseconds(5));
                                                 done.fetch_add(1);
                                               },
                                               [&] { dropped.fetch_add(1); }}));
  }
  EXPECT_EQ(pool.Shutdown(std::chrono::seconds(30)), 0u);
  EXPECT_EQ(done.load(), 10);
  EXPECT_EQ(dropped.load(), 0);
  EXPECT_EQ(pool.queue_depth(), 0u);
  EXPECT_EQ(pool.busy_workers(), 0);
  EXPECT_FALSE(pool.TrySubmit([] {}));                    // no longer accepting
  EXPECT_EQ(pool.Shutdown(std::chrono::seconds(1)), 0u);  // idempotent
}

TEST(WorkerPool, ShutdownWithAShortBoundDropsQueuedJobsCallingOnDropOnce) {
  WorkerPool pool(1, 4);
  std::atomic<bool> first_started{false};
  std::atomic<int> first_runs{0};
  ASSERT_TRUE(pool.TrySubmit([&] {
    first_started = true;
    std::this_thread::sleep_for(milliseconds(300));
    first_runs.fetch_add(1);
  }));
  ASSERT_TRUE(WaitFor([&] { return first_started.load(); }));
  std::vector<std::atomic<int>> runs(4), drops(4);
  for (int i = 0; i < 4; ++i) {
    ASSERT_TRUE(pool.TrySubmit(WorkerPool::Job{[&runs, i] { runs[i].fetch_add(1); },
                                               [&drops, i] { drops[i].fetch_add(1); }}));
  }
  EXPECT_FALSE(pool.TrySubmit([] {}));
  EXPECT_EQ(pool.Shutdown(milliseconds(20)), 4u);
  EXPECT_EQ(first_runs.load(), 1);  // the running job was not abandoned
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(runs[i].load(), 0) << i;
    EXPECT_EQ(drops[i].load(), 1) << i;
  }
}

TEST(WorkerPool, NoJobRunsAfterShutdownReturns) {
  constexpr int kJobs = 40;
  WorkerPool pool(2, kJobs);
  std::atomic<bool> returned{false};
  std::atomic<int> ran{0}, dropped{0}, late{0};
  for (int i = 0; i < kJobs; ++i) {
    ASSERT_TRUE(pool.TrySubmit(WorkerPool::Job{[&] {
                                                 if (returned) late.fetch_add(1);
                                                 std::this_thread::sleep_for(milliseconds(2));
                                                 ran.fetch_add(1);
                                                 if (returned) late.fetch_add(1);
                                               },
                                               [&] { dropped.fetch_add(1); }}));
  }
  const size_t n_dropped = pool.Shutdown(milliseconds(5));
  returned = true;
  const int ran_at_return = ran.load();
  std::this_thread::sleep_for(milliseconds(50));
  EXPECT_EQ(ran.load(), ran_at_return);
  EXPECT_EQ(late.load(), 0);
  EXPECT_EQ(static_cast<int>(n_dropped), dropped.load());
  EXPECT_EQ(ran.load() + dropped.load(), kJobs);
  EXPECT_GT(dropped.load(), 0);  // 40 jobs of 2 ms on 2 workers do not fit in 5 ms
}

TEST(WorkerPool, DestructorDropsQueuedJobs) {
  std::atomic<int> ran{0}, dropped{0};
  std::latch gate(1);
  std::thread releaser;
  {
    WorkerPool pool(1, 3);
    ASSERT_TRUE(pool.TrySubmit([&] { gate.wait(); }));
    for (int i = 0; i < 3; ++i) {
      ASSERT_TRUE(pool.TrySubmit(
          WorkerPool::Job{[&] { ran.fetch_add(1); }, [&] { dropped.fetch_add(1); }}));
    }
    releaser = std::thread([&] {
      std::this_thread::sleep_for(milliseconds(50));
      gate.count_down();
    });
  }  // ~WorkerPool: Shutdown(0): drops the 3 queued jobs, waits for the running one
  releaser.join();
  EXPECT_EQ(ran.load(), 0);
  EXPECT_EQ(dropped.load(), 3);
}

TEST(WorkerPool, AJobThatThrowsDoesNotKillItsWorker) {
  WorkerPool pool(1, 4);
  std::atomic<int> after{0};
  ASSERT_TRUE(pool.TrySubmit([] { throw std::runtime_error("boom"); }));
  ASSERT_TRUE(pool.TrySubmit([&] { after.fetch_add(1); }));
  EXPECT_EQ(pool.Shutdown(std::chrono::seconds(30)), 0u);
  EXPECT_EQ(after.load(), 1);
}

TEST(WorkerPool, ZeroQueueAcceptsOnlyWhenAWorkerIsFreeAndEmptyJobsAreRefused) {
  WorkerPool pool(1, 0);
  EXPECT_EQ(pool.workers(), 1);
  EXPECT_FALSE(pool.TrySubmit(std::function<void()>()));
  EXPECT_FALSE(pool.TrySubmit(WorkerPool::Job{nullptr, [] {}}));
  std::latch gate(1);
  ASSERT_TRUE(pool.TrySubmit([&] { gate.wait(); }));
  EXPECT_FALSE(pool.TrySubmit([] {}));
  gate.count_down();
  ASSERT_TRUE(WaitFor([&] { return pool.busy_workers() == 0 && pool.queue_depth() == 0; }));
  EXPECT_TRUE(pool.TrySubmit([] {}));
  EXPECT_EQ(pool.Shutdown(std::chrono::seconds(30)), 0u);
}

}  // namespace
}  // namespace wxroute::server
