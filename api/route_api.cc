#include "api/route_api.h"

#include <atomic>
#include <cmath>
#include <thread>
#include <vector>

#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "api/ensemble_convert.h"
#include "api/timestamps.h"
#include "core/weather/weather_spec.h"

namespace wxroute::api {
namespace {

// The run log's figures of a solved route: over every grid of the error bar when there is one.
void RouteFacts(const RouteResult& result, RunFacts* facts) {
  const RouteSolution& s = result.route;
  if (s.reachable) facts->voyage_hours = s.voyage_hours;
  facts->arcs = s.stats.arcs_evaluated;
  facts->solve_ms = s.stats.solve_ms;
  facts->grids = 1;
  if (!result.error_bar) return;
  const ErrorBar& b = *result.error_bar;
  facts->arcs = 0;
  facts->solve_ms = 0;
  for (const GridRun& run : b.grids) {
    facts->arcs += run.stats.arcs_evaluated;
    facts->solve_ms += run.stats.solve_ms;
  }
  facts->convergence = std::string(ConvergenceCaseName(b.gci.convergence));
  if (std::isfinite(b.gci.gci_fine)) facts->gci_fine = b.gci.gci_fine;
  if (std::isfinite(b.half_width_hours)) facts->half_width_hours = b.half_width_hours;
  facts->grids = int(b.grids.size());
  facts->estimator = std::string(ErrorEstimatorName(b.estimator));
}

}  // namespace

StatusOr<RouteRequest> RouteApi::Convert(const v1::SolveRouteRequest& in, RunFacts* facts) const {
  auto request = RouteRequestFromProto(in, limits_);
  if (!request.ok()) return request.status();
  request->solve.threads = threads_;
  // The discretisation, kept even when the solve fails later (the estimator is replaced by the
  // one the bar used).
  facts->lattice = LatticeName(request->lattice);
  facts->arc_model = ArcModelName(request->solve.arc_model);
  facts->arc_weather = ArcWeatherName(request->solve.arc_weather);
  if (request->error_bars) facts->estimator = std::string(ErrorEstimatorName(request->estimator));
  if (auto ladder = Router::LadderFor(*request); ladder.ok()) {
    facts->ladder_grids = int64_t(ladder->size());
  }
  return request;
}

StatusOr<ResolvedPolar> RouteApi::ResolvePolar(const v1::SolveRouteRequest& in, RunFacts* facts) {
  // An id (default boeck-v2) or an inline table.
  StatusOr<ResolvedPolar> polar = absl::UnknownError("no polar");
  if (in.has_polar_table()) {
    const v1::PolarTable& t = in.polar_table();
    polar = DataResolver::InlinePolar(t.name(), {t.twa_deg().begin(), t.twa_deg().end()},
                                      {t.tws_kn().begin(), t.tws_kn().end()},
                                      {t.speeds_kn().begin(), t.speeds_kn().end()});
    if (!polar.ok()) return FieldError("polar_table", polar.status());
  } else {
    polar = resolver_.FindPolar(in.polar_id().empty() ? "boeck-v2" : in.polar_id());
    if (!polar.ok()) return FieldError("polar_id", polar.status());
  }
  facts->polar_id = polar->id;
  facts->polar_sha256 = polar->sha256;
  facts->polar_name = polar->polar->name();
  return polar;
}

StatusOr<ResolvedWeather> RouteApi::ResolveWeather(const v1::SolveRouteRequest& in,
                                                   const RouteRequest& request, RunFacts* facts) {
  if (in.dataset_id().empty()) return absl::InvalidArgumentError(kDatasetIdRequired);
  facts->dataset_id = in.dataset_id();
  BoundingBox region;
  if (IsGeneratedWeatherSpec(in.dataset_id())) {
    auto r = router_.Region(request);
    if (!r.ok()) return r.status();
    region = *r;
  }
  auto weather = resolver_.Weather(in.dataset_id(), region, request.departure_hours);
  if (!weather.ok()) return FieldError("dataset_id", weather.status());
  if (!IsGeneratedWeatherSpec(in.dataset_id())) {
    facts->dataset_sha256 = absl::StrJoin(weather->sha256, ",");
    facts->dataset_version = weather->version;
  }
  facts->weather_description = weather->source->Describe();
  return weather;
}

Status RouteApi::SolveRoute(const v1::SolveRouteRequest& in, const CancelToken* cancel,
                            v1::SolveRouteResponse* out, RunFacts* facts, RouteResult* result) {
  auto request = Convert(in, facts);
  if (!request.ok()) return request.status();
  auto polar = ResolvePolar(in, facts);
  if (!polar.ok()) return polar.status();
  auto weather = ResolveWeather(in, *request, facts);
  if (!weather.ok()) return weather.status();
  auto solved = router_.Solve(*request, *polar->polar, *weather->source, cancel);
  if (!solved.ok()) return solved.status();
  RouteResultToProto(*solved, request->solve.performance_scale, out);
  ProvenanceToProto(in.dataset_id(), weather->sha256, polar->id, polar->sha256,
                    out->mutable_provenance());
  RouteFacts(*solved, facts);
  if (result != nullptr) *result = *std::move(solved);
  return absl::OkStatus();
}

StatusOr<EnsemblePlan> RouteApi::PrepareEnsemble(const v1::SolveEnsembleRequest& in,
                                                 RunFacts* facts_out) {
  auto ask = CheckEnsembleRequest(in);
  if (!ask.ok()) return ask.status();
  EnsemblePlan plan;
  RunFacts& facts = *facts_out;
  const v1::SolveRouteRequest& route = in.route();
  auto request = Convert(route, &facts);
  if (!request.ok()) return FieldError("route", request.status());
  auto polar = ResolvePolar(route, &facts);
  if (!polar.ok()) return FieldError("route", polar.status());

  facts.dataset_id = route.dataset_id();
  if (route.dataset_id().empty() || IsGeneratedWeatherSpec(route.dataset_id())) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "route.dataset_id \"%s\" is not an ensemble dataset; SolveEnsemble needs a dataset with "
        "members (ListDatasets lists them; docs/ensembles.md)",
        route.dataset_id()));
  }
  auto dataset = resolver_.FindDataset(route.dataset_id());
  if (!dataset.ok()) return FieldError("route.dataset_id", dataset.status());
  auto members = ChooseMembers(route.dataset_id(), (*dataset)->members(), ask->members);
  if (!members.ok()) return members.status();
  const std::vector<std::string> hashes = DataResolver::DatasetHashes(**dataset);
  facts.dataset_sha256 = absl::StrJoin(hashes, ",");
  facts.dataset_version = DataResolver::DatasetVersion(**dataset);
  facts.weather_description = (*dataset)->weather()->Describe();

  EnsembleOptions options;
  options.performance_fraction = ask->performance_fraction;
  options.max_total_arcs = limits_.max_ensemble_arcs;
  auto run = EnsembleRun::Start(router_, *request, *polar->polar, *std::move(members), options);
  if (!run.ok()) return run.status();

  plan.run = *std::move(run);
  plan.facts = facts;
  plan.departure_hours = request->departure_hours;
  v1::SolveEnsembleResponse& head = plan.head;
  head.set_dataset_id(route.dataset_id());
  *head.mutable_departure() = ToTimestamp(request->departure_hours);
  head.set_dn_nm(request->dn_nm);
  head.set_performance_scale(request->solve.performance_scale);
  ProvenanceToProto(route.dataset_id(), hashes, polar->id, polar->sha256,
                    head.mutable_provenance());
  return plan;
}

