// Ensemble routes (core/ensemble) against answers known another way: hand-computed statistics
// and budget, identical members (no spread, the deterministic route bit for bit), members whose
// uniform wind is scaled by a known factor (the exact convex-hull time of
// tests/exact_reference.h for each), a member whose weather ends early, member order, bounds, and
// a corridor that covers every route.
#include "core/ensemble/ensemble.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "core/common/units.h"
#include "core/polar/polar_io.h"
#include "core/weather/gridded_weather.h"
#include "tests/exact_reference.h"

namespace wxroute {
namespace {

using ::testing::HasSubstr;
constexpr double kInf = std::numeric_limits<double>::infinity();

// ---------------------------------------------------------------------------------------------
// Statistics and budget by hand.

TEST(ArrivalStatistics, FiveMembersOneNotArrivingByHand) {
  // Sorted 10, 12, 14, 16, inf. Mean of the four arrived 13; sd sqrt((9+1+1+9)/3) = 2.5820;
  // P10: h = 4 x 0.1 = 0.4 -> 10 + 0.4 x 2 = 10.8; P50: h = 2 -> 14; P90: h = 3.6 needs the
  // member that did not arrive -> none.
  const ArrivalDistribution d = ArrivalStatistics({14, kInf, 10, 16, 12});
  EXPECT_EQ(d.members, 5);
  EXPECT_EQ(d.arrived, 4);
  EXPECT_DOUBLE_EQ(d.mean_hours, 13);
  EXPECT_NEAR(d.sd_hours, std::sqrt(20.0 / 3.0), 1e-12);
  ASSERT_TRUE(d.p10_hours && d.p50_hours);
  EXPECT_DOUBLE_EQ(*d.p10_hours, 10.8);
  EXPECT_DOUBLE_EQ(*d.p50_hours, 14);
  EXPECT_FALSE(d.p90_hours.has_value());
  EXPECT_DOUBLE_EQ(d.earliest_hours, 10);
  EXPECT_DOUBLE_EQ(d.latest_hours, 16);
}

TEST(ArrivalStatistics, ElevenMembersPercentilesByHand) {
  // 100, 101, ..., 110: h = 10 p lands on members exactly: P10 101, P50 105, P90 109.
  std::vector<double> h;
  for (int i = 10; i >= 0; --i) h.push_back(100 + i);
  const ArrivalDistribution d = ArrivalStatistics(h);
  EXPECT_DOUBLE_EQ(*d.p10_hours, 101);
  EXPECT_DOUBLE_EQ(*d.p50_hours, 105);
  EXPECT_DOUBLE_EQ(*d.p90_hours, 109);
  EXPECT_DOUBLE_EQ(d.mean_hours, 105);
  EXPECT_NEAR(d.sd_hours, std::sqrt(110.0 / 10.0), 1e-12);  // sum of squares 2(1+4+...+25)
}

TEST(ArrivalStatistics, NoneArrived) {
  const ArrivalDistribution d = ArrivalStatistics({kInf, kInf});
  EXPECT_EQ(d.arrived, 0);
  EXPECT_TRUE(std::isnan(d.mean_hours));
  EXPECT_TRUE(std::isnan(d.sd_hours));
  EXPECT_FALSE(d.p10_hours || d.p50_hours || d.p90_hours);
}

TEST(UncertaintyBudget, ThreeTermsByHandAndTheLargestDominates) {
  // Members' bars 1, 3, 2 (median 2), one without a bar; performance |110 - 100| / 2 = 5;
  // weather (P90 - P10) / 2 = (109 - 101) / 2 = 4.
  std::vector<double> h;
  for (int i = 0; i <= 10; ++i) h.push_back(100 + i);
  const ArrivalDistribution d = ArrivalStatistics(h);
  UncertaintyBudget b = MakeBudget({1, 3, std::nan(""), 2}, 110, 100, 0.05, d);
  EXPECT_DOUBLE_EQ(b.numerical_hours, 2);
  EXPECT_DOUBLE_EQ(b.performance_hours, 5);
  EXPECT_DOUBLE_EQ(b.weather_hours, 4);
  EXPECT_EQ(b.dominant, "performance");
  EXPECT_THAT(b.verdict, HasSubstr("performance dominates"));
  EXPECT_THAT(b.verdict, HasSubstr("numerical +-2.00 h"));
  EXPECT_THAT(b.verdict, HasSubstr("weather +-4.00 h"));
  // Without the performance term the weather dominates.
  b = MakeBudget({1, 3, 2}, 110, 100, 0, d);
  EXPECT_TRUE(std::isnan(b.performance_hours));
  EXPECT_EQ(b.dominant, "weather");
  b = MakeBudget({}, kInf, 100, 0.05, ArrivalStatistics({kInf}));
  EXPECT_EQ(b.dominant, "");
  EXPECT_THAT(b.verdict, HasSubstr("no source could be quantified"));
}

// ---------------------------------------------------------------------------------------------
// The corridor: an independent point-in-ring test (crossing number in latitude and longitude,
// the routes here are small and far from the antimeridian).

bool InsideRing(const std::vector<LatLon>& ring, const LatLon& p) {
  bool inside = false;
  for (size_t i = 0, j = ring.size() - 1; i < ring.size(); j = i++) {
    const LatLon& a = ring[i];
    const LatLon& b = ring[j];
    if ((a.lat_deg > p.lat_deg) != (b.lat_deg > p.lat_deg)) {
      const double x =
          a.lon_deg + (p.lat_deg - a.lat_deg) / (b.lat_deg - a.lat_deg) * (b.lon_deg - a.lon_deg);
      if (p.lon_deg < x) inside = !inside;
    }
  }
  return inside;
}

TEST(RouteCorridor, CoversEveryPointOfZigzagRoutes) {
  const LatLon a{-10, -150}, b{-10, -140};
  std::vector<std::vector<LatLon>> routes;
  for (int r = 0; r < 3; ++r) {
    std::vector<LatLon> route;
    for (int i = 0; i <= 20; ++i) {
      const double off = (i % 2 ? 0.3 : -0.2) * (r + 1) * std::sin(i * 0.15);
      route.push_back({-10 + off, -150 + 0.5 * i});
    }
    routes.push_back(route);
  }
  const std::vector<LatLon> ring = RouteCorridor(a, b, routes, 16);
  ASSERT_GE(ring.size(), 5u);
  EXPECT_DOUBLE_EQ(ring.front().lat_deg, ring.back().lat_deg);
  for (const auto& route : routes) {
    for (size_t i = 0; i + 1 < route.size(); ++i) {
      for (int s = 0; s <= 10; ++s) {  // along each segment
        const double t = s / 10.0;
        const LatLon p{route[i].lat_deg + t * (route[i + 1].lat_deg - route[i].lat_deg),
                       route[i].lon_deg + t * (route[i + 1].lon_deg - route[i].lon_deg)};
        EXPECT_TRUE(InsideRing(ring, p)) << p.lat_deg << "," << p.lon_deg;
      }
    }
  }
  // And it is a corridor, not the world: a point 1 degree north of every route is outside.
  EXPECT_FALSE(InsideRing(ring, {-8.5, -145}));
  EXPECT_FALSE(InsideRing(ring, {-11.5, -145}));
}

// ---------------------------------------------------------------------------------------------
// Ensembles through the router, in uniform wind along the equator.

class EnsembleTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto polar = ReadPolarFile(std::string(WXROUTE_DATA_DIR) + "/polars/first40-orgi.csv");
    ASSERT_TRUE(polar.ok()) << polar.status();
    polar_ = std::make_unique<Polar>(*polar);
    request_.start = {0, -140};
    request_.finish = {0, -135};  // 300 nm east
    request_.dn_nm = 10;
    request_.land.reset();
  }
  static EnsembleMember Uniform(int number, double tws_kn, double from_deg) {
    return {number, "member " + std::to_string(number),
            std::make_shared<UniformWeather>(tws_kn, from_deg, std::nullopt, 0, 0)};
  }
  std::unique_ptr<Polar> polar_;
  RouteRequest request_;
  Router router_;
};

