// The study runner (core/study/study_runner.h): first failure wins, cancellation reaches the
// solves, progress counts refinements and failed samples, stored departures are replayed
// first, and the threads executor gives what a sequential run gives.
#include "core/study/study_runner.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <mutex>
#include <thread>

#include "core/common/time_utc.h"
#include "core/polar/polar_catalog.h"
#include "core/router/router.h"
#include "core/weather/weather_spec.h"
#include "tests/study_test_support.h"

namespace wxroute {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

using testing_support::OpenSeaSpec;

// A departure's samples without solving: `factors` samples of `grids` grids each (0: failed).
std::vector<StudySample> FakeSamples(int32_t d, int factors, int grids) {
  std::vector<StudySample> out;
  for (int f = 0; f < factors; ++f) {
    StudySample s;
    s.departure = d;
    s.factor = f;
    for (int g = 0; g < grids; ++g) s.grids.push_back({2.0 + g, true, 10.0 + d + f, 100, 1});
    if (grids == 0) s.error = "no route";
    out.push_back(std::move(s));
  }
  return out;
}

// Records every call, in order; Put fails on `fail_put_on`.
class RecordingSink : public StudyRunSink {
 public:
  StatusOr<std::map<int32_t, std::vector<StudySample>>> LoadStored(
      const std::vector<int32_t>& stored) override {
    std::map<int32_t, std::vector<StudySample>> out;
    for (int32_t d : stored) out[d] = FakeSamples(d, 3, 3);
    return out;
  }
  bool Replayed(int32_t d, const std::vector<StudySample>&, const StudyRunProgress& p) override {
    std::lock_guard lock(mu);
    replayed.push_back(d);
    last = p;
    return true;
  }
  bool Started(const StudyRunProgress& p) override {
    std::lock_guard lock(mu);
    at_start = p;
    started = true;
    return true;
  }
  StatusOr<bool> Put(int32_t d, const std::vector<StudySample>&) override {
    std::lock_guard lock(mu);
    if (d == fail_put_on) return absl::ResourceExhaustedError("the disk is full");
    put.push_back(d);
    return true;
  }
  bool Solved(int32_t, const std::vector<StudySample>&, bool, const StudyRunProgress& p) override {
    std::lock_guard lock(mu);
    EXPECT_GE(p.done, last.done);  // never backwards
    last = p;
    return put.size() < size_t(receiver_leaves_after);
  }

