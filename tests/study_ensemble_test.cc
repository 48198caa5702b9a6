// Departure planning in the core (core/study/study_ensemble.h): the checks of an ensemble study's
// spec, its id, identical members against the deterministic study, and every number of the
// ranking and the budget against a hand computation from the per-result values.
#include "core/study/study_ensemble.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "core/common/time_utc.h"
#include "core/polar/polar_catalog.h"
#include "core/study/study_figures.h"
#include "core/weather/weather_spec.h"
#include "tests/study_test_support.h"

namespace wxroute {
namespace {

using ::testing::HasSubstr;

constexpr double kInf = std::numeric_limits<double>::infinity();

using testing_support::OpenSeaSpec;

TEST(EnsembleStudySpec, MembersAreCheckedBeforeAnyWork) {
  StudySpec s = OpenSeaSpec("ens");
  s.members.assign(101, 0);
  for (int i = 0; i < 101; ++i) s.members[size_t(i)] = i;
  Status st = ValidateStudySpec(s);
  EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(st.message(), HasSubstr("at most 100"));
  s.members = {0, 1000};
  EXPECT_THAT(ValidateStudySpec(s).message(), HasSubstr("1000 is not a member number"));
  s.members = {3, 1, 3};
  EXPECT_THAT(ValidateStudySpec(s).message(), HasSubstr("3 appears twice"));
  s.members = {0, 1};
  s.factors = {0.9, 1.1};
  EXPECT_THAT(ValidateStudySpec(s).message(), HasSubstr("factors must include 1"));
  s.factors = {0.9, 1, 1.1};
  EXPECT_TRUE(ValidateStudySpec(s).ok()) << ValidateStudySpec(s);
  EXPECT_EQ(StudyPerformanceFraction(s), 0);  // no 0.95 and 1.05: the term is left out
  s.performance_fraction = 0.05;
  EXPECT_THAT(ValidateStudySpec(s).message(), HasSubstr("needs the factors 0.95 and 1.05"));
  s.performance_fraction = 0.1;
  EXPECT_TRUE(ValidateStudySpec(s).ok());
  EXPECT_DOUBLE_EQ(StudyPerformanceFraction(s), 0.1);
  s.performance_fraction = 0.6;
  EXPECT_THAT(ValidateStudySpec(s).message(), HasSubstr("use 0 to 0.5"));
  s.members.clear();
  s.performance_fraction = 0.1;
  EXPECT_THAT(ValidateStudySpec(s).message(), HasSubstr("for ensemble studies"));
  // The solve limit counts every member.
  s = OpenSeaSpec("ens");
  s.factors = {1};
  s.members = {0, 1, 2, 3};
  EXPECT_EQ(PlannedSolves(s), 3 * 4 * 1 * 3);
  StudyLimits limits;
  limits.max_solves = 35;
  EXPECT_THAT(ValidateStudySpec(s, limits).message(), HasSubstr("3 departures x 4 members"));
}

TEST(EnsembleStudySpec, MembersNameTheStudyAndOldSpecsKeepTheirIds) {
  StudySpec s = OpenSeaSpec("uniform:tws=12,twd=90");
  // study_test's pinned id: a spec without members is the study it was.
  EXPECT_EQ(StudyId(s), "1e36886fa64370b67d9de0b45cb96292");
  EXPECT_EQ(SamplesPerDeparture(s), 3);
  StudySpec e = s;
  e.members = {5, 0, 2};
  EXPECT_NE(StudyId(e), StudyId(s));
  EXPECT_THAT(StudySpecCanonical(e), HasSubstr("|members=0,2,5|pf=0"));
  EXPECT_EQ(SamplesPerDeparture(e), 9);
  StudySpec reordered = s;
  reordered.members = {2, 5, 0};
  EXPECT_EQ(StudyId(reordered), StudyId(e));  // the order does not matter
  StudySpec fewer = s;
  fewer.members = {0, 2};
  EXPECT_NE(StudyId(fewer), StudyId(e));
  StudySpec stated = e;
  stated.performance_fraction = 0.25;
  EXPECT_NE(StudyId(stated), StudyId(e));
}

// Identical members (three copies of one weather) give the deterministic study's samples, no
// spread and the deterministic voyage time as every percentile.
TEST(EnsembleStudySolve, IdenticalMembersGiveTheDeterministicStudy) {
  StudySpec det = OpenSeaSpec("synthetic:seed=7");
  det.factors = {0.95, 1.0, 1.05};
  StudySpec ens = det;
  ens.members = {0, 1, 2};
  auto polar = LoadPolar("boeck-v2", WXROUTE_DATA_DIR);
  ASSERT_TRUE(polar.ok()) << polar.status();
  std::vector<std::shared_ptr<const WeatherSource>> weathers;
  for (int i = 0; i < 3; ++i) {
    auto w = MakeWeatherFromSpec(det.weather, {-25, -15, -155, -145}, det.schedule.from_hours);
    ASSERT_TRUE(w.ok()) << w.status();
    weathers.push_back(*w);
  }
  Router router;
  const StudyContext det_ctx{&*polar, weathers[0].get(), &router, 1, {}};
  StudyContext ens_ctx{&*polar, nullptr, &router, 1, {}};
  for (const auto& w : weathers) ens_ctx.member_weather.push_back(w.get());
  std::vector<StudySample> det_samples, ens_samples;
  for (int32_t d = 0; d < 3; ++d) {
    auto a = SolveStudyDeparture(det, d, det_ctx);
    ASSERT_TRUE(a.ok()) << a.status();
    auto b = SolveStudyDeparture(ens, d, ens_ctx);
    ASSERT_TRUE(b.ok()) << b.status();
    ASSERT_EQ(b->size(), 9u);  // 3 members x 3 factors
    for (const StudySample& s : *b) {
      const StudySample& same = (*a)[size_t(s.factor)];
      ASSERT_EQ(s.grids.size(), same.grids.size());
      for (size_t g = 0; g < s.grids.size(); ++g) {
        EXPECT_EQ(s.grids[g].voyage_hours, same.grids[g].voyage_hours)
            << "departure " << d << " member " << s.member << " factor " << s.factor;
      }
    }
    det_samples.insert(det_samples.end(), a->begin(), a->end());
    ens_samples.insert(ens_samples.end(), b->begin(), b->end());
  }
  // A context without a member's weather is refused, not solved on the wrong weather.
  StudyContext short_ctx = ens_ctx;
  short_ctx.member_weather.pop_back();
  EXPECT_EQ(SolveStudyDeparture(ens, 0, short_ctx).status().code(),
            absl::StatusCode::kInvalidArgument);

  const StudyStatistics det_stats = ComputeStudyStatistics(det, det_samples);
  const EnsembleStudyStatistics st = ComputeEnsembleStudyStatistics(ens, ens_samples);
  ASSERT_EQ(st.departures.size(), 3u);
  ASSERT_EQ(det_stats.departures.size(), 3u);
  for (size_t i = 0; i < 3; ++i) {
    const EnsembleDepartureStatistics& d = st.departures[i];
    const double t = det_stats.departures[i].reference_hours;
    ASSERT_TRUE(std::isfinite(t));
    EXPECT_EQ(d.arrival.arrived, 3);
    EXPECT_EQ(d.arrival.sd_hours, 0);
    EXPECT_EQ(*d.arrival.p10_hours, t);
    EXPECT_EQ(*d.arrival.p50_hours, t);
    EXPECT_EQ(*d.arrival.p90_hours, t);
    EXPECT_EQ(d.budget.weather_hours, 0);
    EXPECT_EQ(d.budget.numerical_hours, det_stats.departures[i].bar.half_width_hours);
  }
  // The control member's samples are the deterministic study's.
  const StudyStatistics control = ComputeStudyStatistics(ens, MemberSamples(ens_samples, 0));
  EXPECT_EQ(control.summary.mean_hours, det_stats.summary.mean_hours);
  EXPECT_EQ(control.summary.samples_ignored, 0);
}

// ---- Every number against a hand computation ----

// Ladder 10, 20, 40 nm (r = 2) with V_t = T, T + d, T + 5 d: the observed order is exactly 2,
// so Celik's GCI_fine = 1.25 (d / T) / (2^2 - 1) and the half-width U = GCI_fine T = 1.25 d / 3.
StudySample Sample(int32_t departure, int32_t member, int32_t factor, double t, double d) {
  StudySample s;
  s.departure = departure;
  s.member = member;
  s.factor = factor;
  for (const auto& [dn, v] : {std::pair{10.0, t}, {20.0, t + d}, {40.0, t + 5 * d}}) {
    StudyGridResult g;
    g.dn_nm = dn;
    g.reachable = true;
    g.voyage_hours = v;
    s.grids.push_back(g);
  }
  return s;
}

double U(double d) { return 1.25 * d / 3; }

// Type 7 by hand is written out in each expectation below.
class EnsembleStudyHand : public ::testing::Test {
 protected:
  void SetUp() override {
    spec_.start = {-20.0, -150.0};
    spec_.finish = {-19.2, -149.3};
    t0_ = ParseUtcHours("2000-07-01T00:00Z").value();
    spec_.schedule = {t0_, t0_ + 2, 1};  // departures at t0, t0 + 1 h, t0 + 2 h
    spec_.factors = {0.95, 1.0, 1.05};
    spec_.ladder_nm = {10, 20, 40};
    spec_.estimator = ErrorEstimator::kCelikGci;
    spec_.weather = "ens";
    spec_.members = {9, 0, 3, 5};  // sorted: 0, 3, 5, 9 (indices 0..3)
    spec_ = NormalizedStudySpec(spec_);
    const double d[4] = {0.3, 0.6, 0.9, 1.2};
    // Departure 0: P = 1 times 10, 12, 11, 15.
    const double t_dep0[4] = {10, 12, 11, 15};
    // Departure 2: 5, 6, 7, 20 (a late member).
    const double t_dep2[4] = {5, 6, 7, 20};
    for (int32_t m = 0; m < 4; ++m) {
      samples_.push_back(Sample(0, m, 1, t_dep0[m], d[m]));
      samples_.push_back(Sample(2, m, 1, t_dep2[m], d[m]));
      // Other members' P +- f samples: stored, not read by the budget (the control's are).
      if (m > 0) {
        for (int32_t dep : {0, 1, 2}) {
          samples_.push_back(Sample(dep, m, 0, 100, 1));
          samples_.push_back(Sample(dep, m, 2, 100, 1));
        }
      }
    }
    // The control at P = 0.95 and 1.05.
    samples_.push_back(Sample(0, 0, 0, 10.5, 0.3));
    samples_.push_back(Sample(0, 0, 2, 9.6, 0.3));
    samples_.push_back(Sample(1, 0, 0, 9.4, 0.3));
    samples_.push_back(Sample(1, 0, 2, 8.6, 0.3));
    samples_.push_back(Sample(2, 0, 0, 5.2, 0.3));
    samples_.push_back(Sample(2, 0, 2, 4.8, 0.3));
    // Departure 1: members 0 and 1 arrive (9, 10); member 2 finds no route on the finest grid;
    // member 3's solve failed.
    samples_.push_back(Sample(1, 0, 1, 9, d[0]));
    samples_.push_back(Sample(1, 1, 1, 10, d[1]));
    StudySample none = Sample(1, 2, 1, 8, d[2]);
    none.grids[0].reachable = false;
    none.grids[0].voyage_hours = kInf;
    samples_.push_back(none);
    StudySample failed;
    failed.departure = 1;
    failed.member = 3;
    failed.factor = 1;
    failed.error = "the weather ends at 2000-07-01T05:00Z, before the arrival";
    samples_.push_back(failed);
    // A repeat and an index outside the members: ignored.
    samples_.push_back(Sample(0, 0, 1, 99, 9));
    samples_.push_back(Sample(0, 4, 1, 99, 9));
  }
  StudySpec spec_;
  double t0_ = 0;
  std::vector<StudySample> samples_;
};

TEST_F(EnsembleStudyHand, EveryNumberOfTheReportIsTheHandComputation) {
  const EnsembleStudyStatistics st = ComputeEnsembleStudyStatistics(spec_, samples_);
  EXPECT_EQ(st.member_numbers, (std::vector<int>{0, 3, 5, 9}));
  EXPECT_EQ(st.nominal_factor, 1);
  EXPECT_DOUBLE_EQ(st.performance_fraction, 0.05);  // 0.95 and 1.05 are among the factors
  EXPECT_EQ(st.low_factor, 0);
  EXPECT_EQ(st.high_factor, 2);
  EXPECT_EQ(st.samples_ignored, 2);
  ASSERT_EQ(st.departures.size(), 3u);
  constexpr double kTol = 1e-9;

  // Departure 0: sorted 10, 11, 12, 15. P10: h = 0.3 -> 10 + 0.3 (11 - 10) = 10.3; P50: h = 1.5
  // -> 11.5; P90: h = 2.7 -> 12 + 0.7 (15 - 12) = 14.1. Mean 12, sd sqrt(14 / 3).
  const EnsembleDepartureStatistics& a = st.departures[0];
  EXPECT_EQ(a.arrival.members, 4);
  EXPECT_EQ(a.arrival.arrived, 4);
  EXPECT_NEAR(a.arrival.mean_hours, 12, kTol);
  EXPECT_NEAR(a.arrival.sd_hours, std::sqrt(14.0 / 3), kTol);
  EXPECT_NEAR(*a.arrival.p10_hours, 10.3, kTol);
  EXPECT_NEAR(*a.arrival.p50_hours, 11.5, kTol);
  EXPECT_NEAR(*a.arrival.p90_hours, 14.1, kTol);
  EXPECT_NEAR(a.p50_arrival_hours, t0_ + 11.5, kTol);
  EXPECT_NEAR(a.p90_arrival_hours, t0_ + 14.1, kTol);
  // Numerical: the median of U = 1.25 d / 3 over d = 0.3, 0.6, 0.9, 1.2 -> (U(0.6) + U(0.9)) / 2.
  for (int m = 0; m < 4; ++m) {
    EXPECT_NEAR(a.members[size_t(m)].half_width_hours, U(0.3 * (m + 1)), kTol) << m;
  }
  EXPECT_NEAR(a.budget.numerical_hours, (U(0.6) + U(0.9)) / 2, kTol);
  // Performance: the control at 0.95 and 1.05, |10.5 - 9.6| / 2.
  EXPECT_NEAR(a.performance_low_hours, 10.5, kTol);
  EXPECT_NEAR(a.performance_high_hours, 9.6, kTol);
  EXPECT_NEAR(a.budget.performance_hours, 0.45, kTol);
  // Weather: (14.1 - 10.3) / 2.
  EXPECT_NEAR(a.budget.weather_hours, 1.9, kTol);
  EXPECT_EQ(a.budget.dominant, "weather");

  // Departure 1: 9, 10 arrive, two do not (sorted 9, 10, inf, inf). P10: h = 0.3 -> 9.3; P50
  // (h = 1.5) and P90 need a member that did not arrive: none. Numerical: median of U(0.3),
  // U(0.6); performance |9.4 - 8.6| / 2 = 0.4 dominates.
  const EnsembleDepartureStatistics& b = st.departures[1];
  EXPECT_EQ(b.arrival.arrived, 2);
  EXPECT_NEAR(*b.arrival.p10_hours, 9.3, kTol);
  EXPECT_FALSE(b.arrival.p50_hours.has_value());
  EXPECT_FALSE(b.arrival.p90_hours.has_value());
  EXPECT_TRUE(std::isnan(b.budget.weather_hours));
  EXPECT_NEAR(b.budget.numerical_hours, (U(0.3) + U(0.6)) / 2, kTol);
  EXPECT_NEAR(b.budget.performance_hours, 0.4, kTol);
  EXPECT_EQ(b.budget.dominant, "performance");
  EXPECT_EQ(b.rank_p50, 0);
  EXPECT_EQ(b.rank_p90, 0);
  EXPECT_FALSE(b.members[2].arrived);
  EXPECT_THAT(b.members[2].why, HasSubstr("no route on the finest grid (d_n 10 nm)"));
  EXPECT_FALSE(b.members[3].arrived);
  EXPECT_EQ(b.members[3].number, 9);
  EXPECT_THAT(b.members[3].why, HasSubstr("the weather ends"));

  // Departure 2 (t0 + 2 h): sorted 5, 6, 7, 20: P10 5.3, P50 6.5, P90 7 + 0.7 x 13 = 16.1.
  const EnsembleDepartureStatistics& c = st.departures[2];
  EXPECT_NEAR(*c.arrival.p10_hours, 5.3, kTol);
  EXPECT_NEAR(*c.arrival.p50_hours, 6.5, kTol);
  EXPECT_NEAR(*c.arrival.p90_hours, 16.1, kTol);
  EXPECT_NEAR(c.budget.weather_hours, 5.4, kTol);
  EXPECT_NEAR(c.budget.performance_hours, 0.2, kTol);
  EXPECT_NEAR(c.budget.numerical_hours, (U(0.6) + U(0.9)) / 2, kTol);

  // Ranking: P50 arrivals t0 + 11.5 (dep 0) and t0 + 2 + 6.5 = t0 + 8.5 (dep 2): dep 2 first;
  // P90 arrivals t0 + 14.1 and t0 + 18.1: dep 0 first.
  EXPECT_EQ(st.by_p50, (std::vector<size_t>{2, 0}));
  EXPECT_EQ(st.by_p90, (std::vector<size_t>{0, 2}));
  EXPECT_EQ(c.rank_p50, 1);
  EXPECT_EQ(a.rank_p50, 2);
  EXPECT_EQ(a.rank_p90, 1);
  EXPECT_EQ(c.rank_p90, 2);

  // Summary: medians over departures. Numerical of (U(.6)+U(.9))/2, (U(.3)+U(.6))/2 and the
  // first again; performance of 0.45, 0.4, 0.2 -> 0.4; weather of 1.9 and 5.4 -> 3.65.
  EXPECT_NEAR(st.summary.numerical_hours, (U(0.6) + U(0.9)) / 2, kTol);
  EXPECT_NEAR(st.summary.performance_hours, 0.4, kTol);
  EXPECT_NEAR(st.summary.weather_hours, 3.65, kTol);
  EXPECT_EQ(st.summary.dominant, "weather");
  EXPECT_THAT(st.summary.verdict, HasSubstr("weather dominates"));

  // The tables carry the same numbers.
  const std::string ranking = EnsembleRankingCsv(st);
  EXPECT_THAT(ranking, HasSubstr("1,2,2,2000-07-01T02:00Z,4,4,9.5000,7.0475,5.3000,6.5000,"
                                 "16.1000,2000-07-01T08:30Z,2000-07-01T18:06Z\n"));
  EXPECT_THAT(ranking, HasSubstr(",,1,2000-07-01T01:00Z,4,2,"));  // unranked, last
  const std::string budget = EnsembleBudgetCsv(st);
  EXPECT_THAT(budget, HasSubstr("0,2000-07-01T00:00Z,0.3125,0.4500,1.9000,weather,0.050000,"
                                "10.5000,9.6000\n"));
  EXPECT_THAT(budget, HasSubstr("summary,,0.3125,0.4000,3.6500,weather,0.050000,,\n"));
  const std::string members = EnsembleMembersCsv(st);
  EXPECT_THAT(members, HasSubstr("1,2000-07-01T01:00Z,3,9,0,,,\"the weather ends at "
                                 "2000-07-01T05:00Z, before the arrival\"\n"));
  const std::string text = EnsembleReportText(st);
  EXPECT_THAT(text, HasSubstr("Departures by P50 arrival (2 ranked of 3)"));
  EXPECT_THAT(text, HasSubstr("member 5: no route on the finest grid"));

  // The figure: one point per arrived member, a P10-P90 bar for departures 0 and 2.
  const StudyFigure fig = EnsembleArrivalFigure(spec_, st);
  EXPECT_EQ(fig.name, "arrival_by_departure");
  EXPECT_THAT(fig.svg, HasSubstr("<svg"));
  EXPECT_THAT(fig.svg, HasSubstr("Arrival distribution per departure"));
  size_t circles = 0;
  for (size_t p = fig.svg.find("<circle"); p != std::string::npos;
       p = fig.svg.find("<circle", p + 1)) {
    ++circles;
  }
  EXPECT_EQ(circles, 10u);  // 4 + 2 + 4 arrived members
  // Its CSV: one row per present member (12) and the header.
  EXPECT_EQ(std::count(fig.csv.begin(), fig.csv.end(), '\n'), 13);
}

TEST_F(EnsembleStudyHand, AStudyWithNoResultsYetHasAnEmptyReport) {
  const EnsembleStudyStatistics st = ComputeEnsembleStudyStatistics(spec_, {});
  EXPECT_TRUE(st.departures.empty());
  EXPECT_TRUE(st.by_p50.empty());
  EXPECT_EQ(st.summary.dominant, "");
  EXPECT_THAT(EnsembleArrivalFigure(spec_, st).svg, HasSubstr("no data yet"));
}

}  // namespace
}  // namespace wxroute
