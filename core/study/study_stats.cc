#include "core/study/study_stats.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <string>

#include "absl/strings/str_format.h"

namespace wxroute {
namespace {

constexpr double kNaN = kGciUndefined;

// n, mean, sample sd (n - 1), min and max of a set of finite values.
struct Moments {
  int64_t n = 0;
  double mean = kNaN;
  double sd = kNaN;
  double min = kNaN;
  double max = kNaN;
};

Moments ComputeMoments(const std::vector<double>& values) {
  Moments m;
  m.n = static_cast<int64_t>(values.size());
  if (values.empty()) return m;
  // Two passes: the mean first, then the squared deviations from it. The one-pass formula
  // (sum of squares minus n mean^2) loses every digit when the spread of voyage times of
  // hundreds of hours is a fraction of an hour.
  double sum = 0;
  for (const double v : values) sum += v;
  m.mean = sum / static_cast<double>(values.size());
  m.min = *std::min_element(values.begin(), values.end());
  m.max = *std::max_element(values.begin(), values.end());
  if (values.size() >= 2) {
    double squares = 0;
    for (const double v : values) squares += (v - m.mean) * (v - m.mean);
    m.sd = std::sqrt(squares / static_cast<double>(values.size() - 1));
  }
  return m;
}

double Mean(const std::vector<double>& values) { return ComputeMoments(values).mean; }

double Median(std::vector<double> values) {
  if (values.empty()) return kNaN;
  std::sort(values.begin(), values.end());
  const size_t mid = values.size() / 2;
  if (values.size() % 2 == 1) return values[mid];
  return 0.5 * (values[mid - 1] + values[mid]);
}

enum class SampleState { kMissing, kFailed, kUnreachable, kReachable };

SampleState StateOf(const StudySample* sample) {
  if (sample == nullptr) return SampleState::kMissing;
  if (!sample->error.empty()) return SampleState::kFailed;
  const StudyGridResult* finest = FinestGrid(*sample);
  if (finest == nullptr) return SampleState::kFailed;
  if (!finest->reachable || !std::isfinite(finest->voyage_hours) || finest->voyage_hours <= 0) {
    return SampleState::kUnreachable;
  }
  return SampleState::kReachable;
}

// V_t of a sample, NaN unless it is reachable.
double VoyageHours(const StudySample* sample) {
  if (StateOf(sample) != SampleState::kReachable) return kNaN;
  return FinestGrid(*sample)->voyage_hours;
}

}  // namespace

const char* BarClassName(BarClass c) {
  switch (c) {
    case BarClass::kGood:
      return "good";
    case BarClass::kSafetyFactor3:
      return "safety_factor_3";
    case BarClass::kScatterDominated:
      return "scatter_dominated";
    case BarClass::kGridsAgree:
      return "grids_agree";
    case BarClass::kGciTrusted:
      return "gci_trusted";
    case BarClass::kGciUntrusted:
      return "gci_untrusted";
    case BarClass::kNoBar:
      return "no_bar";
  }
  return "no_bar";
}

bool BarClassTrusted(BarClass c) { return c == BarClass::kGood || c == BarClass::kGciTrusted; }

const char* NoBarReasonName(NoBarReason r) {
  switch (r) {
    case NoBarReason::kNone:
      return "none";
    case NoBarReason::kFailed:
      return "failed";
    case NoBarReason::kTooFewGrids:
      return "too_few_grids";
    case NoBarReason::kNoRoute:
      return "no_route";
    case NoBarReason::kEstimator:
      return "estimator";
  }
  return "none";
}

SampleBar ComputeSampleBar(const StudySample& sample, ErrorEstimator estimator) {
  SampleBar out;
  out.estimator = estimator;
  if (!sample.error.empty() || sample.grids.empty()) {
    out.no_bar = NoBarReason::kFailed;
    out.reason = sample.error.empty() ? "the sample has no grids" : sample.error;
    return out;
  }
  if (sample.grids.size() < 3) {
    out.no_bar = NoBarReason::kTooFewGrids;
    out.reason = absl::StrFormat("%d grids; an error bar needs 3", sample.grids.size());
    return out;
  }
  const StatusOr<ErrorBar> bar = SampleErrorBar(sample, estimator);
  if (!bar.ok()) {
    out.no_bar = NoBarReason::kEstimator;
    out.reason = std::string(bar.status().message());
    return out;
  }
  out.estimator = bar->estimator;
  for (const GridRun& run : bar->grids) {
    if (!run.reachable) {
      out.no_bar = NoBarReason::kNoRoute;
      out.reason = absl::StrFormat("no route on the %.4g nm grid", run.dn_nm);
      return out;
    }
  }
  if (!std::isfinite(bar->half_width_hours)) {
    out.no_bar = NoBarReason::kEstimator;
    out.reason = bar->least_squares ? bar->least_squares->reason : bar->verdict;
    return out;
  }
  out.half_width_hours = bar->half_width_hours;
  out.extrapolated_hours = bar->extrapolated_hours;
  if (bar->least_squares) {
    const LeastSquaresUncertainty& l = *bar->least_squares;
    out.fit = l.fit;
    out.fit_weighted = l.weighted;
    out.order = l.order;
    out.safety_factor = l.safety_factor;
    if (!l.warning.empty() || l.fit == ErrorFit::kNone) {
      out.bar_class = BarClass::kGridsAgree;
    } else if (l.scatter_dominated) {
      out.bar_class = BarClass::kScatterDominated;
    } else if (l.safety_factor <= kLeastSquaresGoodSafetyFactor) {
      out.bar_class = BarClass::kGood;
    } else {
      out.bar_class = BarClass::kSafetyFactor3;
    }
  } else {
    out.order = bar->gci.order;
    out.bar_class = bar->gci.convergence == ConvergenceCase::kMonotone && bar->gci.order_plausible
                        ? BarClass::kGciTrusted
                        : BarClass::kGciUntrusted;
  }
  return out;
}

int32_t ReferenceFactorIndex(const std::vector<double>& factors) {
  int32_t best = -1;
  double best_distance = 0;
  for (size_t i = 0; i < factors.size(); ++i) {
    const double distance = std::fabs(factors[i] - 1.0);
    if (distance <= 1e-9) return static_cast<int32_t>(i);
    if (best < 0 || distance < best_distance) {
      best = static_cast<int32_t>(i);
      best_distance = distance;
    }
  }
  return best;
}

namespace {

// Departure -> one sample per factor (nullptr where missing). A map, not a dense table: a
// study in progress of 100000 departures may hold a handful of samples. Samples outside the
// study or repeated are counted in summary->samples_ignored.
std::map<int32_t, std::vector<const StudySample*>> SampleTable(
    const std::vector<StudySample>& samples, int64_t departure_count, size_t factor_count,
    StudySummary* summary) {
  std::map<int32_t, std::vector<const StudySample*>> table;
  for (const StudySample& sample : samples) {
    if (sample.departure < 0 || sample.departure >= departure_count || sample.factor < 0 ||
        static_cast<size_t>(sample.factor) >= factor_count) {
      ++summary->samples_ignored;
      continue;
    }
    std::vector<const StudySample*>& row = table[sample.departure];
    if (row.empty()) row.assign(factor_count, nullptr);
    const StudySample*& slot = row[static_cast<size_t>(sample.factor)];
    if (slot != nullptr) {
      ++summary->samples_ignored;
      continue;
    }
    slot = &sample;
  }
  return table;
}

// The values gathered over the departures: per factor, and of the reference-factor samples
// for the summary.
struct Gathered {
  explicit Gathered(size_t factor_count)
      : hours(factor_count),
        nondim(factor_count),
        gci(factor_count),
        error_hours(factor_count),
        bar_hours(factor_count),
        bar_fraction(factor_count) {}