  std::mutex mu;
  std::vector<int32_t> replayed, put;
  StudyRunProgress at_start, last;
  bool started = false;
  int32_t fail_put_on = -1;
  int receiver_leaves_after = 1 << 30;
};

StudyRunPlan PlanOf(std::vector<int32_t> todo, size_t ladder = 3, int64_t per_departure = 9) {
  StudyRunPlan plan;
  plan.todo = std::move(todo);
  plan.ladder_size = ladder;
  plan.planned_per_departure = per_departure;
  plan.start.total = int64_t(plan.todo.size()) * per_departure;
  plan.start.departures_total = int64_t(plan.todo.size());
  return plan;
}

TEST(StudyRunner, TheFirstFailureIsReportedAndNothingAfterItIsPut) {
  std::vector<int32_t> solved;
  StudyThreadsExecutor executor(
      1, [&](int32_t d, const CancelToken&) -> StatusOr<std::vector<StudySample>> {
        solved.push_back(d);
        if (d == 3) return absl::InternalError("departure 3 broke");
        return FakeSamples(d, 3, 3);
      });
  RecordingSink sink;
  const StudyRunOutcome out = RunStudyPlan(PlanOf({0, 1, 2, 3, 4, 5, 6}), executor, sink);
  EXPECT_EQ(out.failure.code(), absl::StatusCode::kInternal);
  EXPECT_THAT(out.failure.message(), HasSubstr("departure 3"));
  EXPECT_FALSE(out.complete);
  EXPECT_THAT(sink.put, ElementsAre(0, 1, 2));
  EXPECT_THAT(solved, ElementsAre(0, 1, 2, 3));  // nothing started after the failure
  EXPECT_EQ(out.progress.departures_done, 3);
  EXPECT_EQ(out.progress.done, 27);
}

TEST(StudyRunner, AStoreFailureStopsTheRunAndIsItsResult) {
  StudyThreadsExecutor executor(1, [](int32_t d, const CancelToken&) {
    return StatusOr<std::vector<StudySample>>(FakeSamples(d, 3, 3));
  });
  RecordingSink sink;
  sink.fail_put_on = 2;
  const StudyRunOutcome out = RunStudyPlan(PlanOf({0, 1, 2, 3, 4}), executor, sink);
  EXPECT_EQ(out.failure.code(), absl::StatusCode::kResourceExhausted);
  EXPECT_THAT(sink.put, ElementsAre(0, 1));
  EXPECT_EQ(out.progress.departures_done, 2);
}

// With several threads the departures in flight at the failure are stopped through their
// token, and whatever they return after it is not put.
TEST(StudyRunner, AfterAFailureInFlightSolvesAreCancelledAndDropped) {
  std::atomic<bool> failed{false};
  StudyThreadsExecutor executor(
      3, [&](int32_t d, const CancelToken& cancel) -> StatusOr<std::vector<StudySample>> {
        if (d == 0) {
          // Fails once the other two are running.
          while (!failed.load()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
          return absl::InternalError("departure 0 broke");
        }
        failed.store(true);
        while (!cancel.IsCancelled()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
        return FakeSamples(d, 3, 3);  // a result after the failure
      });
  RecordingSink sink;
  const StudyRunOutcome out = RunStudyPlan(PlanOf({0, 1, 2, 3, 4, 5}), executor, sink);
  EXPECT_THAT(out.failure.message(), HasSubstr("departure 0"));
  EXPECT_TRUE(sink.put.empty());
  EXPECT_EQ(out.progress.done, 0);
}

TEST(StudyRunner, CancellingStopsTheRunAndReachesTheSolves) {
  CancelToken cancel;
  std::atomic<int> started{0};
  std::atomic<bool> saw_cancel{false};
  StudyThreadsExecutor executor(
      1, [&](int32_t d, const CancelToken& token) -> StatusOr<std::vector<StudySample>> {
        if (started.fetch_add(1) == 1) {
          cancel.Cancel();  // the caller cancels while departure 1 is being solved
          while (!token.IsCancelled()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
          saw_cancel.store(true);
          return absl::CancelledError("cancelled");
        }
        return FakeSamples(d, 3, 3);
      });
  RecordingSink sink;
  const StudyRunOutcome out = RunStudyPlan(PlanOf({0, 1, 2, 3}), executor, sink, {&cancel});
  EXPECT_TRUE(out.failure.ok()) << out.failure;  // a cancelled solve is not a failure
  EXPECT_FALSE(out.complete);
  EXPECT_TRUE(saw_cancel.load());
  EXPECT_EQ(started.load(), 2);  // nothing started after the cancel
  EXPECT_THAT(sink.put, ElementsAre(0));

  // Cancelled before it starts: nothing is solved (the stored departures are still replayed).
  CancelToken before;
  before.Cancel();
  RecordingSink sink2;
  StudyRunPlan plan = PlanOf({1, 2});
  plan.stored = {0};
  const StudyRunOutcome none = RunStudyPlan(plan, executor, sink2, {nullptr, &before});
  EXPECT_FALSE(none.complete);
  EXPECT_THAT(sink2.replayed, ElementsAre(0));
  EXPECT_TRUE(sink2.put.empty());
  EXPECT_EQ(started.load(), 2);
}

// A Cancelled error the run did not ask for (a server's, say) is a failure like any other.
TEST(StudyRunner, ACancelledErrorNobodyAskedForIsAFailure) {
  StudyThreadsExecutor executor(1, [](int32_t, const CancelToken&) {
    return StatusOr<std::vector<StudySample>>(absl::CancelledError("the server went away"));
  });
  RecordingSink sink;
  const StudyRunOutcome out = RunStudyPlan(PlanOf({0, 1}), executor, sink);
  EXPECT_EQ(out.failure.code(), absl::StatusCode::kCancelled);
  EXPECT_THAT(out.failure.message(), HasSubstr("went away"));
}

TEST(StudyRunner, AReceiverThatLeavesStopsTheRun) {
  StudyThreadsExecutor executor(1, [](int32_t d, const CancelToken&) {
    return StatusOr<std::vector<StudySample>>(FakeSamples(d, 3, 3));
  });
  RecordingSink sink;
  sink.receiver_leaves_after = 2;
  const StudyRunOutcome out = RunStudyPlan(PlanOf({0, 1, 2, 3, 4}), executor, sink);
  EXPECT_TRUE(out.failure.ok());
  EXPECT_FALSE(out.complete);
  EXPECT_THAT(sink.put, ElementsAre(0, 1));
}

// Totals: departures x samples x ladder planned; refinements beyond the ladder add to the total,
// a failed sample counts as the ladder's size; stored departures count before the start.
TEST(StudyRunner, ProgressCountsRefinementsFailuresAndStoredDepartures) {
  StudySpec spec = OpenSeaSpec("uniform:tws=12,twd=90");
  const StudyRunPlan plan = PlanStudyRun(spec, {0, 1, 2, 3, 4, 5}, {1, 4});
  EXPECT_THAT(plan.stored, ElementsAre(1, 4));
  EXPECT_THAT(plan.todo, ElementsAre(0, 2, 3, 5));
  EXPECT_EQ(plan.planned_per_departure, 9);
  EXPECT_EQ(plan.start.total, 54);
  EXPECT_EQ(plan.start.departures_total, 6);
  EXPECT_EQ(plan.start.done, 0);

  StudyThreadsExecutor executor(2, [](int32_t d, const CancelToken&) {
    // Departure 2 refines each sample twice beyond the ladder; departure 3 fails every sample.
    return StatusOr<std::vector<StudySample>>(FakeSamples(d, 3, d == 2 ? 5 : d == 3 ? 0 : 3));
  });
  RecordingSink sink;
  const StudyRunOutcome out = RunStudyPlan(plan, executor, sink);
  ASSERT_TRUE(out.failure.ok()) << out.failure;
  EXPECT_TRUE(out.complete);
  EXPECT_THAT(sink.replayed, ElementsAre(1, 4));
  ASSERT_TRUE(sink.started);
  EXPECT_EQ(sink.at_start.done, 18);  // the two stored departures
  EXPECT_EQ(sink.at_start.departures_done, 2);
  EXPECT_EQ(out.progress.done, 18 + 9 + 15 + 9 + 9);
  EXPECT_EQ(out.progress.total, 54 + 6);
  EXPECT_EQ(out.progress.departures_done, 6);
  EXPECT_EQ(out.progress.departures_total, 6);
  EXPECT_EQ(out.progress.eta_seconds, 0);
  std::sort(sink.put.begin(), sink.put.end());
  EXPECT_THAT(sink.put, ElementsAre(0, 2, 3, 5));
}

// The same departures on three threads and on one: the same samples, bit for bit (the solve
// times aside), in the store's order.
TEST(StudyRunner, TheThreadsExecutorGivesWhatASequentialRunGives) {
  // Six departures two hours apart.
  const StudySpec spec =
      OpenSeaSpec("synthetic:seed=7,step=3,res=0.5,days=3", "2000-07-01T10:00Z", 2);
  auto polar = LoadPolar("boeck-v2", WXROUTE_DATA_DIR);
  ASSERT_TRUE(polar.ok()) << polar.status();
  auto weather =
      MakeWeatherFromSpec(spec.weather, {-25, -15, -155, -145}, spec.schedule.from_hours);
  ASSERT_TRUE(weather.ok()) << weather.status();
  Router router;
  const StudyContext ctx{&*polar, weather->get(), &router, 1, {}};
  std::vector<int32_t> all(size_t(DepartureCount(spec.schedule)));
  for (size_t i = 0; i < all.size(); ++i) all[i] = int32_t(i);
  ASSERT_EQ(all.size(), 6u);

  // Collects every departure's samples by departure.
  struct Collect : StudyRunSink {
    std::mutex mu;
    std::map<int32_t, std::vector<StudySample>> by_departure;
    StatusOr<bool> Put(int32_t d, const std::vector<StudySample>& samples) override {
      std::lock_guard lock(mu);
      by_departure[d] = samples;
      return true;
    }
  };
  auto run = [&](int threads) {
    StudyThreadsExecutor executor(threads, SolveDepartureIn(spec, ctx));
    Collect sink;
    const StudyRunOutcome out = RunStudyPlan(PlanStudyRun(spec, all, {}), executor, sink);
    EXPECT_TRUE(out.failure.ok()) << out.failure;
    EXPECT_TRUE(out.complete);
    return std::move(sink.by_departure);
  };
  const auto one = run(1);
  const auto three = run(3);
  ASSERT_EQ(one.size(), 6u);
  ASSERT_EQ(three.size(), 6u);
  std::set<double> distinct;  // the departures differ, so the check has something to compare
  for (const auto& [d, samples] : one) {
    const std::vector<StudySample>& other = three.at(d);
    ASSERT_EQ(samples.size(), other.size());
    for (size_t i = 0; i < samples.size(); ++i) {
      EXPECT_EQ(samples[i].departure, other[i].departure);
      EXPECT_EQ(samples[i].factor, other[i].factor);
      EXPECT_EQ(samples[i].error, other[i].error);
      ASSERT_EQ(samples[i].grids.size(), other[i].grids.size());
      for (size_t g = 0; g < samples[i].grids.size(); ++g) {
        const StudyGridResult &a = samples[i].grids[g], &b = other[i].grids[g];
        EXPECT_EQ(a.dn_nm, b.dn_nm);
        EXPECT_EQ(a.reachable, b.reachable);
        EXPECT_EQ(a.voyage_hours, b.voyage_hours);  // exact: the same bits
        EXPECT_EQ(a.arcs, b.arcs);
        distinct.insert(a.voyage_hours);
      }
    }
  }
  EXPECT_GT(distinct.size(), 6u);
}

}  // namespace
}  // namespace wxroute
