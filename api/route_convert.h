// wxroute.v1 route messages <-> the core's route types: the request checked and bounded into a
// RouteRequest, a RouteResult into the response (and back, for the CLI's outputs of a served
// route). The server and the CLI both convert through here, so they accept and answer alike.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/common/status.h"
#include "core/ensemble/ensemble.h"
#include "core/router/router.h"
#include "wxroute/v1/routing.pb.h"

namespace wxroute::api {

// The bounds a request is checked against.
struct RequestLimits {
  int64_t max_arcs_per_grid = kDefaultMaxArcs;
  size_t max_request_bytes = 1 << 20;  // a request's encoded size (checked by the transports)
  // Arcs of one SolveEnsemble over all its members (EnsembleOptions::max_total_arcs).
  int64_t max_ensemble_arcs = kDefaultMaxEnsembleArcs;
};

// The refusal of a request naming no weather.
inline constexpr char kDatasetIdRequired[] =
    "dataset_id is required: a dataset id (see ListDatasets), \"synthetic:seed=N\" or "
    "\"uniform:tws=KN,twd=DEG\"";

// `s` with its message prefixed by "field: ".
Status FieldError(const std::string& field, const Status& s);

// A position field: present, lat in -90..90, lon in -180..360 (InvalidArgument naming it).
Status CheckPosition(const char* field, bool present, const v1::LatLon& p);

// The core request of a wire request: every field checked and bounded (InvalidArgument naming
// the field and what is allowed), then Router::Plan's checks, so that nothing is loaded or
// allocated for a request that cannot be solved. One thread per solve.
StatusOr<RouteRequest> RouteRequestFromProto(const v1::SolveRouteRequest& request,
                                             const RequestLimits& limits);

void WaypointToProto(const Waypoint& w, v1::Waypoint* out);
void NoRouteToProto(const NoRoute& n, v1::NoRoute* out);

// The response of a solved route, all but its provenance, run id and nothing of the run log:
// the route, passage, stats, error bar, no-route, land report and isochrones.
void RouteResultToProto(const RouteResult& result, double performance_scale,
                        v1::SolveRouteResponse* out);

// What a route was solved on: the dataset (id, its files' SHA-256), the polar (as the run log
// names it, and its SHA-256) and this build's version.
void ProvenanceToProto(const std::string& dataset_id, const std::vector<std::string>& hashes,
                       const std::string& polar_id, const std::string& polar_sha256,
                       v1::Provenance* out);

// A response as the core's result (NaN where a field is absent), for the CLI's outputs.
RouteResult RouteResultFromProto(const v1::SolveRouteResponse& response);

}  // namespace wxroute::api