  std::vector<std::vector<double>> hours, nondim, gci, error_hours, bar_hours, bar_fraction;
  std::vector<double> summary_bar_hours, summary_bar_fraction, trusted_bar_hours,
      trusted_bar_fraction;
  std::vector<double> summary_gci, summary_error, summary_hours, trusted_gci, trusted_error;
  int64_t monotone_above_one = 0;
};

// The samples of one departure, factor by factor (d's bar from the reference factor's).
void AddDepartureSamples(const std::vector<const StudySample*>& row, size_t ref,
                         ErrorEstimator estimator, DepartureStatistics* d, StudyStatistics* stats,
                         Gathered* g) {
  StudySummary& summary = stats->summary;
  const double reference_hours = d->reference_hours;
  for (size_t f = 0; f < row.size(); ++f) {
    const StudySample* sample = row[f];
    FactorStatistics& fs = stats->factors[f];
    const SampleState state = StateOf(sample);
    if (state == SampleState::kMissing) continue;
    ++summary.samples_present;
    // One estimate per sample (the least squares cost about 0.2 ms each).
    const SampleBar bar = ComputeSampleBar(*sample, estimator);
    ++summary.samples_no_bar[static_cast<size_t>(bar.no_bar)];
    if (f == ref) {
      d->has_bar = state != SampleState::kFailed;
      d->bar = bar;
    }
    if (state == SampleState::kFailed) {
      ++fs.failed;
      ++summary.samples_failed;
      continue;
    }
    if (state == SampleState::kReachable && std::isfinite(bar.half_width_hours)) {
      g->bar_hours[f].push_back(bar.half_width_hours);
      g->bar_fraction[f].push_back(bar.half_width_hours / VoyageHours(sample));
    }
    if (state == SampleState::kUnreachable) {
      ++fs.unreachable;
    } else {
      const double v = VoyageHours(sample);
      g->hours[f].push_back(v);
      if (std::isfinite(reference_hours)) {
        d->nondim[f] = v / reference_hours;
        g->nondim[f].push_back(d->nondim[f]);
      }
    }
    const StatusOr<GciAnalysis> analysis = SampleGci(*sample);
    if (analysis.ok() && std::isfinite(analysis->gci_fine) && state == SampleState::kReachable) {
      g->gci[f].push_back(analysis->gci_fine);
      g->error_hours[f].push_back(analysis->gci_fine * VoyageHours(sample));
    }
  }
}

// The GCI of the reference-factor sample.
void AddReferenceGci(const StudySample* reference, DepartureStatistics* d, StudySummary* summary,
                     Gathered* g) {
  const SampleState reference_state = StateOf(reference);
  if (reference_state != SampleState::kReachable && reference_state != SampleState::kUnreachable) {
    return;
  }
  const double reference_hours = d->reference_hours;
  for (const StudyGridResult& grid : reference->grids) {
    if (grid.reachable && std::isfinite(grid.voyage_hours)) ++d->reachable_grids;
  }
  const StatusOr<GciAnalysis> analysis = SampleGci(*reference);
  if (!analysis.ok()) return;
  d->has_gci_analysis = true;
  d->convergence = analysis->convergence;
  d->order = analysis->order;
  d->extrapolated_hours = analysis->extrapolated;
  ++summary->departures_with_gci_analysis;
  const int c = static_cast<int>(analysis->convergence);
  if (c >= 0 && c < kConvergenceCaseCount) ++summary->convergence_counts[static_cast<size_t>(c)];
  if (std::isfinite(analysis->gci_fine) && std::isfinite(reference_hours)) {
    d->gci_fine = analysis->gci_fine;
    d->error_hours = analysis->gci_fine * reference_hours;
    ++summary->departures_with_gci;
    g->summary_gci.push_back(d->gci_fine);
    g->summary_error.push_back(d->error_hours);
    if (d->convergence == ConvergenceCase::kMonotone && d->order > 1.0) ++g->monotone_above_one;
    if (d->convergence == ConvergenceCase::kMonotone && analysis->order_plausible) {
      g->trusted_gci.push_back(d->gci_fine);
      g->trusted_error.push_back(d->error_hours);
    }
  }
}

// The error bar of the reference-factor sample.
void AddReferenceBar(const DepartureStatistics& d, StudySummary* summary, Gathered* g) {
  if (!d.has_bar) return;
  ++summary->departures_with_bar_analysis;
  ++summary->bar_class_counts[static_cast<size_t>(d.bar.bar_class)];
  if (!std::isfinite(d.bar.half_width_hours) || !std::isfinite(d.reference_hours)) return;
  ++summary->departures_with_bar;
  if (d.bar.estimator == ErrorEstimator::kLeastSquares) {
    ++summary->fit_counts[static_cast<size_t>(d.bar.fit)];
    if (d.bar.fit_weighted) ++summary->fit_weighted;
  }
  const double fraction = d.bar.half_width_hours / d.reference_hours;
  g->summary_bar_hours.push_back(d.bar.half_width_hours);
  g->summary_bar_fraction.push_back(fraction);
  if (BarClassTrusted(d.bar.bar_class)) {
    g->trusted_bar_hours.push_back(d.bar.half_width_hours);
    g->trusted_bar_fraction.push_back(fraction);
  }
}

// Each factor's moments over the departures.
void SummarizeFactors(const Gathered& g, std::vector<FactorStatistics>* factors) {
  for (size_t f = 0; f < factors->size(); ++f) {
    FactorStatistics& fs = (*factors)[f];
    const Moments m = ComputeMoments(g.hours[f]);
    fs.n = m.n;
    fs.mean_hours = m.mean;
    fs.sd_hours = m.sd;
    fs.min_hours = m.min;
    fs.max_hours = m.max;
    const Moments nd = ComputeMoments(g.nondim[f]);
    fs.nondim_n = nd.n;
    fs.nondim_mean = nd.mean;
    fs.nondim_sd = nd.sd;
    fs.gci_n = static_cast<int64_t>(g.gci[f].size());
    fs.mean_gci_fine = Mean(g.gci[f]);
    fs.mean_error_hours = Mean(g.error_hours[f]);
    fs.bar_n = static_cast<int64_t>(g.bar_hours[f].size());
    fs.mean_half_width_hours = Mean(g.bar_hours[f]);
    fs.mean_half_width_fraction = Mean(g.bar_fraction[f]);
  }
}

// The summary's means and medians over the reference-factor samples.
void Summarize(const Gathered& g, StudySummary* summary) {
  summary->mean_half_width_hours = Mean(g.summary_bar_hours);
  summary->median_half_width_hours = Median(g.summary_bar_hours);
  summary->mean_half_width_fraction = Mean(g.summary_bar_fraction);
  summary->median_half_width_fraction = Median(g.summary_bar_fraction);
  summary->departures_bar_trusted = static_cast<int64_t>(g.trusted_bar_hours.size());
  summary->trusted_mean_half_width_hours = Mean(g.trusted_bar_hours);
  summary->trusted_mean_half_width_fraction = Mean(g.trusted_bar_fraction);
  summary->trusted_median_half_width_fraction = Median(g.trusted_bar_fraction);

  if (summary->departures_with_gci > 0) {
    summary->monotone_order_above_one_share = static_cast<double>(g.monotone_above_one) /
                                              static_cast<double>(summary->departures_with_gci);
  }
  summary->mean_gci_fine = Mean(g.summary_gci);
  summary->median_gci_fine = Median(g.summary_gci);
  summary->mean_error_hours = Mean(g.summary_error);
  summary->departures_trusted = static_cast<int64_t>(g.trusted_gci.size());
  summary->trusted_mean_gci_fine = Mean(g.trusted_gci);
  summary->trusted_median_gci_fine = Median(g.trusted_gci);
  summary->trusted_mean_error_hours = Mean(g.trusted_error);
  summary->reference_reachable = static_cast<int64_t>(g.summary_hours.size());
  summary->mean_hours = Mean(g.summary_hours);
}

}  // namespace

StudyStatistics ComputeStudyStatistics(const StudySpec& spec,
                                       const std::vector<StudySample>& samples) {
  StudyStatistics stats;
  const size_t factor_count = spec.factors.size();
  const int64_t departure_count = std::max<int64_t>(0, DepartureCount(spec.schedule));
  stats.reference_factor_index = ReferenceFactorIndex(spec.factors);
  if (stats.reference_factor_index >= 0) {
    stats.reference_factor = spec.factors[static_cast<size_t>(stats.reference_factor_index)];
    stats.reference_is_one = std::fabs(stats.reference_factor - 1.0) <= 1e-9;
  }
  StudySummary& summary = stats.summary;
  summary.departures = departure_count;
  summary.samples_expected = departure_count * static_cast<int64_t>(factor_count);
  const std::map<int32_t, std::vector<const StudySample*>> table =
      SampleTable(samples, departure_count, factor_count, &summary);

  // Per-factor values, gathered over departures.
  Gathered gathered(factor_count);
  const ErrorEstimator estimator = StudyEstimator(spec);
  summary.estimator = estimator;
  stats.factors.resize(factor_count);
  for (size_t f = 0; f < factor_count; ++f) stats.factors[f].factor = spec.factors[f];
  const size_t ref = static_cast<size_t>(std::max(0, stats.reference_factor_index));
  for (const auto& [departure, row] : table) {
    DepartureStatistics d;
    d.index = departure;
    d.departure_hours = DepartureHours(spec.schedule, departure);
    d.nondim.assign(factor_count, kNaN);
    d.reference_hours = VoyageHours(row[ref]);
    AddDepartureSamples(row, ref, estimator, &d, &stats, &gathered);
    AddReferenceGci(row[ref], &d, &summary, &gathered);
    AddReferenceBar(d, &summary, &gathered);
    if (std::isfinite(d.reference_hours)) gathered.summary_hours.push_back(d.reference_hours);
    stats.departures.push_back(std::move(d));
  }
  SummarizeFactors(gathered, &stats.factors);
  Summarize(gathered, &summary);
  return stats;
}

}  // namespace wxroute
