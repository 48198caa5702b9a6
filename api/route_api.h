// A route or ensemble solve from its wire request to its wire answer: the request checked
// (route_convert.h), its polar and weather resolved through a DataResolver, solved through the
// Router, the answer filled. The server (its caches as the resolver) and the CLI's --local (the
// data directory) both solve through it, so they refuse and answer alike.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "api/route_convert.h"
#include "core/common/cancel.h"
#include "core/common/status.h"
#include "core/ensemble/ensemble.h"
#include "core/router/data_resolver.h"
#include "core/router/router.h"
#include "wxroute/v1/routing.pb.h"

namespace wxroute::api {

// What a solve was, for the server's run log: filled as far as the solve got, so that a
// refused or failed request is logged with what was known of it.
struct RunFacts {
  // The discretisation (once the request converted; the estimator the one the bar used).
  std::optional<std::string> lattice, arc_model, arc_weather, estimator;
  std::optional<int64_t> ladder_grids;
  std::string polar_id, polar_sha256;  // as ResolvedPolar names it
  std::string polar_name;              // Polar::name(), for people
  std::string dataset_id;
  std::string dataset_sha256;                  // its files' SHA-256s joined with ','
  std::optional<std::string> dataset_version;  // absent for generated weather
  std::string weather_description;             // WeatherSource::Describe(), for people
  // The answer: the voyage time (ensembles: the P50), the fine grid's GCI, the bar's
  // half-width (ensembles: the budget's numerical term), the grids and arcs of every solve.
  std::optional<double> voyage_hours, gci_fine, half_width_hours;
  std::string convergence;
  int grids = 0;
  int64_t arcs = 0;
  double solve_ms = 0;
};

// A SolveEnsemble request checked and loaded: the jobs to run (one per member, and the two
// performance solves), the head of the answer and the facts so far.
struct EnsemblePlan {
  std::unique_ptr<EnsembleRun> run;
  double departure_hours = 0;
  v1::SolveEnsembleResponse head;  // dataset, departure, d_n, P, provenance
  RunFacts facts;
};

class RouteApi {
 public:
  // `threads`: threads within one solve (the server's 1: it runs solves side by side).
  RouteApi(DataResolver& resolver, Router& router, RequestLimits limits, int threads = 1)
      : resolver_(resolver), router_(router), limits_(limits), threads_(threads) {}

  // Validates and solves. Every validation error is INVALID_ARGUMENT naming the field and the
  // allowed range; unknown ids NOT_FOUND. `facts` gets what the run log keeps; `result`, when
  // given, the core's result as well. Thread safe when the resolver is.
  Status SolveRoute(const v1::SolveRouteRequest& request, const CancelToken* cancel,
                    v1::SolveRouteResponse* response, RunFacts* facts,
                    RouteResult* result = nullptr);

  // Everything of a SolveEnsemble before its members are solved, so that a request that cannot
  // be solved is refused before any work: the checks of CheckEnsembleRequest, the route (as
  // SolveRoute, errors prefixed "route: "), the polar, the dataset (an ensemble), the members
  // asked for (each in the dataset) and the arcs of all the members together. `facts` gets
  // what is known so far (also on failure), and so does the plan.
  StatusOr<EnsemblePlan> PrepareEnsemble(const v1::SolveEnsembleRequest& request, RunFacts* facts);
  // The answer of a finished ensemble (plan.head completed) and its facts: the P50 as the
  // voyage time, the budget's numerical term as the half-width, the arcs of every solve.
  static void FinishEnsemble(const EnsembleResult& result, const EnsemblePlan& plan,
                             v1::SolveEnsembleResponse* response, RunFacts* facts);
  // PrepareEnsemble, its jobs on `threads` threads here, FinishEnsemble.
  Status SolveEnsemble(const v1::SolveEnsembleRequest& request, int threads,
                       v1::SolveEnsembleResponse* response, RunFacts* facts);

 private:
  StatusOr<RouteRequest> Convert(const v1::SolveRouteRequest& request, RunFacts* facts) const;
  StatusOr<ResolvedPolar> ResolvePolar(const v1::SolveRouteRequest& request, RunFacts* facts);
  StatusOr<ResolvedWeather> ResolveWeather(const v1::SolveRouteRequest& in,
                                           const RouteRequest& request, RunFacts* facts);

  DataResolver& resolver_;
  Router& router_;
  RequestLimits limits_;
  int threads_;
};

}  // namespace wxroute::api
