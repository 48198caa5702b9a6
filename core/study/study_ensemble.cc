#include "core/study/study_ensemble.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <tuple>

#include "absl/strings/str_format.h"
#include "core/study/study_stats.h"

namespace wxroute {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

int32_t FactorIndex(const std::vector<double>& factors, double p) {
  for (size_t i = 0; i < factors.size(); ++i) {
    if (std::fabs(factors[i] - p) < 1e-9) return int32_t(i);
  }
  return -1;
}

double MedianOf(std::vector<double> v) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }), v.end());
  if (v.empty()) return kNaN;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// The finest grid's voyage time, +inf when the sample failed or found no route there.
double SampleHours(const StudySample& s, std::string* why) {
  if (!s.error.empty()) {
    *why = s.error;
    return std::numeric_limits<double>::infinity();
  }
  const StudyGridResult* g = FinestGrid(s);
  if (g == nullptr) {
    *why = "no grid was solved";
    return std::numeric_limits<double>::infinity();
  }
  if (!g->reachable || !std::isfinite(g->voyage_hours)) {
    *why = absl::StrFormat("no route on the finest grid (d_n %g nm)", g->dn_nm);
    return std::numeric_limits<double>::infinity();
  }
  why->clear();
  return g->voyage_hours;
}

}  // namespace

std::vector<StudySample> MemberSamples(const std::vector<StudySample>& samples, int32_t member) {
  std::vector<StudySample> out;
  for (const StudySample& s : samples) {
    if (s.member == member) out.push_back(s);
  }
  return out;
}

EnsembleStudyStatistics ComputeEnsembleStudyStatistics(const StudySpec& raw,
                                                       const std::vector<StudySample>& samples) {
  const StudySpec spec = NormalizedStudySpec(raw);
  EnsembleStudyStatistics out;
  out.member_numbers = spec.members;
  out.nominal_factor = FactorIndex(spec.factors, 1.0);
  out.performance_fraction = StudyPerformanceFraction(spec);
  if (out.performance_fraction > 0) {
    out.low_factor = FactorIndex(spec.factors, 1 - out.performance_fraction);
    out.high_factor = FactorIndex(spec.factors, 1 + out.performance_fraction);
  }
  // The control: number 0, else the lowest number (the members are sorted).
  out.control_member = 0;
  const int64_t nd = DepartureCount(spec.schedule);
  const int32_t nm = int32_t(spec.members.size());
  const int32_t nf = int32_t(spec.factors.size());
  const ErrorEstimator estimator = StudyEstimator(spec);

  // (departure, member, factor) -> sample; the first of repeats kept.
  std::map<std::tuple<int32_t, int32_t, int32_t>, const StudySample*> by_key;
  for (const StudySample& s : samples) {
    if (s.departure < 0 || s.departure >= nd || s.member < 0 || s.member >= nm || s.factor < 0 ||
        s.factor >= nf || !by_key.emplace(std::tuple(s.departure, s.member, s.factor), &s).second) {
      ++out.samples_ignored;
    }
  }
  auto find = [&](int32_t d, int32_t m, int32_t f) -> const StudySample* {
    if (f < 0) return nullptr;
    auto it = by_key.find(std::tuple(d, m, f));
    return it == by_key.end() ? nullptr : it->second;
  };
  std::vector<int32_t> departures;
  for (const auto& [key, s] : by_key) {
    if (departures.empty() || departures.back() != std::get<0>(key)) {
      departures.push_back(std::get<0>(key));
    }
  }
  for (int32_t d : departures) {
    EnsembleDepartureStatistics ds;
    ds.index = d;
    ds.departure_hours = DepartureHours(spec.schedule, d);
    std::vector<double> hours, widths;
    for (int32_t m = 0; m < nm; ++m) {
      MemberArrival a;
      a.member = m;
      a.number = spec.members[size_t(m)];
      a.half_width_hours = kNaN;
      a.voyage_hours = std::numeric_limits<double>::infinity();
      const StudySample* s = find(d, m, out.nominal_factor);
      if (s == nullptr) {
        a.why = "not solved yet";
      } else {
        a.present = true;
        ++ds.members_present;
        a.voyage_hours = SampleHours(*s, &a.why);
        a.arrived = std::isfinite(a.voyage_hours);
        if (a.arrived) {
          const SampleBar bar = ComputeSampleBar(*s, estimator);
          a.half_width_hours = bar.half_width_hours;
          widths.push_back(bar.half_width_hours);
        }
        hours.push_back(a.voyage_hours);
      }
      ds.members.push_back(std::move(a));
    }
    ds.arrival = ArrivalStatistics(hours);
    ds.performance_low_hours = ds.performance_high_hours = kNaN;
    std::string ignored;
    if (const StudySample* lo = find(d, out.control_member, out.low_factor)) {
      const double h = SampleHours(*lo, &ignored);
      ds.performance_low_hours = std::isfinite(h) ? h : kNaN;
    }
    if (const StudySample* hi = find(d, out.control_member, out.high_factor)) {
      const double h = SampleHours(*hi, &ignored);
      ds.performance_high_hours = std::isfinite(h) ? h : kNaN;
    }
    ds.budget = MakeBudget(widths, ds.performance_low_hours, ds.performance_high_hours,
                           out.performance_fraction, ds.arrival);
    ds.p50_arrival_hours = ds.arrival.p50_hours ? ds.departure_hours + *ds.arrival.p50_hours : kNaN;
    ds.p90_arrival_hours = ds.arrival.p90_hours ? ds.departure_hours + *ds.arrival.p90_hours : kNaN;
    out.departures.push_back(std::move(ds));
  }
  auto rank = [&](double EnsembleDepartureStatistics::*key, int EnsembleDepartureStatistics::*r,
                  std::vector<size_t>* order) {
    for (size_t i = 0; i < out.departures.size(); ++i) {
      if (std::isfinite(out.departures[i].*key)) order->push_back(i);
    }
    std::stable_sort(order->begin(), order->end(), [&](size_t a, size_t b) {
      return out.departures[a].*key < out.departures[b].*key;
    });
    for (size_t k = 0; k < order->size(); ++k) out.departures[(*order)[k]].*r = int(k + 1);
  };
  rank(&EnsembleDepartureStatistics::p50_arrival_hours, &EnsembleDepartureStatistics::rank_p50,
       &out.by_p50);
  rank(&EnsembleDepartureStatistics::p90_arrival_hours, &EnsembleDepartureStatistics::rank_p90,
       &out.by_p90);

  std::vector<double> numerical, performance, weather;
  for (const EnsembleDepartureStatistics& ds : out.departures) {
    numerical.push_back(ds.budget.numerical_hours);
    performance.push_back(ds.budget.performance_hours);
    weather.push_back(ds.budget.weather_hours);
  }
  UncertaintyBudget& b = out.summary;
  b.numerical_hours = MedianOf(numerical);
  b.performance_hours = MedianOf(performance);
  b.performance_fraction = out.performance_fraction;
  b.weather_hours = MedianOf(weather);
  ChooseDominant(&b);
  auto figure = [](double h) {
    return std::isfinite(h) ? absl::StrFormat("+-%.2f h", h) : std::string("none");
  };
  const std::string figures = absl::StrFormat(
      "medians over %d departures: numerical %s, performance %s (P +-%.3g %%), weather %s",
      out.departures.size(), figure(b.numerical_hours), figure(b.performance_hours),
      100 * out.performance_fraction, figure(b.weather_hours));
  b.verdict = b.dominant.empty() ? "no source could be quantified: " + figures
                                 : b.dominant + " dominates: " + figures;
  return out;
}

}  // namespace wxroute
