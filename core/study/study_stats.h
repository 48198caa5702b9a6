// Statistics of an uncertainty study (docs/paper-method.md §5): for each performance factor P the
// mean and spread of the voyage time V_t and of the non-dimensional time V_t(P)/V_t(P_ref); for
// each departure the non-dimensional series and the GCI of the reference-factor sample; and a
// summary of the numerical error over departures. V_t of a sample is its finest grid's voyage time
// (FinestGrid). Everything here is a pure function of its arguments and safe to call from any
// thread.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "core/gci/gci.h"
#include "core/study/study.h"

namespace wxroute {

// Number of ConvergenceCase values (the size of StudySummary::convergence_counts).
inline constexpr int kConvergenceCaseCount = 5;
static_assert(static_cast<int>(ConvergenceCase::kNoRoute) + 1 == kConvergenceCaseCount,
              "kConvergenceCaseCount must follow ConvergenceCase");

// What a sample's error bar (SampleErrorBar with the study's estimator) says, in classes that
// can be counted. docs/error-bars.md explains the estimator's terms.
enum class BarClass {
  kGood,              // least squares: Fs = 1.25 (0.5 <= p < 2.1 and U_s < data range)
  kSafetyFactor3,     // least squares: Fs = 3 (an order outside [0.5, 2.1) or U_s >= range)
  kScatterDominated,  // least squares: U_s >= data range, U from E&H Eq. 21
  kGridsAgree,        // least squares: every grid gives the same time, U = 0 with a warning
  kGciTrusted,        // Celik's GCI: monotone with a plausible order (0.5 <= p <= 4)
  kGciUntrusted,      // Celik's GCI: any other case with a finite GCI
  kNoBar,             // no bound (see NoBarReason)
};
inline constexpr int kBarClassCount = 7;
static_assert(static_cast<int>(BarClass::kNoBar) + 1 == kBarClassCount,
              "kBarClassCount must follow BarClass");
static_assert(static_cast<int>(ErrorFit::kFirstAndSecond) + 1 == 5,
              "StudySummary::fit_counts must follow ErrorFit");
const char* BarClassName(BarClass c);  // "good", "safety_factor_3", ..., "no_bar"
// Whether a bar of this class counts as a trustworthy bound ("trusted" in the statistics):
// kGood and kGciTrusted. kGridsAgree is not: no ladder sees a bias every grid shares.
bool BarClassTrusted(BarClass c);

// Why a sample has no error bar.
enum class NoBarReason {
  kNone,         // it has one
  kFailed,       // the solve failed (StudySample::error)
  kTooFewGrids,  // fewer than 3 grids
  kNoRoute,      // a grid of the ladder found no route
  kEstimator,    // the estimator refused the data (its message is in `reason`)
};
inline constexpr int kNoBarReasonCount = 5;
const char* NoBarReasonName(NoBarReason r);  // "none", "failed", "too_few_grids", ...

// The error bar of one sample, reduced to what the statistics need.
struct SampleBar {
  ErrorEstimator estimator = ErrorEstimator::kLeastSquares;  // the one used
  BarClass bar_class = BarClass::kNoBar;
  NoBarReason no_bar = NoBarReason::kNone;
  std::string reason;                       // in words when there is no bar
  double half_width_hours = kGciUndefined;  // U, hours; NaN without a bar
  double extrapolated_hours = kGciUndefined;
  double order = kGciUndefined;  // the chosen fit's (least squares) or the observed (GCI)
  ErrorFit fit = ErrorFit::kNone;
  bool fit_weighted = false;
  double safety_factor = kGciUndefined;
};
// The bar of a sample with the study's estimator (StudyEstimator(spec)).
SampleBar ComputeSampleBar(const StudySample& sample, ErrorEstimator estimator);

// One performance factor over all departures. Times in hours; GCI values are fractions.
// A statistic over no value is NaN; a standard deviation over fewer than two values is NaN.
struct FactorStatistics {
  double factor = 0;                  // P
  int64_t n = 0;                      // samples whose finest grid found a route
  int64_t unreachable = 0;            // samples whose finest grid found no route
  int64_t failed = 0;                 // samples with `error` set (or without any grid)
  double mean_hours = kGciUndefined;  // of V_t over the n reachable samples
  double sd_hours = kGciUndefined;    // sample standard deviation (n - 1), NaN when n < 2
  double min_hours = kGciUndefined;
  double max_hours = kGciUndefined;
  // V_t(P)/V_t(P_ref) over departures where both samples are reachable.
  int64_t nondim_n = 0;
  double nondim_mean = kGciUndefined;
  double nondim_sd = kGciUndefined;  // n - 1; NaN when nondim_n < 2
  // Over this factor's samples (not failed) whose GCI is defined (SampleGci ok, finite
  // gci_fine): the mean GCI_fine and the mean numerical error gci_fine * V_t in hours.
  int64_t gci_n = 0;
  double mean_gci_fine = kGciUndefined;
  double mean_error_hours = kGciUndefined;
  // The study's estimator (SampleBar) over this factor's reachable samples with a bar: how
  // many, the mean half-width U in hours and as a fraction of V_t.
  int64_t bar_n = 0;
  double mean_half_width_hours = kGciUndefined;
  double mean_half_width_fraction = kGciUndefined;
};

// One departure: its reference-factor result, the non-dimensional series and the GCI.
struct DepartureStatistics {
  int64_t index = 0;           // into the schedule
  double departure_hours = 0;  // epoch hours, UTC (DepartureHours)
  // V_t at the reference factor; NaN when that sample is missing, failed or unreachable.
  double reference_hours = kGciUndefined;
  // V_t(P)/V_t(P_ref), one value per factor of the spec (in its order); NaN where either
  // sample is missing, failed or unreachable.
  std::vector<double> nondim;
  // The GCI of the reference-factor sample: `has_gci_analysis` when SampleGci succeeded
  // (a present, not failed sample with at least three grids; kNoRoute included).
  bool has_gci_analysis = false;
  ConvergenceCase convergence = ConvergenceCase::kNoRoute;
  double order = kGciUndefined;
  double gci_fine = kGciUndefined;            // a fraction
  double extrapolated_hours = kGciUndefined;  // Richardson-extrapolated V_t
  double error_hours = kGciUndefined;         // gci_fine * V_t (the half-width of the error bar)
  int reachable_grids = 0;                    // grids of the reference sample that found a route
  // The study's estimator on the reference-factor sample (present when that sample is present
  // and did not fail; bar.bar_class is kNoBar when it gives no bound).
  bool has_bar = false;
  SampleBar bar;
};

// Over departures, at the reference factor, plus the totals of the study.
struct StudySummary {
  int64_t departures = 0;  // in the schedule
  // Departures whose reference sample has a GCI analysis, and whose GCI_fine is finite.
  int64_t departures_with_gci_analysis = 0;
  int64_t departures_with_gci = 0;
  // Share (0..1) of departures_with_gci converging monotonically with order p > 1; NaN when
  // departures_with_gci is 0.
  double monotone_order_above_one_share = kGciUndefined;
  // Departures with a GCI analysis, by case, indexed by static_cast<int>(ConvergenceCase).
  std::array<int64_t, kConvergenceCaseCount> convergence_counts = {};
  double mean_gci_fine = kGciUndefined;    // over departures_with_gci
  double median_gci_fine = kGciUndefined;  // over departures_with_gci
  double mean_error_hours = kGciUndefined;
  // The same over the departures whose GCI is a trustworthy bound: monotone convergence with a
  // plausible observed order, 0.5 <= p <= 4 (docs/paper-method.md §4). Elsewhere the GCI rests on
  // an order the three grids do not support and can be arbitrarily large (p near 0).
  int64_t departures_trusted = 0;
  double trusted_mean_gci_fine = kGciUndefined;
  double trusted_median_gci_fine = kGciUndefined;
  double trusted_mean_error_hours = kGciUndefined;
  // The study's estimator (StudyEstimator) at the reference factor, over departures whose
  // reference sample is present and did not fail (departures_with_bar_analysis), of which
  // departures_with_bar have a bound. Half-widths U in hours and as fractions of V_t.
  ErrorEstimator estimator = ErrorEstimator::kLeastSquares;
  int64_t departures_with_bar_analysis = 0;
  int64_t departures_with_bar = 0;
  std::array<int64_t, kBarClassCount> bar_class_counts = {};  // by static_cast<int>(BarClass)
  // Least squares only: the fit that gave the error, by static_cast<int>(ErrorFit), and how many
  // of those fits were the weighted ones.
  std::array<int64_t, 5> fit_counts = {};
  int64_t fit_weighted = 0;
  double mean_half_width_hours = kGciUndefined;
  double median_half_width_hours = kGciUndefined;
  double mean_half_width_fraction = kGciUndefined;
  double median_half_width_fraction = kGciUndefined;
  // The same over the departures whose bar is trusted (BarClassTrusted).
  int64_t departures_bar_trusted = 0;
  double trusted_mean_half_width_fraction = kGciUndefined;
  double trusted_median_half_width_fraction = kGciUndefined;
  double trusted_mean_half_width_hours = kGciUndefined;
  // Over every present sample (all factors): how many have no bar, by static_cast<int>
  // (NoBarReason) (index 0, kNone, counts the samples that have one).
  std::array<int64_t, kNoBarReasonCount> samples_no_bar = {};
  // Mean V_t at the reference factor over departures where it is reachable (count alongside).
  int64_t reference_reachable = 0;
  double mean_hours = kGciUndefined;
  // departures x factors; samples present (distinct, with valid indices); samples failed.
  int64_t samples_expected = 0;
  int64_t samples_present = 0;
  int64_t samples_failed = 0;
  // Samples not counted: an index outside the schedule or the factors, or a repeat of a
  // (departure, factor) already seen (the first one is kept).
  int64_t samples_ignored = 0;
};

struct StudyStatistics {
  // The factor the non-dimensional time divides by: 1.0 when the spec has it (within 1e-9),
  // otherwise the factor nearest 1.0 (the first of two equally near). -1 / NaN without factors.
  int32_t reference_factor_index = -1;
  double reference_factor = kGciUndefined;
  bool reference_is_one = false;          // the spec has P = 1.0
  std::vector<FactorStatistics> factors;  // one per spec.factors, in its order
  // Departures with at least one sample present, by increasing index.
  std::vector<DepartureStatistics> departures;
  StudySummary summary;
};

// The statistics of a study's samples. `spec` is normalised (NormalizedStudySpec: factors and
// ladder filled). Samples may come in any order and some may be missing (a study in progress);
// samples with an error or an unreachable finest grid are counted, never averaged.
StudyStatistics ComputeStudyStatistics(const StudySpec& spec,
                                       const std::vector<StudySample>& samples);

// The index of the reference factor in `factors` as described above; -1 when empty.
int32_t ReferenceFactorIndex(const std::vector<double>& factors);

}  // namespace wxroute
