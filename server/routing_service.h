// The server's one way into the core: route and ensemble solves go through the API layer
// (api/route_api.h) with the data cache as its resolver, and what the API reports of each solve
// becomes the run-log record. The gRPC and REST adapters both call it, so they answer alike.
#pragma once

#include <memory>
#include <string>

#include "absl/status/status.h"
#include "api/route_api.h"
#include "core/common/cancel.h"
#include "core/ensemble/ensemble.h"
#include "core/router/router.h"
#include "server/data_cache.h"
#include "server/run_log.h"
#include "wxroute/v1/routing.pb.h"

namespace wxroute::server {

// The bounds of a request (api/route_convert.h).
using ServiceLimits = api::RequestLimits;
// A SolveEnsemble request checked and loaded (api/route_api.h).
using EnsemblePlan = api::EnsemblePlan;

class RoutingService {
 public:
  RoutingService(DataCache* cache, ServiceLimits limits);

  // Validates and solves. Every validation error is INVALID_ARGUMENT naming the field and the
  // allowed range; unknown ids NOT_FOUND. `record` gets what the run log keeps (route key,
  // hours, GCI, grids, arcs, hashes); the caller fills times, peer, status. Thread safe.
  absl::Status SolveRoute(const v1::SolveRouteRequest& request, const CancelToken* cancel,
                          v1::SolveRouteResponse* response, RunRecord* record);

  // Everything of a SolveEnsemble before its members are solved, so that a request that cannot
  // be solved is refused before any work: the member count (at most kMaxEnsembleMembers), the
  // fraction, the route (as SolveRoute), the polar, the dataset (an ensemble), the members
  // asked for (each in the dataset) and the arcs of all the members together. Fills what the
  // run log keeps so far. Thread safe.
  StatusOr<EnsemblePlan> PrepareEnsemble(const v1::SolveEnsembleRequest& request,
                                         RunRecord* record);
  // The answer of a finished ensemble (plan.head completed with the members, the arrival
  // distribution, the corridor and the budget) and the run log's figures: the P50 as the
  // voyage time, the budget's numerical term as the half-width, the arcs of every solve.
  static void FinishEnsemble(const EnsembleResult& result, const EnsemblePlan& plan,
                             v1::SolveEnsembleResponse* response, RunRecord* record);

  absl::Status ListDatasets(v1::ListDatasetsResponse* response);
  // The wind on a lattice over a box at one time.
  absl::Status GetWindField(const v1::GetWindFieldRequest& request, v1::WindField* response);
  // Shorelines in the box (W,S,E,N) as a GeoJSON FeatureCollection: closed pieces as Polygons,
  // pieces of larger polygons (cut at GSHHG's bin sides) as LineStrings; property "level".
  StatusOr<std::string> LandGeoJson(const BoundingBox& box, const std::string& resolution);
  // A dataset id or generated spec as a weather source (generated over `region` from `hours`).
  // `version`, when given, gets the dataset version it is (DatasetInfo.version; empty for
  // generated weather).
  StatusOr<std::shared_ptr<const WeatherSource>> Weather(const std::string& id,
                                                         const BoundingBox& region, double hours,
                                                         std::string* version = nullptr);
  DataCache* cache() { return cache_; }
  absl::Status ListPolars(v1::ListPolarsResponse* response);
  absl::Status PutPolar(const v1::PutPolarRequest& request, v1::PutPolarResponse* response);

  // The route key the run log files a request under ("-13.917,-171.750>-17.530,-149.830").
  static std::string RouteKey(const v1::SolveRouteRequest& request);
  // The core request of a wire request: every field checked and bounded (InvalidArgument naming
  // the field and what is allowed), then Router::Plan's checks, so that nothing is loaded or
  // allocated for a request that cannot be solved.
  static StatusOr<RouteRequest> ToRouteRequest(const v1::SolveRouteRequest& request,
                                               const ServiceLimits& limits);

  Router& router() { return router_; }

 private:
  // The API's facts of a solve into the run-log record.
  static void ApplyFacts(const api::RunFacts& facts, RunRecord* record);

  DataCache* cache_;
  ServiceLimits limits_;
  Router router_;
  DataCacheResolver resolver_;
  api::RouteApi api_;
};

// Run-log record <-> API message.
void RunToProto(const RunRecord& record, v1::Run* run);

}  // namespace wxroute::server
