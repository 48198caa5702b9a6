#include "core/study/study.h"

#include <openssl/sha.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "core/common/time_utc.h"
#include "core/geodesy/great_circle.h"
#include "core/grid/route_grid.h"

namespace wxroute {
namespace {

constexpr int64_t kMaxDepartures = 100000;
constexpr int64_t kSaturatedCount = std::numeric_limits<int64_t>::max();
// The shortest departure interval: one minute.
constexpr double kMinEveryHours = 1.0 / 60.0;
constexpr double kMinLadderRatio = 1.1;
constexpr double kRefineRatio = 0.75;

std::string Num(double v) { return absl::StrFormat("%.17g", v); }

const char* InterpName(TimeInterpolation t) {
  return t == TimeInterpolation::kNearest ? "nearest" : "linear";
}

}  // namespace

std::vector<double> DefaultStudyFactors() {
  std::vector<double> f;
  for (int i = 0; i <= 20; ++i) f.push_back((50 + 5 * i) / 100.0);
  return f;
}

std::vector<double> DefaultStudyLadder(Lattice lattice) {
  if (lattice == Lattice::kPaper) return {10, 15, 20};
  std::vector<double> ladder = {10};
  for (double r : DefaultLadderRatios(ErrorEstimator::kLeastSquares)) ladder.push_back(10 * r);
  return ladder;
}

ArcModel StudyArcModel(const StudySpec& spec) {
  if (spec.arc_model) return *spec.arc_model;
  return spec.lattice == Lattice::kPaper ? ArcModel::kPaper : ArcModel::kHull;
}

ArcWeather StudyArcWeather(const StudySpec& spec) {
  return spec.lattice == Lattice::kPaper ? ArcWeather::kStartNode : ArcWeather::kTrapezoid;
}

ErrorEstimator StudyEstimator(const StudySpec& spec) {
  const size_t grids =
      spec.ladder_nm.empty() ? DefaultStudyLadder(spec.lattice).size() : spec.ladder_nm.size();
  const ErrorEstimator asked = spec.estimator.value_or(ErrorEstimator::kLeastSquares);
  return asked == ErrorEstimator::kLeastSquares && grids >= size_t(kLeastSquaresMinGrids)
             ? ErrorEstimator::kLeastSquares
             : ErrorEstimator::kCelikGci;
}

StudySpec NormalizedStudySpec(StudySpec spec) {
  if (spec.factors.empty()) spec.factors = DefaultStudyFactors();
  if (spec.ladder_nm.empty()) spec.ladder_nm = DefaultStudyLadder(spec.lattice);
  if (spec.arc_model) {
    StudySpec plain = spec;
    plain.arc_model.reset();
    if (StudyArcModel(plain) == *spec.arc_model) spec.arc_model.reset();
  }
  if (spec.estimator) {
    StudySpec plain = spec;
    plain.estimator.reset();
    if (StudyEstimator(plain) == StudyEstimator(spec)) spec.estimator.reset();
  }
  spec.start.lon_deg = NormalizeLonDeg(spec.start.lon_deg);
  spec.finish.lon_deg = NormalizeLonDeg(spec.finish.lon_deg);
  std::sort(spec.members.begin(), spec.members.end());
  return spec;
}

int64_t MemberCount(const StudySpec& spec) {
  return spec.members.empty() ? 1 : int64_t(spec.members.size());
}

int64_t SamplesPerDeparture(const StudySpec& raw) {
  const StudySpec spec = NormalizedStudySpec(raw);
  return int64_t(spec.factors.size()) * MemberCount(spec);
}

namespace {
bool HasFactor(const std::vector<double>& factors, double p) {
  for (double f : factors) {
    if (std::fabs(f - p) < 1e-9) return true;
  }
  return false;
}
}  // namespace

double StudyPerformanceFraction(const StudySpec& raw) {
  const StudySpec spec = NormalizedStudySpec(raw);
  if (spec.performance_fraction) return *spec.performance_fraction;
  return HasFactor(spec.factors, 0.95) && HasFactor(spec.factors, 1.05) ? 0.05 : 0.0;
}

int64_t DepartureCount(const DepartureSchedule& s) {
  if (!std::isfinite(s.from_hours) || !std::isfinite(s.to_hours) || !std::isfinite(s.every_hours) ||
      s.every_hours <= 0 || s.to_hours < s.from_hours) {
    return 0;
  }
  // A small tolerance so that "to" itself counts when it lies on the schedule. The quotient
  // comes from request numbers: saturate it before converting (a tiny `every` would overflow).
  const double steps = std::floor((s.to_hours - s.from_hours) / s.every_hours + 1e-9);
  if (!(steps < 1e15)) return kSaturatedCount;
  return static_cast<int64_t>(steps) + 1;
}

double DepartureHours(const DepartureSchedule& s, int64_t index) {
  return s.from_hours + static_cast<double>(index) * s.every_hours;
}

int64_t PlannedSolves(const StudySpec& raw) {
  const StudySpec spec = NormalizedStudySpec(raw);
  int64_t solves = 0;
  if (__builtin_mul_overflow(DepartureCount(spec.schedule),
                             static_cast<int64_t>(spec.factors.size()), &solves) ||
      __builtin_mul_overflow(solves, MemberCount(spec), &solves) ||
      __builtin_mul_overflow(solves, static_cast<int64_t>(spec.ladder_nm.size()), &solves)) {
    return kSaturatedCount;
  }
  return solves;
}

namespace {

// Every grid of the ladder within the arc budget, checked before the study is stored: a grid
// that cannot be built would fail every departure, and a count that overflows would allocate.
Status CheckLadderFits(const StudySpec& spec, const StudyLimits& limits) {
  // The ladder's grids are solved with the adaptive budget when refinement is on.
  const int64_t budget = spec.adaptive.enabled && spec.adaptive.max_arcs > 0
                             ? std::min(spec.adaptive.max_arcs, limits.max_arcs_per_grid)
                             : limits.max_arcs_per_grid;
  // The route a departure solves, planned as the router plans it (every grid of the ladder).
  RouteRequest route = StudyRouteRequest(spec, 0, 0);
  route.max_arcs = budget;
  if (auto plan = Router::Plan(route); !plan.ok()) {
    return InvalidArgument("the study's grids are not allowed (per-grid budget of %d arcs): %s",
                           budget, plan.status().message());
  }
  return absl::OkStatus();
}

}  // namespace

namespace {

// The members axis, checked first: nothing else is looked at for a list over the bound.
Status CheckMembers(const StudySpec& spec) {
  if (spec.members.empty()) {
    if (spec.performance_fraction) {
      return InvalidArgument(
          "performance_fraction is for ensemble studies; give members (or --ensemble) too");
    }
    return absl::OkStatus();
  }
  if (spec.members.size() > size_t(kMaxStudyMembers)) {
    return InvalidArgument("members lists %d member numbers; at most %d are allowed in one study",
                           spec.members.size(), kMaxStudyMembers);
  }
  for (size_t i = 0; i < spec.members.size(); ++i) {
    const int m = spec.members[i];
    if (m < 0 || m > 999) {
      return InvalidArgument("members: %d is not a member number; use 0 (the control) to 999", m);
    }
    if (i > 0 && spec.members[i - 1] == m) {
      return InvalidArgument("members: %d appears twice; list each member once", m);
    }
  }
  if (!HasFactor(spec.factors, 1.0)) {
    return InvalidArgument(
        "an ensemble study ranks departures at P = 1, so its factors must include 1 (they are "
        "%s)",
        absl::StrJoin(spec.factors, ",", [](std::string* out, double f) {
          absl::StrAppend(out, absl::StrFormat("%g", f));
        }));
  }
  if (spec.performance_fraction) {
    const double f = *spec.performance_fraction;
    if (!std::isfinite(f) || f < 0 || f > 0.5) {
      return InvalidArgument(
          "performance_fraction = %g is not allowed; use 0 to 0.5 (0.05 = P +-5 %%; 0 leaves the "
          "performance term out)",
          f);
    }
    if (f > 0 && (!HasFactor(spec.factors, 1 - f) || !HasFactor(spec.factors, 1 + f))) {
      return InvalidArgument(
          "performance_fraction = %g needs the factors %g and %g among the study's factors; add "
          "them or state another fraction",
          f, 1 - f, 1 + f);
    }
  }
  return absl::OkStatus();
}

}  // namespace

Status ValidateStudySpec(const StudySpec& raw, const StudyLimits& limits) {
  const StudySpec spec = NormalizedStudySpec(raw);
  if (Status st = CheckMembers(spec); !st.ok()) return st;
  auto point_ok = [](const LatLon& p) {
    return std::isfinite(p.lat_deg) && std::isfinite(p.lon_deg) && p.lat_deg >= -90 &&
           p.lat_deg <= 90;
  };
  if (!point_ok(spec.start)) {
    return InvalidArgument("start %g,%g is not allowed; latitude must be -90 to 90 degrees",
                           spec.start.lat_deg, spec.start.lon_deg);
  }
  if (!point_ok(spec.finish)) {
    return InvalidArgument("finish %g,%g is not allowed; latitude must be -90 to 90 degrees",
                           spec.finish.lat_deg, spec.finish.lon_deg);
  }
  if (std::fabs(spec.start.lat_deg - spec.finish.lat_deg) < 1e-9 &&
      std::fabs(spec.start.lon_deg - spec.finish.lon_deg) < 1e-9) {
    return InvalidArgument("start and finish are the same point; a study needs two places");
  }
  const DepartureSchedule& s = spec.schedule;
  if (!std::isfinite(s.every_hours) || s.every_hours < kMinEveryHours) {
    return InvalidArgument(
        "departure interval every = %g h is not allowed; it must be at least 1 minute (%.4f h), "
        "e.g. 6h",
        s.every_hours, kMinEveryHours);
  }
  if (!std::isfinite(s.from_hours) || !std::isfinite(s.to_hours) || s.to_hours < s.from_hours) {
    return InvalidArgument(
        "the departure schedule from %s to %s has no departures; 'to' must not be before 'from'",
        FormatUtcHours(s.from_hours), FormatUtcHours(s.to_hours));
  }
  const int64_t departures = DepartureCount(s);
  if (departures > kMaxDepartures) {
    return InvalidArgument(
        "the schedule has %.4g departures; at most %d are allowed (widen 'every' or shorten the "
        "schedule)",
        (s.to_hours - s.from_hours) / s.every_hours + 1, kMaxDepartures);
  }
  for (size_t i = 0; i < spec.factors.size(); ++i) {
    const double f = spec.factors[i];
    if (!std::isfinite(f) || f <= 0 || f > 10) {
      return InvalidArgument(
          "performance factor %g is not allowed; factors must be numbers > 0 and <= 10", f);
    }
    for (size_t j = 0; j < i; ++j) {
      if (std::fabs(spec.factors[j] - f) < 1e-9) {
        return InvalidArgument("performance factor %g is given twice; each factor once", f);
      }
    }
  }
  if (spec.factors.size() > 1000) {
    return InvalidArgument("%d performance factors given; at most 1000 are allowed",
                           spec.factors.size());
  }
  const auto& l = spec.ladder_nm;
  if (l.size() < 3 || l.size() > 10) {
    return InvalidArgument(
        "the grid ladder has %d spacings; it needs 3 to 10 (finest first, e.g. 10,15,20)",
        l.size());
  }
  for (size_t i = 0; i < l.size(); ++i) {
    if (!std::isfinite(l[i]) || l[i] <= 0) {
      return InvalidArgument("grid spacing %g nm in the ladder is not allowed; it must be > 0",
                             l[i]);
    }
    if (i > 0 && !(l[i] > l[i - 1])) {
      return InvalidArgument(
          "the grid ladder must be strictly increasing, finest first; %g nm follows %g nm", l[i],
          l[i - 1]);
    }
    if (i > 0 && l[i] / l[i - 1] < kMinLadderRatio - 1e-12) {
      return InvalidArgument(
          "the grid ladder ratio %g / %g = %.3f is below the allowed minimum of %.1f (neighbouring "
          "grids too alike for a grid convergence analysis)",
          l[i], l[i - 1], l[i] / l[i - 1], kMinLadderRatio);
    }
  }
  if (Status st = CheckLadderFits(spec, limits); !st.ok()) return st;
  if (spec.weather.empty()) return InvalidArgument("a study needs weather (a dataset id)");
  if (spec.polar.empty()) return InvalidArgument("a study needs a polar (an id such as boeck-v2)");
  if (spec.adaptive.enabled) {
    const AdaptiveOptions& a = spec.adaptive;
    if (!std::isfinite(a.target_gci) || a.target_gci <= 0 || a.target_gci >= 1) {
      return InvalidArgument(
          "adaptive target GCI %g is not allowed; it is a fraction between 0 and 1 (0.005 = "
          "0.5 %%)",
          a.target_gci);
    }
    if (a.max_arcs <= 0 || a.max_arcs > limits.max_arcs_per_grid) {
      return InvalidArgument(
          "adaptive arc budget %d is not allowed; it must be > 0 and at most the per-grid "
          "budget of %d arcs",
          a.max_arcs, limits.max_arcs_per_grid);
    }
    if (a.max_refinements < 1 || a.max_refinements > 20) {
      return InvalidArgument("adaptive max refinements %d is not allowed; use 1 to 20",
                             a.max_refinements);
    }
  }
  if (!std::isfinite(spec.max_snap_nm) || spec.max_snap_nm < 0 || spec.max_snap_nm > 50) {
    return InvalidArgument("max snap distance %g nm is not allowed; use 0 to 50 nm",
                           spec.max_snap_nm);
  }
  const int64_t solves = PlannedSolves(spec);
  if (solves > limits.max_solves) {
    return InvalidArgument(
        "the study asks for %d solves (%d departures x %d members x %d factors x %d grids), more "
        "than the limit of %d; shorten the schedule, widen 'every' or use fewer members or "
        "factors",
        solves, departures, MemberCount(spec), spec.factors.size(), spec.ladder_nm.size(),
        limits.max_solves);
  }
  return absl::OkStatus();
}

std::string StudySpecCanonical(const StudySpec& raw) {
  const StudySpec s = NormalizedStudySpec(raw);
  std::vector<std::string> factors, ladder;
  for (double f : s.factors) factors.push_back(Num(f));
  for (double d : s.ladder_nm) ladder.push_back(Num(d));
  // A paper-lattice study keeps the identifier it had before the converging lattice existed
  // (its results were computed on the paper's lattice); a converging one is a v2 spec.
  const std::string prefix =
      s.lattice == Lattice::kPaper ? "wxroute-study-v1" : "wxroute-study-v2|lattice=converging";
  return prefix +
         absl::StrFormat(
             "|start=%s,%s|finish=%s,%s|from=%s|to=%s|every=%s|factors=%s|ladder=%s|"
             "weather=%s|polar=%s|interp=%s|waves=%d|currents=%d|land=%s|snap=%s|half=%s|"
             "adaptive=%d,%s,%d,%d",
             Num(s.start.lat_deg), Num(s.start.lon_deg), Num(s.finish.lat_deg),
             Num(s.finish.lon_deg), Num(s.schedule.from_hours), Num(s.schedule.to_hours),
             Num(s.schedule.every_hours), absl::StrJoin(factors, ","), absl::StrJoin(ladder, ","),
             s.weather, s.polar, InterpName(s.time_interpolation), s.use_waves, s.use_currents,
             s.land ? CoastResolutionLetter(*s.land) : "off", Num(s.max_snap_nm),
             s.half_width_nm ? Num(*s.half_width_nm) : "-", s.adaptive.enabled,
             s.adaptive.enabled ? Num(s.adaptive.target_gci) : "-",
             s.adaptive.enabled ? s.adaptive.max_arcs : 0,
             s.adaptive.enabled ? s.adaptive.max_refinements : 0) +
         (s.arc_model ? absl::StrCat("|arcs=", ArcModelName(*s.arc_model)) : "") +
         (s.estimator ? absl::StrCat("|estimator=", std::string(ErrorEstimatorName(*s.estimator)))
                      : "") +
         (s.members.empty() ? ""
                            : absl::StrCat("|members=", absl::StrJoin(s.members, ","),
                                           "|pf=", Num(StudyPerformanceFraction(s))));
}

std::string StudyId(const StudySpec& spec) {
  const std::string text = StudySpecCanonical(spec);
  unsigned char digest[SHA256_DIGEST_LENGTH];
  SHA256(reinterpret_cast<const unsigned char*>(text.data()), text.size(), digest);
  std::string hex;
  for (int i = 0; i < 16; ++i) hex += absl::StrFormat("%02x", digest[i]);
  return hex;
}

const char* RefineStopName(RefineStop stop) {
  switch (stop) {
    case RefineStop::kNone:
      return "none";
    case RefineStop::kTargetMet:
      return "target_met";
    case RefineStop::kArcBudget:
      return "arc_budget";
    case RefineStop::kMaxRefinements:
      return "max_refinements";
    case RefineStop::kNoRoute:
      return "no_route";
    case RefineStop::kError:
      return "error";
  }
  return "none";
}

int64_t AttemptedSolves(const std::vector<StudySample>& samples, size_t ladder_size) {
  int64_t n = 0;
  for (const StudySample& s : samples) {
    n += int64_t(s.grids.empty() ? ladder_size : s.grids.size());
  }
  return n;
}

const StudyGridResult* FinestGrid(const StudySample& sample) {
  const StudyGridResult* best = nullptr;
  for (const auto& g : sample.grids) {
    if (!best || g.dn_nm < best->dn_nm) best = &g;
  }
  return best;
}

StatusOr<GciAnalysis> SampleGci(const StudySample& sample) {
  if (sample.grids.size() < 3) {
    return InvalidArgument("a grid convergence analysis needs 3 grids, the sample has %d",
                           sample.grids.size());
  }
  std::vector<const StudyGridResult*> sorted;
  for (const auto& g : sample.grids) sorted.push_back(&g);
  std::sort(sorted.begin(), sorted.end(),
            [](const StudyGridResult* a, const StudyGridResult* b) { return a->dn_nm < b->dn_nm; });
  std::array<double, 3> h{}, v{};
  for (int i = 0; i < 3; ++i) {
    h[i] = sorted[i]->dn_nm;
    v[i] = sorted[i]->reachable ? sorted[i]->voyage_hours : std::numeric_limits<double>::infinity();
  }
  return AnalyzeGci(h, v);
}

StatusOr<ErrorBar> SampleErrorBar(const StudySample& sample, ErrorEstimator estimator) {
  if (!sample.error.empty()) {
    return InvalidArgument("the sample failed, so it has no error bar: %s", sample.error);
  }
  if (sample.grids.size() < 3) {
    return InvalidArgument("an error bar needs 3 grids, the sample has %d", sample.grids.size());
  }
  std::vector<GridRun> runs;
  for (const StudyGridResult& g : sample.grids) {
    GridRun run;
    run.dn_nm = g.dn_nm;
    run.reachable = g.reachable && std::isfinite(g.voyage_hours);
    run.voyage_hours = run.reachable ? g.voyage_hours : std::numeric_limits<double>::infinity();
    runs.push_back(run);
  }
  std::sort(runs.begin(), runs.end(),
            [](const GridRun& a, const GridRun& b) { return a.dn_nm < b.dn_nm; });
  if (runs.size() > size_t(kLeastSquaresMaxGrids)) runs.resize(size_t(kLeastSquaresMaxGrids));
  return EstimateErrorBar(runs, estimator);
}

RouteRequest StudyRouteRequest(const StudySpec& raw, int32_t departure, int32_t factor) {
  const StudySpec spec = NormalizedStudySpec(raw);
  RouteRequest r;
  r.start = spec.start;
  r.finish = spec.finish;
  r.departure_hours = DepartureHours(spec.schedule, departure);
  r.dn_nm = spec.ladder_nm.front();
  r.grids_nm = spec.ladder_nm;
  r.half_width_nm = spec.half_width_nm;
  r.lattice = spec.lattice;
  r.solve.arc_model = StudyArcModel(spec);
  r.solve.arc_weather = StudyArcWeather(spec);
  r.solve.performance_scale = spec.factors[static_cast<size_t>(factor)];
  r.solve.time_interpolation = spec.time_interpolation;
  r.solve.use_waves = spec.use_waves;
  r.solve.use_currents = spec.use_currents;
  r.error_bars = true;
  // The same estimator as the study's statistics (SampleErrorBar); they recompute it from the
  // stored grids, so a stored sample and a new one agree.
  r.estimator = StudyEstimator(spec);
  r.land = spec.land;
  r.max_snap_nm = spec.max_snap_nm;
  if (spec.adaptive.enabled) r.max_arcs = spec.adaptive.max_arcs;
  return r;
}

namespace {

StudyGridResult FromRun(const GridRun& run) {
  StudyGridResult g;
  g.dn_nm = run.dn_nm;
  g.reachable = run.reachable;
  g.voyage_hours = run.reachable ? run.voyage_hours : std::numeric_limits<double>::infinity();
  g.arcs = run.stats.arcs_evaluated;
  g.solve_ms = run.stats.solve_ms;
  return g;
}

// The bar's half-width over the finest grid's voyage time; +inf when there is no bound.
double RelativeHalfWidth(const ErrorBar& bar) {
  if (bar.grids.empty() || !bar.grids.front().reachable) {
    return std::numeric_limits<double>::infinity();
  }
  const double r = bar.half_width_hours / bar.grids.front().voyage_hours;
  return std::isfinite(r) ? r : std::numeric_limits<double>::infinity();
}

// Refines below the ladder until the study's error bar (SampleErrorBar with StudyEstimator:
// the least squares over the finest grids for a ladder of 4 or more, Celik's GCI of the three
// finest for 3), relative to the finest grid's voyage time, meets the target. With the GCI that
// relative bar is GCI_fine itself, the paper's rule.
void Refine(const StudySpec& spec, const RouteRequest& base, const StudyContext& context,
            const CancelToken* cancel, StudySample* sample, Status* cancelled) {
  const ErrorEstimator estimator = StudyEstimator(spec);
  for (int step = 0;; ++step) {
    auto bar = SampleErrorBar(*sample, estimator);
    if (!bar.ok()) {
      sample->stop = RefineStop::kError;
      sample->error = std::string(bar.status().message());
      return;
    }
    if (bar->gci.convergence == ConvergenceCase::kNoRoute) {
      sample->stop = RefineStop::kNoRoute;
      return;
    }
    if (RelativeHalfWidth(*bar) < spec.adaptive.target_gci) {
      sample->stop = RefineStop::kTargetMet;
      return;
    }
    if (step >= spec.adaptive.max_refinements) {
      sample->stop = RefineStop::kMaxRefinements;
      return;
    }
    RouteRequest r = base;
    r.grids_nm = {FinestGrid(*sample)->dn_nm * kRefineRatio};
    r.dn_nm = r.grids_nm.front();
    r.error_bars = false;
    auto result = context.router->Solve(r, *context.polar, *context.weather, cancel);
    if (!result.ok()) {
      if (absl::IsCancelled(result.status()) || absl::IsDeadlineExceeded(result.status())) {
        *cancelled = result.status();
        return;
      }
      if (absl::IsResourceExhausted(result.status())) {
        sample->stop = RefineStop::kArcBudget;
        return;
      }
      sample->stop = RefineStop::kError;
      sample->error = std::string(result.status().message());
      return;
    }
    StudyGridResult g;
    g.dn_nm = r.dn_nm;
    g.reachable = result->route.reachable;
    g.voyage_hours =
        g.reachable ? result->route.voyage_hours : std::numeric_limits<double>::infinity();
    g.arcs = result->route.stats.arcs_evaluated;
    g.solve_ms = result->route.stats.solve_ms;
    sample->grids.push_back(g);
  }
}

}  // namespace

StatusOr<std::vector<StudySample>> SolveStudyDeparture(const StudySpec& raw, int32_t departure,
                                                       const StudyContext& context,
                                                       const CancelToken* cancel) {
  const StudySpec spec = NormalizedStudySpec(raw);
  if (!context.polar || (!context.weather && spec.members.empty()) || !context.router) {
    return absl::InvalidArgumentError("study context needs a polar, weather and a router");
  }
  if (departure < 0 || departure >= DepartureCount(spec.schedule)) {
    return InvalidArgument("departure index %d is outside the schedule (0 to %d)", departure,
                           DepartureCount(spec.schedule) - 1);
  }
  const bool ensemble = !spec.members.empty();
  if (ensemble && context.member_weather.size() != spec.members.size()) {
    return InvalidArgument("study context has weather for %d members, the spec names %d",
                           context.member_weather.size(), spec.members.size());
  }
  std::vector<StudySample> samples;
  for (int64_t m = 0; m < MemberCount(spec); ++m) {
    const WeatherSource* weather = ensemble ? context.member_weather[size_t(m)] : context.weather;
    if (!weather) return absl::InvalidArgumentError("study context: a member has no weather");
    StudyContext member_context = context;
    member_context.weather = weather;
    for (size_t f = 0; f < spec.factors.size(); ++f) {
      if (cancel && (cancel->IsCancelled())) {
        return absl::CancelledError("study cancelled");
      }
      StudySample sample;
      sample.departure = departure;
      sample.factor = static_cast<int32_t>(f);
      sample.member = static_cast<int32_t>(m);
      RouteRequest request = StudyRouteRequest(spec, departure, sample.factor);
      request.solve.threads = std::max(1, context.threads);
      auto result = context.router->Solve(request, *context.polar, *weather, cancel);
      if (!result.ok()) {
        if (absl::IsCancelled(result.status()) || absl::IsDeadlineExceeded(result.status())) {
          return result.status();
        }
        sample.error = std::string(result.status().message());
        sample.stop = spec.adaptive.enabled ? RefineStop::kError : RefineStop::kNone;
        samples.push_back(std::move(sample));
        continue;
      }
      for (const GridRun& run : result->error_bar->grids) sample.grids.push_back(FromRun(run));
      if (spec.adaptive.enabled) {
        Status cancelled = absl::OkStatus();
        Refine(spec, request, member_context, cancel, &sample, &cancelled);
        if (!cancelled.ok()) return cancelled;
      }
      samples.push_back(std::move(sample));
    }
  }
  return samples;
}

}  // namespace wxroute