TEST_F(EnsembleTest, IdenticalMembersHaveNoSpreadAndTheDeterministicRouteBitForBit) {
  std::vector<EnsembleMember> members;
  for (int k = 0; k < 4; ++k) members.push_back(Uniform(k, 12, 30));
  auto plain = router_.Solve(request_, *polar_, *members[0].weather);
  ASSERT_TRUE(plain.ok()) << plain.status();
  ASSERT_TRUE(plain->route.reachable);
  EnsembleOptions options;
  options.threads = 2;
  auto e = SolveEnsemble(router_, request_, *polar_, members, options);
  ASSERT_TRUE(e.ok()) << e.status();
  ASSERT_EQ(e->members.size(), 4u);
  for (const MemberRoute& m : e->members) {
    EXPECT_EQ(m.voyage_hours, plain->route.voyage_hours);  // bit for bit
    EXPECT_EQ(m.half_width_hours, plain->error_bar->half_width_hours);
    ASSERT_EQ(m.waypoints.size(), plain->route.waypoints.size());
    for (size_t i = 0; i < m.waypoints.size(); ++i) {
      EXPECT_EQ(m.waypoints[i].position.lat_deg, plain->route.waypoints[i].position.lat_deg);
      EXPECT_EQ(m.waypoints[i].position.lon_deg, plain->route.waypoints[i].position.lon_deg);
    }
  }
  EXPECT_EQ(e->arrival.arrived, 4);
  EXPECT_EQ(e->arrival.sd_hours, 0);
  EXPECT_EQ(*e->arrival.p10_hours, plain->route.voyage_hours);
  EXPECT_EQ(*e->arrival.p90_hours, plain->route.voyage_hours);
  EXPECT_EQ(e->budget.weather_hours, 0);
  EXPECT_EQ(e->budget.numerical_hours, plain->error_bar->half_width_hours);
  // The performance term: the control at P 0.95 and 1.05, solved by hand.
  RouteRequest slow = request_, fast = request_;
  slow.error_bars = fast.error_bars = false;
  slow.solve.performance_scale = 0.95;
  fast.solve.performance_scale = 1.05;
  auto ts = router_.Solve(slow, *polar_, *members[0].weather);
  auto tf = router_.Solve(fast, *polar_, *members[0].weather);
  ASSERT_TRUE(ts.ok() && tf.ok());
  EXPECT_DOUBLE_EQ(e->budget.performance_hours,
                   0.5 * (ts->route.voyage_hours - tf->route.voyage_hours));
  EXPECT_EQ(e->budget.dominant, "performance");
  // Every waypoint inside the corridor.
  for (const Waypoint& w : e->members[0].waypoints) {
    EXPECT_TRUE(InsideRing(e->corridor, w.position))
        << w.position.lat_deg << "," << w.position.lon_deg;
  }
}

