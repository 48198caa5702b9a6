// Uncertainty studies: one route solved for many departures, performance factors and grids
// (docs/paper-method.md §5). This header holds what a study is (StudySpec), what one solve of it
// gives (StudySample: one departure and factor on every grid of its ladder), the checks made before
// any work, and the solve of one departure. Statistics and figures are in study_stats.h and
// study_figures.h; storing, streaming and fanning out are the server's and the CLI's.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/common/cancel.h"
#include "core/common/status.h"
#include "core/geodesy/great_circle.h"
#include "core/land/coastline.h"
#include "core/polar/polar.h"
#include "core/router/router.h"
#include "core/weather/weather.h"

namespace wxroute {

// Departures from `from_hours` to `to_hours` inclusive, every `every_hours` (epoch hours, UTC).
struct DepartureSchedule {
  double from_hours = 0;
  double to_hours = 0;
  double every_hours = 6;
};

// Adaptive refinement: after the ladder, keep refining (d_n <- 0.75 d_n) until the study's error
// bar (StudyEstimator over the finest grids: the least squares for a ladder of 4 or more grids,
// Celik's GCI of the three finest for 3) relative to the finest voyage time is below `target_gci`
// (the name is the paper's: with the GCI that ratio is GCI_fine), or the next grid would exceed
// `max_arcs`.
struct AdaptiveOptions {
  bool enabled = false;
  double target_gci = 0.005;           // a fraction, > 0
  int64_t max_arcs = kDefaultMaxArcs;  // per grid
  int max_refinements = 8;             // a bound on the steps, 1..20
};

struct StudySpec {
  LatLon start;
  LatLon finish;
  DepartureSchedule schedule;
  std::vector<double> factors;  // performance factors P; empty means DefaultStudyFactors()
  // Grid spacings, finest first; empty means DefaultStudyLadder(lattice).
  std::vector<double> ladder_nm;
  std::string weather;  // dataset id, manifest, or generated spec ("synthetic:...")
  std::string polar = "boeck-v2";
  TimeInterpolation time_interpolation = TimeInterpolation::kLinear;
  bool use_waves = true;
  bool use_currents = true;
  std::optional<CoastResolution> land = CoastResolution::kIntermediate;
  double max_snap_nm = 10.0;
  std::optional<double> half_width_nm;
  // The discretisation (docs/lattice.md); the paper's lattice also means the paper's
  // single-heading arcs unless `arc_model` says otherwise.
  Lattice lattice = Lattice::kConverging;
  // The arc cost; nullopt: the lattice's (StudyArcModel). NormalizedStudySpec clears a value
  // equal to the lattice's, so an explicit default and an absent field are the same study.
  std::optional<ArcModel> arc_model;
  // The error bar of each sample (docs/error-bars.md); nullopt: the ladder's, as a route's
  // (StudyEstimator: least squares with 4 or more grids, Celik's GCI with 3). Cleared by
  // NormalizedStudySpec when it equals that default. Stored specs name neither field: they mean
  // the defaults, which give the solves they were stored with.
  std::optional<ErrorEstimator> estimator;
  AdaptiveOptions adaptive;
  // Departure planning under forecast uncertainty (docs/ensembles.md, "Departure planning"):
  // the ensemble members to solve every departure and factor on, by member number (0 the
  // control), each once; NormalizedStudySpec sorts them. Empty: a deterministic study on the
  // dataset's weather (its canonical text and id are those it had before members existed).
  std::vector<int> members;
  // The budget's performance term: V_t at P = 1 - f and 1 + f, both among the factors. nullopt:
  // 0.05 when the factors hold 0.95 and 1.05, else 0 (the term is left out). Members only.
  std::optional<double> performance_fraction;
};

// Members one study may solve on (as one ensemble request).
inline constexpr int kMaxStudyMembers = 100;

// The samples a departure is complete with: factors x members (members 1 when deterministic).
int64_t SamplesPerDeparture(const StudySpec& spec);
// The members axis: spec.members.size(), or 1 for a deterministic study.
int64_t MemberCount(const StudySpec& spec);
// The performance fraction an ensemble study's budget uses (see StudySpec).
double StudyPerformanceFraction(const StudySpec& spec);

// The arc cost a study solves with: spec.arc_model, or hull on the converging lattice and the
// paper's single heading on the paper's.
ArcModel StudyArcModel(const StudySpec& spec);
// Where a study's arcs read the weather: at both ends on the converging lattice, at the start
// node on the paper's (the paper mode reproduces the paper's method).
ArcWeather StudyArcWeather(const StudySpec& spec);
// The estimator of a sample's error bar: spec.estimator, or least squares when the ladder has 4
// or more grids and Celik's three-grid GCI otherwise. Least squares asked for on 3 grids is the
// GCI (EstimateErrorBar falls back to it).
ErrorEstimator StudyEstimator(const StudySpec& spec);

// 0.50, 0.55, ..., 1.50 (21 factors), the paper's sweep.
std::vector<double> DefaultStudyFactors();
// The ladder of a spec that names none: {10, 12.5, 15, 17.5, 20} nm on the converging lattice
// (the route's default ladder, d_n x 1, 1.25, 1.5, 1.75, 2 at d_n 10), {10, 15, 20} nm on the
// paper's.
std::vector<double> DefaultStudyLadder(Lattice lattice = Lattice::kConverging);

// The spec with defaults filled in (factors, ladder), longitudes normalised to [-180, 180), and
// arc_model / estimator cleared where they equal the defaults.
StudySpec NormalizedStudySpec(StudySpec spec);

struct StudyLimits {
  int64_t max_solves = 200000;                  // departures x factors x grids
  int64_t max_arcs_per_grid = kDefaultMaxArcs;  // every grid of the ladder must fit
};

// Every check made before any work (members: 1 to kMaxStudyMembers numbers, each 0..999 and once;
// the factors include P = 1, and 1 +- f when a fraction f in [0, 0.5] is stated); at least one
// departure (from <= to, every > 0), at most 100000 departures, factors > 0 and finite with no
// repeats, a ladder of >= 3 spacings, strictly increasing with every ratio >= 1.1, start != finish,
// weather and polar named, adaptive target in (0, 1), and no more solves than `limits.max_solves`.
// InvalidArgument naming the field, the value and what is allowed.
Status ValidateStudySpec(const StudySpec& spec, const StudyLimits& limits = {});

// Number of departures (>= 1 for a valid schedule) and the i-th departure time.
int64_t DepartureCount(const DepartureSchedule& schedule);
double DepartureHours(const DepartureSchedule& schedule, int64_t index);
// Solves the spec asks for: departures x members x factors x ladder grids (adaptive refinements
// extra).
int64_t PlannedSolves(const StudySpec& spec);

// A stable identifier of the normalised spec: 32 hex digits of the SHA-256 of its canonical
// text (StudySpecCanonical). The same spec gives the same id on every machine, so replicas
// and restarts agree on which results belong together. A spec with the default arc model and
// estimator has the canonical text (and id) it had before those fields existed; a non-default
// one appends "|arcs=NAME" and "|estimator=NAME"; an ensemble study "|members=0,1,..|pf=F".
std::string StudyId(const StudySpec& spec);
std::string StudySpecCanonical(const StudySpec& spec);

// Why adaptive refinement stopped (kNone when it was off).
enum class RefineStop { kNone, kTargetMet, kArcBudget, kMaxRefinements, kNoRoute, kError };
const char* RefineStopName(RefineStop stop);  // "none", "target_met", "arc_budget", ...

// One grid of one sample.
struct StudyGridResult {
  double dn_nm = 0;
  bool reachable = false;
  double voyage_hours = 0;  // +inf when not reachable
  int64_t arcs = 0;         // arcs evaluated
  double solve_ms = 0;
};

// One departure and factor on every grid of its ladder.
struct StudySample {
  int32_t departure = 0;  // index into the schedule
  int32_t factor = 0;     // index into spec.factors
  int32_t member = 0;     // index into spec.members (0 for a deterministic study)
  // In the order solved: the ladder finest first, then adaptive refinements (each finer).
  std::vector<StudyGridResult> grids;
  RefineStop stop = RefineStop::kNone;
  std::string error;  // non-empty when the solve failed (the grids then may be empty)
};

// Solves a set of samples accounts for in progress: its grids, or `ladder_size` for a sample
// that failed before solving any grid (it was attempted; the reason is in its `error`).
int64_t AttemptedSolves(const std::vector<StudySample>& samples, size_t ladder_size);

// The finest grid's result, and the GCI of the three finest grids (kNoRoute when any of them
// found no route; InvalidArgument with fewer than three grids).
const StudyGridResult* FinestGrid(const StudySample& sample);
StatusOr<GciAnalysis> SampleGci(const StudySample& sample);
// The sample's error bar from the same EstimateErrorBar as a route's, over its grids finest
// first (at most the finest kLeastSquaresMaxGrids). InvalidArgument with fewer than 3 grids or a
// failed sample; a grid without a route gives a bar without a bound (not an error).
StatusOr<ErrorBar> SampleErrorBar(const StudySample& sample, ErrorEstimator estimator);

// Everything the solves of one study share: the polar and weather it names, a Router whose
// caches serve every departure and factor. Read-only during the study; thread safe.
struct StudyContext {
  const Polar* polar = nullptr;
  const WeatherSource* weather = nullptr;
  Router* router = nullptr;
  int threads = 1;  // threads inside each solve
  // An ensemble study's weather, one per spec.members entry (in its normalised order); `weather`
  // is then not used.
  std::vector<const WeatherSource*> member_weather;
};

// Solves one departure for every member and factor of the spec (the unit of work that is stored,
// streamed and spread over replicas). A failed solve is recorded in the sample's `error`, not
// returned; the status is an error only for a bad spec or index, or Cancelled.
StatusOr<std::vector<StudySample>> SolveStudyDeparture(const StudySpec& spec, int32_t departure,
                                                       const StudyContext& context,
                                                       const CancelToken* cancel = nullptr);

// The route request for one (departure, factor) on the spec's ladder (used by the above).
RouteRequest StudyRouteRequest(const StudySpec& spec, int32_t departure, int32_t factor);

}  // namespace wxroute