void RouteApi::FinishEnsemble(const EnsembleResult& result, const EnsemblePlan& plan,
                              v1::SolveEnsembleResponse* out, RunFacts* facts) {
  *out = plan.head;
  *facts = plan.facts;
  facts->arcs = EnsembleResultToProto(result, plan.departure_hours, out);
  if (result.arrival.p50_hours) facts->voyage_hours = *result.arrival.p50_hours;
  if (std::isfinite(result.budget.numerical_hours)) {
    facts->half_width_hours = result.budget.numerical_hours;
  }
  facts->solve_ms = result.total_ms;
  facts->grids = facts->ladder_grids ? int(*facts->ladder_grids) : 1;
}

Status RouteApi::SolveEnsemble(const v1::SolveEnsembleRequest& request, int threads,
                               v1::SolveEnsembleResponse* response, RunFacts* facts) {
  auto plan = PrepareEnsemble(request, facts);
  if (!plan.ok()) return plan.status();
  EnsembleRun& run = *plan->run;
  std::atomic<size_t> next{0};
  std::atomic<bool> stopped{false};
  Status stop = absl::OkStatus();
  auto work = [&] {
    for (size_t job = next++; job < run.jobs() && !stopped; job = next++) {
      if (Status s = run.Run(job, nullptr); !s.ok() && !stopped.exchange(true)) stop = s;
    }
  };
  std::vector<std::thread> pool;
  for (int i = 1; i < std::max(1, threads); ++i) pool.emplace_back(work);
  work();
  for (std::thread& t : pool) t.join();
  if (!stop.ok()) return stop;
  FinishEnsemble(run.Finish(), *plan, response, facts);
  return absl::OkStatus();
}

}  // namespace wxroute::api