// Members whose wind is the control's scaled by 0.8, 1, 1.25, 1.5: each arrives when the exact
// convex-hull answer for its wind says (within 0.1 %; measured -0.009 % at d_n 10), inside its
// own error bar, and the distribution is that of the exact times.
TEST_F(EnsembleTest, ScaledWindMembersArriveWhenTheExactAnswerSays) {
  const exact::Table raw{polar_->twa_deg(), polar_->tws_kn(), polar_->speed_kn()};
  const double from = 60, twa = std::fabs(std::remainder(90.0 - from, 360.0));  // course 090
  const double d = exact::EquatorNm(request_.start.lon_deg, request_.finish.lon_deg);
  const double scales[] = {0.8, 1.0, 1.25, 1.5};
  std::vector<EnsembleMember> members;
  std::vector<double> exact_hours;
  for (int k = 0; k < 4; ++k) {
    members.push_back(Uniform(k, 10 * scales[k], from));
    exact_hours.push_back(d / exact::HullAt(raw, 10 * scales[k]).Radius(twa));
  }
  auto e = SolveEnsemble(router_, request_, *polar_, members, EnsembleOptions{});
  ASSERT_TRUE(e.ok()) << e.status();
  for (int k = 0; k < 4; ++k) {
    const MemberRoute& m = e->members[size_t(k)];
    EXPECT_NEAR(m.voyage_hours, exact_hours[size_t(k)], 1e-3 * exact_hours[size_t(k)])
        << "scale " << scales[k];
    // And the member's own error bar covers the exact answer.
    EXPECT_LE(std::fabs(m.voyage_hours - exact_hours[size_t(k)]), m.half_width_hours)
        << "scale " << scales[k];
    std::printf("[ measured ] wind x%.2f: router %.4f h +- %.4f h, exact %.4f h (%+.3f %%)\n",
                scales[k], e->members[size_t(k)].voyage_hours,
                e->members[size_t(k)].half_width_hours, exact_hours[size_t(k)],
                100 * (e->members[size_t(k)].voyage_hours / exact_hours[size_t(k)] - 1));
  }
  std::printf("[ measured ] %s\n", e->budget.verdict.c_str());
  // Stronger wind, earlier arrival, for this polar in this range.
  EXPECT_GT(exact_hours[0], exact_hours[3]);
  const ArrivalDistribution exact_d = ArrivalStatistics(exact_hours);
  EXPECT_NEAR(e->arrival.mean_hours, exact_d.mean_hours, 1e-2 * exact_d.mean_hours);
  EXPECT_NEAR(*e->arrival.p50_hours, *exact_d.p50_hours, 1e-2 * *exact_d.p50_hours);
  EXPECT_GT(e->budget.weather_hours, 0);
}

