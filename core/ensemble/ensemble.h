// Routing every member of an ensemble forecast, and the uncertainty budget (docs/ensembles.md).
//
// SolveEnsemble solves one route request once per member (each member its own weather), the
// members side by side on the caller's threads, sharing the router's grids and land work. Each
// member keeps its own numerical error bar. Over the members it reports the arrival-time
// distribution, the corridor the routes sail through, and one budget that puts the three
// sources of uncertainty in hours side by side: numerical (the error bars), performance (the
// control member at P (1 - f) and P (1 + f)) and weather (the members' spread).
//
// Pure core: no I/O. Thread safety as Router::Solve.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/common/status.h"
#include "core/router/router.h"
#include "core/weather/dataset.h"

namespace wxroute {

// Members of one ensemble request, at most (GEFS has 31, ECMWF ENS 51; room for both and more).
inline constexpr int kMaxEnsembleMembers = 100;
// Arcs one ensemble may evaluate over all its solves (every member's grids and the two
// performance solves), by default: 100 members of a 100-million-arc ladder.
inline constexpr int64_t kDefaultMaxEnsembleArcs = 10'000'000'000;

struct EnsembleMember {
  int number = 0;     // 0 the control forecast, 1.. the perturbed ones; unique, 0..999
  std::string label;  // for people, e.g. "control", "member 7"
  std::shared_ptr<const WeatherSource> weather;
};

struct EnsembleOptions {
  int threads = 1;  // members solved side by side, 1..64 (each member on one thread)
  // The budget's performance term: the control member solved again at P (1 - f) and P (1 + f),
  // f in [0, 0.5]; 0 leaves the term out.
  double performance_fraction = 0.05;
  // Bound on the arcs of all the solves together (Router::Plan's total_arcs per member, plus
  // the fine grid twice for the performance term), checked before any solve.
  int64_t max_total_arcs = kDefaultMaxEnsembleArcs;
};

struct MemberRoute {
  int number = 0;
  std::string label;
  // Why the member has no route when its solve failed (e.g. its weather does not cover the
  // departure); the other members are still solved.
  std::string error;
  bool reachable = false;
  double voyage_hours = 0;      // +inf when not reachable
  double half_width_hours = 0;  // its error bar; NaN when it has none
  std::string bar_verdict;      // the error bar's verdict, or why there is none
  std::vector<Waypoint> waypoints;
  std::optional<NoRoute> no_route;  // when solved and not reachable: why
  int64_t arcs_evaluated = 0;       // over all its grids
};

// The members' voyage times. Percentiles by linear interpolation between order statistics
// (Hyndman & Fan type 7: h = (n - 1) p over the n members sorted, members that did not arrive
// counted as later than any that did); a percentile that needs a member that did not arrive has
// no value. Mean and standard deviation (n - 1 in the denominator) over the arrived members.
struct ArrivalDistribution {
  int members = 0;
  int arrived = 0;
  double mean_hours = 0;  // NaN when none arrived
  double sd_hours = 0;    // NaN when fewer than 2 arrived
  std::optional<double> p10_hours, p50_hours, p90_hours;
  double earliest_hours = 0, latest_hours = 0;  // over the arrived; NaN when none
};

// The three sources in hours, each a half-width (+-), side by side.
struct UncertaintyBudget {
  // Numerical: the median of the arrived members' error-bar half-widths; NaN when none has one.
  double numerical_hours = 0;
  // Performance: |T(P (1 - f)) - T(P (1 + f))| / 2 on the control member (number 0, else the
  // lowest number); NaN when f is 0 or either solve does not arrive.
  double performance_hours = 0;
  double performance_fraction = 0;
  // Weather: (P90 - P10) / 2 of the members' voyage times; NaN when either is missing.
  double weather_hours = 0;
  std::string dominant;  // "numerical", "performance" or "weather"; "" when none is finite
  std::string verdict;   // one sentence with the three figures and which dominates
};

struct EnsembleResult {
  std::vector<MemberRoute> members;  // by member number
  ArrivalDistribution arrival;
  // A closed ring (first point repeated last) covering every arrived member's route; empty when
  // none arrived. Built in the frame of the great circle from start to finish: along-track bins,
  // each as wide across the track as the routes that pass through it (docs/ensembles.md).
  std::vector<LatLon> corridor;
  UncertaintyBudget budget;
  // The control's voyage time at P (1 - f) and P (1 + f) (NaN when f is 0 or it did not
  // arrive): the budget's performance term is half their difference.
  double performance_low_hours = 0, performance_high_hours = 0;
  int performance_member = 0;  // the member they were solved on
  double total_ms = 0;
};

// The members of an ensemble dataset to solve: `numbers` (each at most once, in the dataset), or
// every member when empty. InvalidArgument for a dataset without members ("not an ensemble"), a
// number it lacks (the message lists those it has), a repeated number, or more than
// kMaxEnsembleMembers.
StatusOr<std::vector<EnsembleMember>> ChooseMembers(const std::string& dataset_id,
                                                    const std::vector<DatasetMember>& all,
                                                    const std::vector<int>& numbers);

// The distribution of a set of voyage times (+inf or NaN: did not arrive).
ArrivalDistribution ArrivalStatistics(const std::vector<double>& voyage_hours);

// The budget from its three inputs (see UncertaintyBudget); NaN inputs are absent terms.
UncertaintyBudget MakeBudget(const std::vector<double>& member_half_widths_hours,
                             double performance_low_hours, double performance_high_hours,
                             double performance_fraction, const ArrivalDistribution& arrival);

// Sets b->dominant to the largest finite of the three terms (the first of equals, in the order
// numerical, performance, weather), or "" when none is finite.
void ChooseDominant(UncertaintyBudget* b);

// The corridor ring of a set of routes between start and finish (see EnsembleResult).
std::vector<LatLon> RouteCorridor(const LatLon& start, const LatLon& finish,
                                  const std::vector<std::vector<LatLon>>& routes, int bins = 48);

// SolveEnsemble in steps, for callers that run the solves on workers of their own (the
// server's pool, one job per solve): Start checks everything and plans the jobs, Run solves
// one job (any thread, each job once), Finish sums up after every job has run or failed.
class EnsembleRun {
 public:
  // The checks of SolveEnsemble, before any solve. Keeps references to `router` only.
  static StatusOr<std::unique_ptr<EnsembleRun>> Start(Router& router, const RouteRequest& request,
                                                      const Polar& polar,
                                                      std::vector<EnsembleMember> members,
                                                      const EnsembleOptions& options);
  // Jobs: the members in number order, then (f > 0) the control at P (1 - f) and P (1 + f).
  size_t jobs() const { return members_.size() + (options_.performance_fraction > 0 ? 2 : 0); }
  size_t members() const { return members_.size(); }
  // Solves job `job`. Returns Cancelled or DeadlineExceeded when the solve was stopped (the
  // ensemble must stop); any other failure is kept as the member's error and returns OK.
  Status Run(size_t job, const CancelToken* cancel);
  // Marks job `job` as failed with `why` (e.g. it threw); the member is reported not solved.
  void Fail(size_t job, const std::string& why);
  // The result, once every job has run or failed.
  EnsembleResult Finish();
  // The arcs all the jobs may evaluate (checked against options.max_total_arcs by Start).
  int64_t planned_arcs() const { return planned_arcs_; }

 private:
  EnsembleRun(Router& router, const RouteRequest& request, const Polar& polar,
              std::vector<EnsembleMember> members, const EnsembleOptions& options);
  Router& router_;
  RouteRequest request_;
  Polar polar_;
  std::vector<EnsembleMember> members_;
  EnsembleOptions options_;
  std::vector<MemberRoute> routes_;
  double performance_[2];
  int64_t planned_arcs_ = 0;
  std::chrono::steady_clock::time_point started_;
};

// Checks the members and options (1..kMaxEnsembleMembers members, numbers unique in 0..999,
// weather set, threads 1..64, f in [0, 0.5]), the request (Router::Plan) and the total arcs,
// then solves. A member that fails is reported in its MemberRoute; cancellation stops the
// whole ensemble.
StatusOr<EnsembleResult> SolveEnsemble(Router& router, const RouteRequest& request,
                                       const Polar& polar,
                                       const std::vector<EnsembleMember>& members,
                                       const EnsembleOptions& options,
                                       const CancelToken* cancel = nullptr);

}  // namespace wxroute
