// Studies in the core: the checks made before any work, the schedule, the study id, the solve of
// one departure against an analytic property, and adaptive refinement's stopping rules.
#include "core/study/study.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

#include "core/common/time_utc.h"
#include "core/grid/route_grid.h"
#include "core/polar/polar_catalog.h"
#include "core/study/study_stats.h"
#include "core/weather/weather_spec.h"
#include "tests/study_test_support.h"

namespace wxroute {
namespace {

using ::testing::HasSubstr;

using testing_support::OpenSeaSpec;

Status Check(StudySpec s, int64_t max_solves = 200000) {
  StudyLimits limits;
  limits.max_solves = max_solves;
  return ValidateStudySpec(s, limits);
}

TEST(StudySpec, DefaultsAreThePapers) {
  const std::vector<double> f = DefaultStudyFactors();
  ASSERT_EQ(f.size(), 21u);
  EXPECT_DOUBLE_EQ(f.front(), 0.5);
  EXPECT_DOUBLE_EQ(f[10], 1.0);
  EXPECT_DOUBLE_EQ(f.back(), 1.5);
  // The paper's ladder on the paper's lattice; the route's default five-grid ladder (d_n x 1,
  // 1.25, 1.5, 1.75, 2 at d_n 10) on the converging lattice.
  EXPECT_EQ(DefaultStudyLadder(Lattice::kPaper), (std::vector<double>{10, 15, 20}));
  EXPECT_EQ(DefaultStudyLadder(), (std::vector<double>{10, 12.5, 15, 17.5, 20}));
  StudySpec empty;
  EXPECT_EQ(NormalizedStudySpec(empty).ladder_nm.size(), 5u);
  empty.lattice = Lattice::kPaper;
  EXPECT_EQ(NormalizedStudySpec(empty).ladder_nm, (std::vector<double>{10, 15, 20}));
  // 1985 every 6 h: 365 days x 4 + the last instant = 1457 departures, as in the paper.
  DepartureSchedule year{ParseUtcHours("1985-01-01T00:00Z").value(),
                         ParseUtcHours("1986-01-01T00:00Z").value(), 6};
  EXPECT_EQ(DepartureCount(year), 1461);
  year.to_hours = ParseUtcHours("1985-12-31T00:00Z").value();
  EXPECT_EQ(DepartureCount(year), 1457);
  EXPECT_DOUBLE_EQ(DepartureHours(year, 4), year.from_hours + 24);
}

TEST(StudySpec, BadInputIsRefusedBeforeAnyWork) {
  const StudySpec good = OpenSeaSpec("uniform:tws=12,twd=90");
  ASSERT_TRUE(Check(good).ok()) << Check(good);

  StudySpec s = good;
  s.schedule.to_hours = s.schedule.from_hours - 1;
  EXPECT_THAT(Check(s).message(), HasSubstr("no departures"));
  s = good;
  s.schedule.every_hours = 0;
  EXPECT_THAT(Check(s).message(), HasSubstr("every"));
  s = good;
  s.factors = {1.0, 0.0};
  EXPECT_THAT(Check(s).message(), HasSubstr("performance factor 0 is not allowed"));
  s.factors = {1.0, -0.5};
  EXPECT_THAT(Check(s).message(), HasSubstr("> 0"));
  s.factors = {1.0, 1.0};
  EXPECT_THAT(Check(s).message(), HasSubstr("twice"));
  s = good;
  s.ladder_nm = {10, 8, 20};
  EXPECT_THAT(Check(s).message(), HasSubstr("strictly increasing"));
  s.ladder_nm = {10, 10.5, 20};
  EXPECT_THAT(Check(s).message(), HasSubstr("below the allowed minimum of 1.1"));
  s.ladder_nm = {10, 20};
  EXPECT_THAT(Check(s).message(), HasSubstr("3 to 10"));
  s = good;  // 3 departures x 3 factors x 3 grids = 27 solves
  EXPECT_TRUE(Check(s, 27).ok());
  EXPECT_THAT(Check(s, 26).message(), HasSubstr("27 solves"));
  EXPECT_THAT(Check(s, 26).message(), HasSubstr("limit of 26"));
  s = good;
  s.weather.clear();
  EXPECT_THAT(Check(s).message(), HasSubstr("weather"));
  s = good;
  s.finish = s.start;
  EXPECT_THAT(Check(s).message(), HasSubstr("same point"));
  s = good;
  s.adaptive.enabled = true;
  s.adaptive.target_gci = 0;
  EXPECT_THAT(Check(s).message(), HasSubstr("target GCI"));
  for (const StudySpec& bad : {s}) EXPECT_EQ(Check(bad).code(), absl::StatusCode::kInvalidArgument);
}

TEST(StudySpec, TheIdIsAHashOfTheNormalisedSpec) {
  const StudySpec a = OpenSeaSpec("uniform:tws=12,twd=90");
  StudySpec b = a;
  b.start.lon_deg += 360;  // the same place
  EXPECT_EQ(StudyId(a), StudyId(b));
  EXPECT_EQ(StudyId(a).size(), 32u);
  EXPECT_EQ(StudyId(a).find_first_not_of("0123456789abcdef"), std::string::npos);
  b = a;
  b.factors[0] = 0.81;
  EXPECT_NE(StudyId(a), StudyId(b));
  b = a;
  b.schedule.every_hours = 12;
  EXPECT_NE(StudyId(a), StudyId(b));
  EXPECT_THAT(StudySpecCanonical(a), HasSubstr("factors=0.80000000000000004,1,1.25"));
}

// Specs stored before the arc model and estimator existed keep their canonical text and id. The
// expected ids are the SHA-256 of the canonical text as the code before this change wrote it
// (computed independently of this code, with Python's hashlib).
TEST(StudySpec, StoredSpecsKeepTheirIds) {
  StudySpec s = OpenSeaSpec("uniform:tws=12,twd=90");
  const std::string body =
      "|start=-20,-150|finish=-19.199999999999999,-149.30000000000001|from=267336|to=267348|"
      "every=6|factors=0.80000000000000004,1,1.25|ladder=2,3,4|weather=uniform:tws=12,twd=90|"
      "polar=boeck-v2|interp=linear|waves=1|currents=1|land=off|snap=10|half=-|adaptive=0,-,0,0";
  EXPECT_EQ(StudySpecCanonical(s), "wxroute-study-v2|lattice=converging" + body);
  EXPECT_EQ(StudyId(s), "1e36886fa64370b67d9de0b45cb96292");
  s.lattice = Lattice::kPaper;
  EXPECT_EQ(StudySpecCanonical(s), "wxroute-study-v1" + body);
  EXPECT_EQ(StudyId(s), "af799b5c18652fd69064b7ff93729a62");
  // Naming the defaults explicitly is the same study.
  s.arc_model = ArcModel::kPaper;
  s.estimator = ErrorEstimator::kCelikGci;
  EXPECT_EQ(StudyId(s), "af799b5c18652fd69064b7ff93729a62");
  s.estimator = ErrorEstimator::kLeastSquares;  // 3 grids: the least squares would be the GCI
  EXPECT_EQ(StudyId(s), "af799b5c18652fd69064b7ff93729a62");
  s = OpenSeaSpec("uniform:tws=12,twd=90");
  s.arc_model = ArcModel::kHull;
  EXPECT_EQ(StudyId(s), "1e36886fa64370b67d9de0b45cb96292");
}

TEST(StudySpec, ArcModelAndEstimatorAreOptions) {
  StudySpec s = OpenSeaSpec("uniform:tws=12,twd=90");
  EXPECT_EQ(StudyArcModel(s), ArcModel::kHull);
  EXPECT_EQ(StudyEstimator(s), ErrorEstimator::kCelikGci);  // 3 grids
  s.ladder_nm = {2, 2.5, 3, 3.5, 4};
  EXPECT_EQ(StudyEstimator(s), ErrorEstimator::kLeastSquares);
  const std::string five_grids = StudyId(s);
  // Non-default values change the study and are appended to the canonical text.
  s.estimator = ErrorEstimator::kCelikGci;
  EXPECT_EQ(StudyEstimator(s), ErrorEstimator::kCelikGci);
  EXPECT_THAT(StudySpecCanonical(s), testing::EndsWith("|estimator=gci3"));
  EXPECT_NE(StudyId(s), five_grids);
  EXPECT_EQ(StudyRouteRequest(s, 0, 1).estimator, ErrorEstimator::kCelikGci);
  s.estimator.reset();
  s.arc_model = ArcModel::kPaper;
  EXPECT_THAT(StudySpecCanonical(s), testing::EndsWith("|arcs=paper"));
  EXPECT_NE(StudyId(s), five_grids);
  const RouteRequest r = StudyRouteRequest(s, 0, 1);
  EXPECT_EQ(r.solve.arc_model, ArcModel::kPaper);
  EXPECT_EQ(r.lattice, Lattice::kConverging);
  EXPECT_EQ(r.estimator, ErrorEstimator::kLeastSquares);
  EXPECT_EQ(r.grids_nm, s.ladder_nm);
  // The paper's lattice with hull arcs.
  s = OpenSeaSpec("uniform:tws=12,twd=90");
  s.lattice = Lattice::kPaper;
  EXPECT_EQ(StudyRouteRequest(s, 0, 1).solve.arc_model, ArcModel::kPaper);
  s.arc_model = ArcModel::kHull;
  EXPECT_EQ(NormalizedStudySpec(s).arc_model, ArcModel::kHull);
  EXPECT_EQ(StudyRouteRequest(s, 0, 1).solve.arc_model, ArcModel::kHull);
}

// A sample's error bar is the route's: the bar recomputed from the sample's grids (as the
// statistics do for stored samples) equals the one Router::Solve gives for the same request.
TEST(StudySolve, SampleErrorBarIsTheRoutesErrorBar) {
  StudySpec spec = OpenSeaSpec("synthetic:seed=7");
  spec.ladder_nm = {2, 2.5, 3, 3.5, 4};
  spec.factors = {1.0};
  spec.schedule.to_hours = spec.schedule.from_hours;
  auto polar = LoadPolar("boeck-v2", WXROUTE_DATA_DIR);
  ASSERT_TRUE(polar.ok()) << polar.status();
  auto weather =
      MakeWeatherFromSpec(spec.weather, {-25, -15, -155, -145}, spec.schedule.from_hours);
  ASSERT_TRUE(weather.ok()) << weather.status();
  Router router;
  const StudyContext ctx{&*polar, weather->get(), &router, 1, {}};
  auto samples = SolveStudyDeparture(spec, 0, ctx);
  ASSERT_TRUE(samples.ok()) << samples.status();
  ASSERT_EQ(samples->size(), 1u);
  const StudySample& sample = (*samples)[0];
  ASSERT_EQ(sample.grids.size(), 5u);
  auto route = router.Solve(StudyRouteRequest(spec, 0, 0), *polar, **weather);
  ASSERT_TRUE(route.ok()) << route.status();
  ASSERT_TRUE(route->error_bar.has_value());
  EXPECT_EQ(route->error_bar->estimator, ErrorEstimator::kLeastSquares);
  auto bar = SampleErrorBar(sample, StudyEstimator(spec));
  ASSERT_TRUE(bar.ok()) << bar.status();
  EXPECT_EQ(bar->estimator, ErrorEstimator::kLeastSquares);
  EXPECT_EQ(bar->verdict, route->error_bar->verdict);
  if (std::isnan(route->error_bar->half_width_hours)) {
    EXPECT_TRUE(std::isnan(bar->half_width_hours));
  } else {
    EXPECT_EQ(bar->half_width_hours, route->error_bar->half_width_hours);
    EXPECT_EQ(bar->extrapolated_hours, route->error_bar->extrapolated_hours);
  }
  const SampleBar summary = ComputeSampleBar(sample, StudyEstimator(spec));
  EXPECT_EQ(summary.estimator, ErrorEstimator::kLeastSquares);
  EXPECT_EQ(std::isfinite(summary.half_width_hours),
            std::isfinite(route->error_bar->half_width_hours));
  // The same grids in another order give the same bar (stored rows come back in any order).
  StudySample shuffled = sample;
  std::swap(shuffled.grids[0], shuffled.grids[3]);
  auto again = SampleErrorBar(shuffled, ErrorEstimator::kLeastSquares);
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->verdict, bar->verdict);
  // Asked for Celik's GCI: the three finest grids.
  auto gci = SampleErrorBar(sample, ErrorEstimator::kCelikGci);
  ASSERT_TRUE(gci.ok());
  EXPECT_EQ(gci->estimator, ErrorEstimator::kCelikGci);
  EXPECT_EQ(gci->gci.gci_fine, SampleGci(sample)->gci_fine);
}

// In a steady, uniform wind the best path does not depend on time, so scaling every boat speed
// by P scales the voyage time by exactly 1/P on every grid: V_t(P) / V_t(1) = 1/P.
TEST(StudySolve, UniformWindGivesVoyageTimesInverseToTheFactor) {
  const StudySpec spec = OpenSeaSpec("uniform:tws=12,twd=90");
  auto polar = LoadPolar("boeck-v2", WXROUTE_DATA_DIR);
  ASSERT_TRUE(polar.ok()) << polar.status();
  auto weather = MakeWeatherFromSpec(spec.weather, {-25, -15, -155, -145}, 0);
  ASSERT_TRUE(weather.ok()) << weather.status();
  Router router;
  const StudyContext ctx{&*polar, weather->get(), &router, 1, {}};
  std::vector<StudySample> all;
  for (int32_t d = 0; d < DepartureCount(spec.schedule); ++d) {
    auto samples = SolveStudyDeparture(spec, d, ctx);
    ASSERT_TRUE(samples.ok()) << samples.status();
    ASSERT_EQ(samples->size(), spec.factors.size());
    const StudySample& one = (*samples)[1];
    ASSERT_EQ(one.grids.size(), 3u);
    for (const StudySample& s : *samples) {
      EXPECT_TRUE(s.error.empty()) << s.error;
      ASSERT_EQ(s.grids.size(), 3u);
      for (size_t g = 0; g < 3; ++g) {
        EXPECT_DOUBLE_EQ(s.grids[g].dn_nm, spec.ladder_nm[g]);
        ASSERT_TRUE(s.grids[g].reachable);
        const double p = spec.factors[size_t(s.factor)];
        EXPECT_NEAR(s.grids[g].voyage_hours * p, one.grids[g].voyage_hours, 1e-9);
      }
    }
    all.insert(all.end(), samples->begin(), samples->end());
  }
  const StudyStatistics stats = ComputeStudyStatistics(spec, all);
  ASSERT_EQ(stats.factors.size(), 3u);
  for (const FactorStatistics& f : stats.factors) {
    EXPECT_NEAR(f.nondim_mean, 1.0 / f.factor, 1e-9);
    EXPECT_NEAR(f.nondim_sd, 0.0, 1e-9);
    EXPECT_EQ(f.n, 3);
  }
  // The same sample from the same inputs: the unit of work is deterministic.
  auto again = SolveStudyDeparture(spec, 0, ctx);
  ASSERT_TRUE(again.ok());
  EXPECT_EQ((*again)[2].grids[0].voyage_hours, all[2].grids[0].voyage_hours);
  EXPECT_EQ(SolveStudyDeparture(spec, 3, ctx).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(StudySolve, CancelStops) {
  const StudySpec spec = OpenSeaSpec("uniform:tws=12,twd=90");
  auto polar = LoadPolar("boeck-v2", WXROUTE_DATA_DIR);
  auto weather = MakeWeatherFromSpec(spec.weather, {-25, -15, -155, -145}, 0);
  Router router;
  const StudyContext ctx{&*polar, weather->get(), &router, 1, {}};
  CancelToken token;
  token.Cancel();
  EXPECT_EQ(SolveStudyDeparture(spec, 0, ctx, &token).status().code(),
            absl::StatusCode::kCancelled);
}

// Upolu to Moorea over a synthetic field, land off: refinement by 0.75 until the target or the
// budget, and the reason reported.
class AdaptiveTest : public ::testing::Test {
 protected:
  void SetUp() override {
    spec_.start = {-13.917, -171.75};
    spec_.finish = {-17.53, -149.83};
    spec_.schedule = {ParseUtcHours("1985-01-01T00:00Z").value(),
                      ParseUtcHours("1985-01-01T00:00Z").value(), 6};
    spec_.factors = {1.0};
    spec_.ladder_nm = {40, 60, 80};
    spec_.weather = "synthetic:seed=3";
    spec_.land.reset();
    spec_.adaptive.enabled = true;
    spec_ = NormalizedStudySpec(spec_);
    polar_ = std::make_unique<Polar>(*LoadPolar("boeck-v2", WXROUTE_DATA_DIR));
    auto region = router_.Region(StudyRouteRequest(spec_, 0, 0));
    ASSERT_TRUE(region.ok());
    weather_ = *MakeWeatherFromSpec(spec_.weather, *region, spec_.schedule.from_hours);
  }
  StudySample Solve() {
    const StudyContext ctx{polar_.get(), weather_.get(), &router_, 1, {}};
    auto s = SolveStudyDeparture(spec_, 0, ctx);
    EXPECT_TRUE(s.ok()) << s.status();
    return s.ok() ? (*s)[0] : StudySample{};
  }
  int64_t Arcs(double dn) {
    auto g = router_.Grid(GridSpec{spec_.start, spec_.finish, dn, std::nullopt, kDefaultMaxArcs});
    return g.ok() ? (*g)->arc_count() : 0;
  }
  StudySpec spec_;
  std::unique_ptr<Polar> polar_;
  std::shared_ptr<const WeatherSource> weather_;
  Router router_;
};

TEST_F(AdaptiveTest, StopsAtTheArcBudgetAndSaysSo) {
  // Room for 40 * 0.75 = 30 nm and 22.5 nm, not for 16.875 nm.
  spec_.adaptive.target_gci = 1e-9;
  spec_.adaptive.max_arcs = Arcs(22.5);
  ASSERT_GT(Arcs(16.875), spec_.adaptive.max_arcs);
  const StudySample s = Solve();
  EXPECT_EQ(s.stop, RefineStop::kArcBudget) << RefineStopName(s.stop) << " " << s.error;
  ASSERT_EQ(s.grids.size(), 5u);
  EXPECT_DOUBLE_EQ(s.grids[3].dn_nm, 30);
  EXPECT_DOUBLE_EQ(s.grids[4].dn_nm, 22.5);
  EXPECT_DOUBLE_EQ(FinestGrid(s)->dn_nm, 22.5);
  auto gci = SampleGci(s);
  ASSERT_TRUE(gci.ok());
  EXPECT_DOUBLE_EQ(gci->h[0], 22.5);  // the three finest grids
  EXPECT_DOUBLE_EQ(gci->h[2], 40);
}

TEST_F(AdaptiveTest, StopsWhenTheTargetIsMet) {
  spec_.adaptive.target_gci = 0.9;  // any finite GCI meets it
  const StudySample s = Solve();
  if (s.stop == RefineStop::kNoRoute) GTEST_SKIP() << "a coarse grid found no route";
  EXPECT_EQ(s.stop, RefineStop::kTargetMet) << RefineStopName(s.stop);
  auto gci = SampleGci(s);
  ASSERT_TRUE(gci.ok());
  EXPECT_LT(gci->gci_fine, 0.9);
  // No refinement beyond the need: one grid fewer did not meet the target.
  if (s.grids.size() > 3) {
    StudySample fewer = s;
    fewer.grids.pop_back();
    auto before = SampleGci(fewer);
    ASSERT_TRUE(before.ok());
    EXPECT_FALSE(before->gci_fine < 0.9) << before->gci_fine;
  }
}

TEST_F(AdaptiveTest, StopsAfterTheMostRefinements) {
  spec_.adaptive.target_gci = 1e-12;
  spec_.adaptive.max_refinements = 2;
  const StudySample s = Solve();
  EXPECT_EQ(s.stop, RefineStop::kMaxRefinements) << RefineStopName(s.stop);
  ASSERT_EQ(s.grids.size(), 5u);
  EXPECT_DOUBLE_EQ(s.grids[4].dn_nm, 40 * 0.75 * 0.75);
}

// A five-grid ladder's samples carry the least-squares bar, and refinement stops on it: a target
// just above the ladder's own U / V_1 is met without refining, one just below it is not.
TEST_F(AdaptiveTest, AFiveGridLadderStopsOnTheLeastSquaresBar) {
  spec_.ladder_nm = {40, 50, 60, 70, 80};
  spec_ = NormalizedStudySpec(spec_);
  ASSERT_EQ(StudyEstimator(spec_), ErrorEstimator::kLeastSquares);
  spec_.adaptive.enabled = false;
  const StudySample ladder = Solve();
  ASSERT_EQ(ladder.grids.size(), 5u);
  auto bar = SampleErrorBar(ladder, ErrorEstimator::kLeastSquares);
  ASSERT_TRUE(bar.ok()) << bar.status();
  ASSERT_TRUE(bar->least_squares.has_value());
  const double relative = bar->half_width_hours / bar->grids.front().voyage_hours;
  if (!std::isfinite(relative) || relative <= 0) GTEST_SKIP() << "no finite bar: " << bar->verdict;

  spec_.adaptive.enabled = true;
  spec_.adaptive.target_gci = relative * 1.001;
  StudySample s = Solve();
  EXPECT_EQ(s.stop, RefineStop::kTargetMet) << RefineStopName(s.stop);
  EXPECT_EQ(s.grids.size(), 5u);

  spec_.adaptive.target_gci = relative * 0.999;
  spec_.adaptive.max_refinements = 3;
  s = Solve();
  ASSERT_GT(s.grids.size(), 5u) << RefineStopName(s.stop);
  EXPECT_DOUBLE_EQ(s.grids[5].dn_nm, 30);
  if (s.stop == RefineStop::kTargetMet) {
    auto last = SampleErrorBar(s, ErrorEstimator::kLeastSquares);
    ASSERT_TRUE(last.ok());
    EXPECT_LT(last->half_width_hours / last->grids.front().voyage_hours, relative * 0.999);
  } else {
    EXPECT_EQ(s.stop, RefineStop::kMaxRefinements) << RefineStopName(s.stop);
  }
}

}  // namespace
}  // namespace wxroute
