// Statistics of uncertainty studies (core/study/study_stats.h) on small hand-built samples whose
// means and standard deviations are worked out by hand in the comments, and the NASA NPARC GCI
// vector (docs/paper-method.md §4) inside a sample. Tolerances: 1e-9 relative for sums of a few
// exact decimals; 5e-7 (half a unit in the last published digit) for the NASA numbers.
#include "core/study/study_stats.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "core/gci/least_squares.h"

namespace wxroute {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

StudySpec MakeSpec(std::vector<double> factors, int departures, double every_hours = 6) {
  StudySpec spec;
  spec.start = {-13.8, -171.8};
  spec.finish = {-17.5, -149.8};
  spec.schedule.from_hours = 131496;  // 1985-01-01T00Z
  spec.schedule.every_hours = every_hours;
  spec.schedule.to_hours = spec.schedule.from_hours + every_hours * (departures - 1);
  spec.factors = std::move(factors);
  spec.ladder_nm = {10, 15, 20};
  spec.weather = "synthetic:seed=1";
  return spec;
}

// A sample with one grid per (dn, hours); +inf hours is a grid that found no route.
StudySample MakeSample(int32_t departure, int32_t factor, std::vector<double> dn,
                       std::vector<double> hours) {
  StudySample s;
  s.departure = departure;
  s.factor = factor;
  for (size_t i = 0; i < dn.size(); ++i) {
    StudyGridResult g;
    g.dn_nm = dn[i];
    g.reachable = std::isfinite(hours[i]);
    g.voyage_hours = hours[i];
    g.arcs = 1000;
    s.grids.push_back(g);
  }
  return s;
}

// One grid at d_n = 10 nm: V_t without a GCI.
StudySample OneGrid(int32_t departure, int32_t factor, double hours) {
  return MakeSample(departure, factor, {10}, {hours});
}

StudySample Failed(int32_t departure, int32_t factor) {
  StudySample s;
  s.departure = departure;
  s.factor = factor;
  s.error = "weather does not cover the departure";
  return s;
}

// Factors {0.9, 1.0, 1.1}, four departures.
//   P = 1.0: 100, 110, 120, 130.  mean 115; deviations -15, -5, 5, 15, squares 500,
//            sd = sqrt(500 / 3) = 12.909944487.
//   P = 0.9: 1.1 x the above: 110, 121, 132, 143. mean 126.5, sd 1.1 x 12.909944487 =
//            14.200938936; non-dimensional 1.1 every time: mean 1.1, sd 0.
//   P = 1.1: 90, 100, failed, no route. mean 95, sd = sqrt((25 + 25) / 1) = 7.071067812,
//            min 90, max 100; non-dimensional 90/100 = 0.9 and 100/110 = 0.909090909:
//            mean 0.904545455, sd = |0.9 - 0.909090909| / sqrt(2) = 0.006428243.
std::vector<StudySample> FourDepartures() {
  std::vector<StudySample> s;
  const double ref[] = {100, 110, 120, 130};
  for (int d = 0; d < 4; ++d) {
    s.push_back(OneGrid(d, 1, ref[d]));
    s.push_back(OneGrid(d, 0, 1.1 * ref[d]));
  }
  s.push_back(OneGrid(0, 2, 90));
  s.push_back(OneGrid(1, 2, 100));
  s.push_back(Failed(2, 2));
  s.push_back(MakeSample(3, 2, {10}, {kInf}));
  std::reverse(s.begin(), s.end());  // the order of the samples must not matter
  return s;
}

void ExpectRel(double actual, double expected, double rel = 1e-9) {
  EXPECT_NEAR(actual, expected, rel * std::max(1.0, std::fabs(expected)));
}

TEST(StudyStatsTest, PerFactorMeansAndDeviationsByHand) {
  const StudySpec spec = MakeSpec({0.9, 1.0, 1.1}, 4);
  const StudyStatistics st = ComputeStudyStatistics(spec, FourDepartures());
  EXPECT_EQ(st.reference_factor_index, 1);
  EXPECT_DOUBLE_EQ(st.reference_factor, 1.0);
  EXPECT_TRUE(st.reference_is_one);
  ASSERT_EQ(st.factors.size(), 3u);

  const FactorStatistics& f09 = st.factors[0];
  EXPECT_DOUBLE_EQ(f09.factor, 0.9);
  EXPECT_EQ(f09.n, 4);
  EXPECT_EQ(f09.unreachable, 0);
  EXPECT_EQ(f09.failed, 0);
  ExpectRel(f09.mean_hours, 126.5);
  ExpectRel(f09.sd_hours, 14.200938936);
  ExpectRel(f09.min_hours, 110);
  ExpectRel(f09.max_hours, 143);
  EXPECT_EQ(f09.nondim_n, 4);
  ExpectRel(f09.nondim_mean, 1.1);
  EXPECT_NEAR(f09.nondim_sd, 0.0, 1e-12);

  const FactorStatistics& f10 = st.factors[1];
  EXPECT_EQ(f10.n, 4);
  ExpectRel(f10.mean_hours, 115);
  ExpectRel(f10.sd_hours, 12.909944487);
  EXPECT_EQ(f10.nondim_n, 4);
  EXPECT_DOUBLE_EQ(f10.nondim_mean, 1.0);
  EXPECT_DOUBLE_EQ(f10.nondim_sd, 0.0);

  const FactorStatistics& f11 = st.factors[2];
  EXPECT_EQ(f11.n, 2);
  EXPECT_EQ(f11.unreachable, 1);
  EXPECT_EQ(f11.failed, 1);
  ExpectRel(f11.mean_hours, 95);
  ExpectRel(f11.sd_hours, 7.071067812);
  ExpectRel(f11.min_hours, 90);
  ExpectRel(f11.max_hours, 100);
  EXPECT_EQ(f11.nondim_n, 2);
  ExpectRel(f11.nondim_mean, 0.904545455);
  ExpectRel(f11.nondim_sd, 0.006428243, 1e-8);

  // One grid per sample: no GCI anywhere.
  for (const FactorStatistics& f : st.factors) {
    EXPECT_EQ(f.gci_n, 0);
    EXPECT_TRUE(std::isnan(f.mean_gci_fine));
    EXPECT_TRUE(std::isnan(f.mean_error_hours));
  }

  ASSERT_EQ(st.departures.size(), 4u);
  for (int d = 0; d < 4; ++d) {
    const DepartureStatistics& dep = st.departures[static_cast<size_t>(d)];
    EXPECT_EQ(dep.index, d);
    EXPECT_DOUBLE_EQ(dep.departure_hours, 131496 + 6.0 * d);
    EXPECT_DOUBLE_EQ(dep.reference_hours, 100 + 10.0 * d);
    ASSERT_EQ(dep.nondim.size(), 3u);
    ExpectRel(dep.nondim[0], 1.1);
    EXPECT_DOUBLE_EQ(dep.nondim[1], 1.0);
    EXPECT_FALSE(dep.has_gci_analysis);
    EXPECT_TRUE(std::isnan(dep.gci_fine));
    EXPECT_EQ(dep.reachable_grids, 1);
  }
  ExpectRel(st.departures[0].nondim[2], 0.9);
  ExpectRel(st.departures[1].nondim[2], 100.0 / 110.0);
  EXPECT_TRUE(std::isnan(st.departures[2].nondim[2]));  // failed
  EXPECT_TRUE(std::isnan(st.departures[3].nondim[2]));  // no route

  const StudySummary& s = st.summary;
  EXPECT_EQ(s.departures, 4);
  EXPECT_EQ(s.samples_expected, 12);
  EXPECT_EQ(s.samples_present, 12);
  EXPECT_EQ(s.samples_failed, 1);
  EXPECT_EQ(s.samples_ignored, 0);
  EXPECT_EQ(s.reference_reachable, 4);
  ExpectRel(s.mean_hours, 115);
  EXPECT_EQ(s.departures_with_gci, 0);
  EXPECT_TRUE(std::isnan(s.monotone_order_above_one_share));
  EXPECT_TRUE(std::isnan(s.mean_gci_fine));
  EXPECT_TRUE(std::isnan(s.median_gci_fine));
}

TEST(StudyStatsTest, ReferenceFactorIsOneOrTheNearest) {
  EXPECT_EQ(ReferenceFactorIndex({}), -1);
  EXPECT_EQ(ReferenceFactorIndex({0.5, 1.0, 1.5}), 1);
  EXPECT_EQ(ReferenceFactorIndex({0.5, 1.0 + 1e-10, 1.5}), 1);
  EXPECT_EQ(ReferenceFactorIndex({0.8, 0.95, 1.04}), 2);  // |0.04| < |0.05|
  EXPECT_EQ(ReferenceFactorIndex({0.9, 1.1}), 0);         // a tie: the first

  // Without 1.0 the non-dimensional time divides by the nearest factor, here 1.04.
  const StudySpec spec = MakeSpec({0.8, 0.95, 1.04}, 1);
  const StudyStatistics st =
      ComputeStudyStatistics(spec, {OneGrid(0, 0, 130), OneGrid(0, 1, 104), OneGrid(0, 2, 100)});
  EXPECT_EQ(st.reference_factor_index, 2);
  EXPECT_DOUBLE_EQ(st.reference_factor, 1.04);
  EXPECT_FALSE(st.reference_is_one);
  ASSERT_EQ(st.departures.size(), 1u);
  ExpectRel(st.departures[0].nondim[0], 1.3);
  ExpectRel(st.departures[0].nondim[1], 1.04);
  EXPECT_DOUBLE_EQ(st.departures[0].nondim[2], 1.0);
}

// The NASA NPARC example as the three grids of one reference sample (h = 1, 2, 4 "nm",
// V = 0.97050, 0.96854, 0.96178 "hours", given coarsest first to check the order does not
// matter): p = 1.786170, V_ext = 0.971300, GCI_fine = 0.001031.
TEST(StudyStatsTest, DepartureGciMatchesNasaExample) {
  const StudySpec spec = MakeSpec({1.0}, 1);
  const StudyStatistics st =
      ComputeStudyStatistics(spec, {MakeSample(0, 0, {4, 1, 2}, {0.96178, 0.97050, 0.96854})});
  ASSERT_EQ(st.departures.size(), 1u);
  const DepartureStatistics& d = st.departures[0];
  EXPECT_DOUBLE_EQ(d.reference_hours, 0.97050);  // the finest grid's V_t
  EXPECT_TRUE(d.has_gci_analysis);
  EXPECT_EQ(d.convergence, ConvergenceCase::kMonotone);
  EXPECT_NEAR(d.order, 1.786170, 5e-7);
  EXPECT_NEAR(d.gci_fine, 0.001031, 5e-7);
  EXPECT_NEAR(d.extrapolated_hours, 0.971300, 5e-7);
  EXPECT_NEAR(d.error_hours, 0.001031 * 0.97050, 5e-7 * 0.97050);
  EXPECT_EQ(d.reachable_grids, 3);

  const FactorStatistics& f = st.factors[0];
  EXPECT_EQ(f.gci_n, 1);
  EXPECT_NEAR(f.mean_gci_fine, 0.001031, 5e-7);
  EXPECT_NEAR(f.mean_error_hours, 0.001031 * 0.97050, 5e-7 * 0.97050);

  const StudySummary& s = st.summary;
  EXPECT_EQ(s.departures_with_gci_analysis, 1);
  EXPECT_EQ(s.departures_with_gci, 1);
  EXPECT_DOUBLE_EQ(s.monotone_order_above_one_share, 1.0);  // p = 1.79 > 1
  EXPECT_EQ(s.convergence_counts[static_cast<size_t>(ConvergenceCase::kMonotone)], 1);
  EXPECT_NEAR(s.mean_gci_fine, 0.001031, 5e-7);
  EXPECT_NEAR(s.median_gci_fine, 0.001031, 5e-7);
}

// A least-squares study (five grids): each sample's bar from the estimator a route uses.
//   0: V = 100 + 0.5 h on h = 10 .. 20: the power fit finds p = 1 and phi_0 = 100 with no
//      scatter, so Fs = 1.25 and U = 1.25 x |105 - 100| = 6.25 h (class good), 5.952 % of V_1;
//   1: 200 h on every grid: U = 0 with a warning (grids_agree), not trusted;
//   2: no route on the coarsest grid: no bar (no_route);
//   3: failed: no bar (failed), not a departure with a bar analysis;
//   4: scattered 100, 103, 99, 104, 98 h: whatever EstimateLeastSquaresUncertainty says.
TEST(StudyStatsTest, LeastSquaresStudyReportsTheEstimatorsNumbers) {
  StudySpec spec = MakeSpec({1.0, 1.2}, 5);
  const std::vector<double> h = {10, 12.5, 15, 17.5, 20};
  spec.ladder_nm = h;
  ASSERT_EQ(StudyEstimator(spec), ErrorEstimator::kLeastSquares);
  const std::vector<double> noisy = {100, 103, 99, 104, 98};
  std::vector<StudySample> samples = {
      MakeSample(0, 0, h, {105, 106.25, 107.5, 108.75, 110}),
      MakeSample(1, 0, h, {200, 200, 200, 200, 200}),
      MakeSample(2, 0, h, {105, 106, 107, 108, kInf}),
      Failed(3, 0),
      MakeSample(4, 0, h, noisy),
      MakeSample(0, 1, h, {87.5, 88.5, 89.6, 90.5, 91.7}),
  };
  const StudyStatistics st = ComputeStudyStatistics(spec, samples);
  ASSERT_EQ(st.departures.size(), 5u);
  const DepartureStatistics& d0 = st.departures[0];
  ASSERT_TRUE(d0.has_bar);
  EXPECT_EQ(d0.bar.estimator, ErrorEstimator::kLeastSquares);
  EXPECT_EQ(d0.bar.bar_class, BarClass::kGood);
  EXPECT_EQ(d0.bar.fit, ErrorFit::kPower);
  EXPECT_NEAR(d0.bar.order, 1.0, 1e-6);
  EXPECT_NEAR(d0.bar.half_width_hours, 6.25, 1e-6);
  EXPECT_NEAR(d0.bar.extrapolated_hours, 100, 1e-6);
  EXPECT_DOUBLE_EQ(d0.bar.safety_factor, 1.25);
  // The Celik columns are still there, from the three finest grids.
  EXPECT_TRUE(d0.has_gci_analysis);
  EXPECT_EQ(d0.convergence, ConvergenceCase::kMonotone);

  EXPECT_EQ(st.departures[1].bar.bar_class, BarClass::kGridsAgree);
  EXPECT_DOUBLE_EQ(st.departures[1].bar.half_width_hours, 0.0);
  EXPECT_EQ(st.departures[2].bar.bar_class, BarClass::kNoBar);
  EXPECT_EQ(st.departures[2].bar.no_bar, NoBarReason::kNoRoute);
  EXPECT_TRUE(std::isnan(st.departures[2].bar.half_width_hours));
  EXPECT_FALSE(st.departures[3].has_bar);

  auto direct = EstimateLeastSquaresUncertainty(h, noisy, "h");
  ASSERT_TRUE(direct.ok()) << direct.status();
  ASSERT_TRUE(direct->bound_available);
  const SampleBar& b4 = st.departures[4].bar;
  EXPECT_DOUBLE_EQ(b4.half_width_hours, direct->uncertainty);
  EXPECT_EQ(b4.fit, direct->fit);
  EXPECT_EQ(b4.bar_class, direct->scatter_dominated      ? BarClass::kScatterDominated
                          : direct->safety_factor > 1.25 ? BarClass::kSafetyFactor3
                                                         : BarClass::kGood);

  const StudySummary& s = st.summary;
  EXPECT_EQ(s.estimator, ErrorEstimator::kLeastSquares);
  EXPECT_EQ(s.departures_with_bar_analysis, 4);  // 0, 1, 2, 4
  EXPECT_EQ(s.departures_with_bar, 3);           // 0, 1, 4
  EXPECT_EQ(s.bar_class_counts[size_t(BarClass::kNoBar)], 1);
  EXPECT_EQ(s.bar_class_counts[size_t(BarClass::kGridsAgree)], 1);
  EXPECT_EQ(s.bar_class_counts[size_t(b4.bar_class)], b4.bar_class == BarClass::kGood ? 2 : 1);
  int64_t fits = 0;
  for (int64_t n : s.fit_counts) fits += n;
  EXPECT_EQ(fits, 3);
  EXPECT_EQ(s.fit_counts[size_t(ErrorFit::kNone)], 1);  // grids_agree: no fit
  const std::vector<double> fractions = {6.25 / 105, 0.0, direct->uncertainty / 100};
  ExpectRel(s.mean_half_width_fraction, (fractions[0] + fractions[1] + fractions[2]) / 3);
  ExpectRel(s.mean_half_width_hours, (6.25 + 0 + direct->uncertainty) / 3);
  ExpectRel(s.median_half_width_hours, std::min(6.25, direct->uncertainty));
  const bool four_trusted = b4.bar_class == BarClass::kGood;
  EXPECT_EQ(s.departures_bar_trusted, four_trusted ? 2 : 1);
  if (!four_trusted) ExpectRel(s.trusted_mean_half_width_fraction, 6.25 / 105);
  // Every sample present, by reason for no bar: 4 with one, 1 no route, 1 failed.
  EXPECT_EQ(s.samples_no_bar[size_t(NoBarReason::kNone)], 4);
  EXPECT_EQ(s.samples_no_bar[size_t(NoBarReason::kNoRoute)], 1);
  EXPECT_EQ(s.samples_no_bar[size_t(NoBarReason::kFailed)], 1);
  // Per factor: the reachable samples with a bar.
  EXPECT_EQ(st.factors[0].bar_n, 3);
  ExpectRel(st.factors[0].mean_half_width_hours, (6.25 + 0 + direct->uncertainty) / 3);
  EXPECT_EQ(st.factors[1].bar_n, 1);
  EXPECT_GT(st.factors[1].mean_half_width_fraction, 0);
}

// A three-grid study uses Celik's GCI for its bars: U = GCI_fine V_1, trusted when monotone with
// a plausible order.
TEST(StudyStatsTest, ThreeGridStudyBarsAreTheGci) {
  const StudySpec spec = MakeSpec({1.0}, 2);
  ASSERT_EQ(StudyEstimator(spec), ErrorEstimator::kCelikGci);
  const StudyStatistics st =
      ComputeStudyStatistics(spec, {MakeSample(0, 0, {4, 1, 2}, {0.96178, 0.97050, 0.96854}),
                                    MakeSample(1, 0, {10, 15, 20}, {100, 100, 101})});
  const SampleBar& b = st.departures[0].bar;
  EXPECT_EQ(b.estimator, ErrorEstimator::kCelikGci);
  EXPECT_EQ(b.bar_class, BarClass::kGciTrusted);
  EXPECT_NEAR(b.half_width_hours, 0.001031 * 0.97050, 5e-7 * 0.97050);
  EXPECT_EQ(st.departures[1].bar.bar_class, BarClass::kGciUntrusted);  // degenerate
  EXPECT_EQ(st.summary.departures_bar_trusted, st.summary.departures_trusted);
  EXPECT_EQ(st.summary.departures_bar_trusted, 1);
  EXPECT_NEAR(st.summary.trusted_mean_half_width_fraction, st.summary.trusted_mean_gci_fine, 1e-12);
}

// Departures of every GCI case, at the reference factor (the only factor):
//   0: the NASA vector, monotone, GCI_fine 0.001031, error 0.001031 x 0.9705 = 0.00100059 h;
//   1: 100, 100, 101 h: e21 = 0, degenerate; GCI_fine is the spread bound of gci.h,
//      1.25 x max(|e21|, |e32|) / V1 = 1.25 x 1 / 100 = 0.0125; error 1.25 h;
//   2: 200, 200, 202 h: degenerate, GCI_fine 1.25 x 2 / 200 = 0.0125; error 2.5 h;
//   3: 50 h on the finest grid, no route on the coarsest: no_route, no GCI_fine;
//   4: one grid only (80 h): no GCI analysis at all;
//   5: failed.
// Over the three GCIs: mean (0.001031 + 0.0125 + 0.0125) / 3 = 0.008677, median 0.0125,
// mean error (0.00100059 + 1.25 + 2.5) / 3 = 1.25033353 h; monotone with p > 1: 1 of 3.
// Mean V_t over the five reachable departures: (0.9705 + 100 + 200 + 50 + 80) / 5 = 86.1941.
TEST(StudyStatsTest, SummaryCountsCasesAndTakesMedian) {
  const StudySpec spec = MakeSpec({1.0}, 6);
  const std::vector<double> ladder = {1, 2, 4};
  const StudyStatistics st = ComputeStudyStatistics(
      spec, {MakeSample(0, 0, ladder, {0.97050, 0.96854, 0.96178}),
             MakeSample(1, 0, ladder, {100, 100, 101}), MakeSample(2, 0, ladder, {200, 200, 202}),
             MakeSample(3, 0, ladder, {50, 52, kInf}), OneGrid(4, 0, 80), Failed(5, 0)});
  ASSERT_EQ(st.departures.size(), 6u);
  EXPECT_EQ(st.departures[1].convergence, ConvergenceCase::kDegenerate);
  EXPECT_NEAR(st.departures[1].gci_fine, 0.0125, 1e-12);
  EXPECT_NEAR(st.departures[2].error_hours, 2.5, 1e-9);
  EXPECT_TRUE(st.departures[3].has_gci_analysis);
  EXPECT_EQ(st.departures[3].convergence, ConvergenceCase::kNoRoute);
  EXPECT_TRUE(std::isnan(st.departures[3].gci_fine));
  EXPECT_DOUBLE_EQ(st.departures[3].reference_hours, 50);
  EXPECT_EQ(st.departures[3].reachable_grids, 2);
  EXPECT_FALSE(st.departures[4].has_gci_analysis);
  EXPECT_FALSE(st.departures[5].has_gci_analysis);
  EXPECT_TRUE(std::isnan(st.departures[5].reference_hours));

  const StudySummary& s = st.summary;
  EXPECT_EQ(s.departures_with_gci_analysis, 4);
  EXPECT_EQ(s.departures_with_gci, 3);
  EXPECT_EQ(s.convergence_counts[static_cast<size_t>(ConvergenceCase::kMonotone)], 1);
  EXPECT_EQ(s.convergence_counts[static_cast<size_t>(ConvergenceCase::kDegenerate)], 2);
  EXPECT_EQ(s.convergence_counts[static_cast<size_t>(ConvergenceCase::kNoRoute)], 1);
  EXPECT_EQ(s.convergence_counts[static_cast<size_t>(ConvergenceCase::kOscillatory)], 0);
  EXPECT_NEAR(s.monotone_order_above_one_share, 1.0 / 3.0, 1e-12);
  EXPECT_NEAR(s.mean_gci_fine, 0.008677, 2e-7);
  EXPECT_NEAR(s.median_gci_fine, 0.0125, 1e-12);
  EXPECT_NEAR(s.mean_error_hours, 1.25033353, 1e-6);
  // Monotone with a plausible order (p = 1.79): the NASA departure alone (GCI 0.001031, error
  // 0.001031 x 0.9705 h).
  EXPECT_EQ(s.departures_trusted, 1);
  EXPECT_NEAR(s.trusted_mean_gci_fine, 0.001031, 5e-7);
  EXPECT_NEAR(s.trusted_median_gci_fine, 0.001031, 5e-7);
  EXPECT_NEAR(s.trusted_mean_error_hours, 0.00100059, 1e-6);
  EXPECT_EQ(s.reference_reachable, 5);
  EXPECT_NEAR(s.mean_hours, 86.1941, 1e-9);
  EXPECT_EQ(s.samples_expected, 6);
  EXPECT_EQ(s.samples_present, 6);
  EXPECT_EQ(s.samples_failed, 1);
  // The factor's GCI mean is over the same three samples.
  EXPECT_EQ(st.factors[0].gci_n, 3);
  EXPECT_NEAR(st.factors[0].mean_gci_fine, 0.008677, 2e-7);
}

TEST(StudyStatsTest, EmptyInputGivesCountsAndNoValues) {
  const StudySpec spec = MakeSpec({0.9, 1.0}, 3);
  const StudyStatistics st = ComputeStudyStatistics(spec, {});
  EXPECT_EQ(st.reference_factor_index, 1);
  ASSERT_EQ(st.factors.size(), 2u);
  for (const FactorStatistics& f : st.factors) {
    EXPECT_EQ(f.n, 0);
    EXPECT_EQ(f.nondim_n, 0);
    EXPECT_TRUE(std::isnan(f.mean_hours));
    EXPECT_TRUE(std::isnan(f.sd_hours));
    EXPECT_TRUE(std::isnan(f.min_hours));
  }
  EXPECT_TRUE(st.departures.empty());
  EXPECT_EQ(st.summary.departures, 3);
  EXPECT_EQ(st.summary.samples_expected, 6);
  EXPECT_EQ(st.summary.samples_present, 0);
  EXPECT_TRUE(std::isnan(st.summary.mean_hours));

  // No factors at all: nothing to refer to.
  StudySpec none = spec;
  none.factors.clear();
  const StudyStatistics empty = ComputeStudyStatistics(none, {OneGrid(0, 0, 10)});
  EXPECT_EQ(empty.reference_factor_index, -1);
  EXPECT_TRUE(std::isnan(empty.reference_factor));
  EXPECT_TRUE(empty.factors.empty());
  EXPECT_EQ(empty.summary.samples_ignored, 1);
}

TEST(StudyStatsTest, AllUnreachable) {
  const StudySpec spec = MakeSpec({0.9, 1.0}, 2);
  std::vector<StudySample> samples;
  for (int d = 0; d < 2; ++d) {
    for (int f = 0; f < 2; ++f)
      samples.push_back(MakeSample(d, f, {10, 15, 20}, {kInf, kInf, kInf}));
  }
  const StudyStatistics st = ComputeStudyStatistics(spec, samples);
  for (const FactorStatistics& f : st.factors) {
    EXPECT_EQ(f.n, 0);
    EXPECT_EQ(f.unreachable, 2);
    EXPECT_EQ(f.failed, 0);
    EXPECT_EQ(f.nondim_n, 0);
    EXPECT_EQ(f.gci_n, 0);
    EXPECT_TRUE(std::isnan(f.mean_hours));
  }
  ASSERT_EQ(st.departures.size(), 2u);
  for (const DepartureStatistics& d : st.departures) {
    EXPECT_TRUE(std::isnan(d.reference_hours));
    EXPECT_TRUE(d.has_gci_analysis);
    EXPECT_EQ(d.convergence, ConvergenceCase::kNoRoute);
    EXPECT_EQ(d.reachable_grids, 0);
  }
  EXPECT_EQ(st.summary.convergence_counts[static_cast<size_t>(ConvergenceCase::kNoRoute)], 2);
  EXPECT_EQ(st.summary.departures_with_gci, 0);
  EXPECT_EQ(st.summary.reference_reachable, 0);
  EXPECT_EQ(st.summary.samples_present, 4);
  EXPECT_EQ(st.summary.samples_failed, 0);
}

// One departure: means are the values, standard deviations undefined (n - 1 = 0).
TEST(StudyStatsTest, OneDeparture) {
  const StudySpec spec = MakeSpec({0.9, 1.0}, 1);
  const StudyStatistics st = ComputeStudyStatistics(spec, {OneGrid(0, 0, 121), OneGrid(0, 1, 110)});
  const FactorStatistics& f = st.factors[0];
  EXPECT_EQ(f.n, 1);
  EXPECT_DOUBLE_EQ(f.mean_hours, 121);
  EXPECT_DOUBLE_EQ(f.min_hours, 121);
  EXPECT_DOUBLE_EQ(f.max_hours, 121);
  EXPECT_TRUE(std::isnan(f.sd_hours));
  EXPECT_EQ(f.nondim_n, 1);
  ExpectRel(f.nondim_mean, 1.1);
  EXPECT_TRUE(std::isnan(f.nondim_sd));
}

// A study in progress: samples of departures 0 and 5 of 10 only, a repeat and two bad indices.
TEST(StudyStatsTest, MissingRepeatedAndOutOfRangeSamples) {
  const StudySpec spec = MakeSpec({1.0, 1.1}, 10);
  const StudyStatistics st = ComputeStudyStatistics(
      spec, {OneGrid(5, 0, 100), OneGrid(0, 0, 120), OneGrid(0, 0, 999), OneGrid(10, 0, 1),
             OneGrid(0, 2, 1), OneGrid(-1, 0, 1), OneGrid(0, 1, 108)});
  EXPECT_EQ(st.summary.samples_ignored, 4);
  EXPECT_EQ(st.summary.samples_present, 3);
  EXPECT_EQ(st.summary.samples_expected, 20);
  ASSERT_EQ(st.departures.size(), 2u);
  EXPECT_EQ(st.departures[0].index, 0);
  EXPECT_EQ(st.departures[1].index, 5);
  EXPECT_DOUBLE_EQ(st.departures[1].departure_hours, 131496 + 30);
  EXPECT_DOUBLE_EQ(st.departures[0].reference_hours, 120);  // the first of the repeats
  ExpectRel(st.factors[0].mean_hours, 110);                 // (120 + 100) / 2
  ExpectRel(st.departures[0].nondim[1], 0.9);               // 108 / 120
  EXPECT_TRUE(std::isnan(st.departures[1].nondim[1]));      // missing
  EXPECT_EQ(st.factors[1].nondim_n, 1);
}

}  // namespace
}  // namespace wxroute