// A member whose weather ends two hours after departure does not arrive, says why, and the
// others are unaffected; members given out of order come back by number, the same with 1 and
// 3 threads.
class EndsEarly final : public WeatherSource {
 public:
  explicit EndsEarly(double end_hours) : inner_(12, 30, std::nullopt, 0, 0), end_(end_hours) {}
  bool Sample(double lat, double lon, double t, TimeInterpolation interp, FieldSelection fields,
              WeatherSample* out) const override {
    return t <= end_ && inner_.Sample(lat, lon, t, interp, fields, out);
  }
  TimeCoverage wind_time_coverage() const override { return {-1e9, end_}; }
  bool has_waves() const override { return false; }
  bool has_currents() const override { return false; }
  std::string Describe() const override { return "uniform, ending early"; }

 private:
  UniformWeather inner_;
  double end_;
};

TEST_F(EnsembleTest, AMemberWhoseWeatherEndsDoesNotArriveAndSaysWhy) {
  std::vector<EnsembleMember> members = {Uniform(7, 12, 30), Uniform(0, 12, 30),
                                         Uniform(3, 14, 30)};
  members.push_back({5, "short", std::make_shared<EndsEarly>(request_.departure_hours + 2)});
  EnsembleOptions one;
  one.threads = 1;
  EnsembleOptions three;
  three.threads = 3;
  auto a = SolveEnsemble(router_, request_, *polar_, members, one);
  auto b = SolveEnsemble(router_, request_, *polar_, members, three);
  ASSERT_TRUE(a.ok() && b.ok());
  ASSERT_EQ(a->members.size(), 4u);
  const int order[] = {0, 3, 5, 7};
  for (size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(a->members[i].number, order[i]);
    EXPECT_EQ(b->members[i].number, order[i]);
    EXPECT_EQ(a->members[i].voyage_hours, b->members[i].voyage_hours);
  }
  const MemberRoute& shorter = a->members[2];
  EXPECT_FALSE(shorter.reachable);
  ASSERT_TRUE(shorter.no_route.has_value());
  EXPECT_EQ(shorter.no_route->cause, NoRouteCause::kWeatherEnds) << shorter.no_route->message;
  EXPECT_EQ(a->arrival.arrived, 3);
  EXPECT_EQ(a->arrival.members, 4);
  EXPECT_EQ(a->members[0].voyage_hours, a->members[3].voyage_hours);  // same weather
}

TEST_F(EnsembleTest, BadMembersAndOptionsAreRefusedNamingTheProblem) {
  EnsembleOptions options;
  auto s = SolveEnsemble(router_, request_, *polar_, {}, options);
  EXPECT_THAT(s.status().message(), HasSubstr("0 members; 1 to 100"));
  std::vector<EnsembleMember> many;
  for (int k = 0; k <= kMaxEnsembleMembers; ++k) many.push_back(Uniform(k, 12, 30));
  s = SolveEnsemble(router_, request_, *polar_, many, options);
  EXPECT_THAT(s.status().message(), HasSubstr("101 members"));
  s = SolveEnsemble(router_, request_, *polar_, {Uniform(2, 12, 30), Uniform(2, 10, 30)}, options);
  EXPECT_THAT(s.status().message(), HasSubstr("number 2 appears twice"));
  s = SolveEnsemble(router_, request_, *polar_, {Uniform(-1, 12, 30)}, options);
  EXPECT_THAT(s.status().message(), HasSubstr("use 0 (control) to 999"));
  s = SolveEnsemble(router_, request_, *polar_, {{1, "none", nullptr}}, options);
  EXPECT_THAT(s.status().message(), HasSubstr("member 1 has no weather"));
  options.performance_fraction = 0.6;
  s = SolveEnsemble(router_, request_, *polar_, {Uniform(0, 12, 30)}, options);
  EXPECT_THAT(s.status().message(), HasSubstr("performance fraction 0.6"));
  options.performance_fraction = std::nan("");
  s = SolveEnsemble(router_, request_, *polar_, {Uniform(0, 12, 30)}, options);
  EXPECT_EQ(s.status().code(), absl::StatusCode::kInvalidArgument);
  options = EnsembleOptions{};
  options.threads = 65;
  s = SolveEnsemble(router_, request_, *polar_, {Uniform(0, 12, 30)}, options);
  EXPECT_THAT(s.status().message(), HasSubstr("threads 65"));
  // The request's own checks (Router::Plan) come first too.
  RouteRequest bad = request_;
  bad.dn_nm = -1;
  s = SolveEnsemble(router_, bad, *polar_, {Uniform(0, 12, 30)}, EnsembleOptions{});
  EXPECT_EQ(s.status().code(), absl::StatusCode::kInvalidArgument);
}

TEST_F(EnsembleTest, TheTotalArcBudgetIsCheckedBeforeAnySolve) {
  auto plan = Router::Plan(request_);
  ASSERT_TRUE(plan.ok());
  const std::vector<EnsembleMember> members = {Uniform(0, 12, 30), Uniform(1, 13, 30),
                                               Uniform(2, 14, 30)};
  // Three ladders and the fine grid twice: exactly at the budget is allowed, one arc less not.
  const int64_t need = 3 * plan->total_arcs + 2 * plan->grids.front().arcs;
  EnsembleOptions options;
  options.max_total_arcs = need - 1;
  auto refused = EnsembleRun::Start(router_, request_, *polar_, members, options);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.status().code(), absl::StatusCode::kResourceExhausted);
  EXPECT_THAT(refused.status().message(), HasSubstr("3 members x"));
  EXPECT_THAT(refused.status().message(), HasSubstr("over its budget"));
  options.max_total_arcs = need;
  auto run = EnsembleRun::Start(router_, request_, *polar_, members, options);
  ASSERT_TRUE(run.ok()) << run.status();
  EXPECT_EQ((*run)->planned_arcs(), need);
  // Without the performance term the two fine grids are not counted.
  options.performance_fraction = 0;
  options.max_total_arcs = 3 * plan->total_arcs;
  EXPECT_TRUE(EnsembleRun::Start(router_, request_, *polar_, members, options).ok());
}

// The steps SolveEnsemble is made of give its answer, jobs run in any order; a job that failed
// (as a server job that threw) is reported with its reason and counted as not arrived.
TEST_F(EnsembleTest, StepsInAnyOrderGiveSolveEnsemblesAnswer) {
  const std::vector<EnsembleMember> members = {Uniform(2, 14, 30), Uniform(0, 12, 30),
                                               Uniform(1, 13, 30)};
  EnsembleOptions options;
  auto whole = SolveEnsemble(router_, request_, *polar_, members, options);
  ASSERT_TRUE(whole.ok()) << whole.status();
  auto run = EnsembleRun::Start(router_, request_, *polar_, members, options);
  ASSERT_TRUE(run.ok()) << run.status();
  ASSERT_EQ((*run)->jobs(), 5u);
  for (size_t job : {4u, 2u, 0u, 3u, 1u}) ASSERT_TRUE((*run)->Run(job, nullptr).ok());
  const EnsembleResult steps = (*run)->Finish();
  ASSERT_EQ(steps.members.size(), 3u);
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(steps.members[i].number, int(i));
    EXPECT_EQ(steps.members[i].voyage_hours, whole->members[i].voyage_hours);
    EXPECT_GT(steps.members[i].arcs_evaluated, 0);
  }
  EXPECT_EQ(steps.budget.performance_hours, whole->budget.performance_hours);
  EXPECT_EQ(steps.performance_low_hours, whole->performance_low_hours);
  EXPECT_GT(steps.performance_low_hours, steps.performance_high_hours);  // slower at P (1 - f)
  EXPECT_EQ(steps.budget.weather_hours, whole->budget.weather_hours);

  auto failing = EnsembleRun::Start(router_, request_, *polar_, members, options);
  ASSERT_TRUE(failing.ok());
  for (size_t job = 0; job < 5; ++job) {
    if (job == 1) {
      (*failing)->Fail(job, "it threw");
    } else {
      ASSERT_TRUE((*failing)->Run(job, nullptr).ok());
    }
  }
  const EnsembleResult partial = (*failing)->Finish();
  EXPECT_EQ(partial.members[1].error, "it threw");
  EXPECT_FALSE(partial.members[1].reachable);
  EXPECT_EQ(partial.arrival.arrived, 2);
}

TEST_F(EnsembleTest, CancellationStopsTheWholeEnsemble) {
  CancelToken cancel;
  cancel.Cancel();
  auto s = SolveEnsemble(router_, request_, *polar_, {Uniform(0, 12, 30), Uniform(1, 13, 30)},
                         EnsembleOptions{}, &cancel);
  EXPECT_EQ(s.status().code(), absl::StatusCode::kCancelled) << s.status();
}

}  // namespace
}  // namespace wxroute
