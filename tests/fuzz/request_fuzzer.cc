// libFuzzer target: the request path of the server up to the planned work, on arbitrary bytes.
// The first byte chooses the message (even: SolveRouteRequest, odd: StudySpec), the rest is its
// JSON as a client would POST it. JSON -> proto (protobuf's JSON mapping) -> the server's
// conversion and checks -> the plan (grids, ranks, nodes, arcs; departures and solves).
//
// It must never crash, hang or exhaust memory, and whatever is accepted must be safe to run:
// every grid within the arc budget, at most 16 grids, a study's counts within its limits, and
// every route a study would solve passing the same checks. Small accepted grids are built, so
// the allocation path runs too.
#include <cstdint>
#include <cstdlib>
#include <string>

#include "api/study_convert.h"
#include "core/router/router.h"
#include "core/study/study.h"
#include "google/protobuf/util/json_util.h"
#include "server/routing_service.h"
#include "wxroute/v1/routing.pb.h"

namespace {

constexpr int64_t kMaxArcs = 250'000'000;
constexpr int64_t kBuildBelowArcs = 200'000;

bool ParseJson(const std::string& json, google::protobuf::Message* out) {
  google::protobuf::util::JsonParseOptions options;
  options.ignore_unknown_fields = false;
  return google::protobuf::util::JsonStringToMessage(json, out, options).ok();
}

void CheckPlan(const wxroute::RouteRequest& request) {
  auto plan = wxroute::Router::Plan(request);
  if (!plan.ok()) std::abort();  // accepted by the conversion, so it must plan
  if (plan->grids.empty() || plan->grids.size() > 16) std::abort();
  for (size_t g = 0; g < plan->grids.size(); ++g) {
    const wxroute::GridPlan& p = plan->grids[g];
    if (p.arcs <= 0 || p.arcs > request.max_arcs) std::abort();
    if (p.ranks < 1 || p.nodes_per_rank < 1) std::abort();
    if (p.arcs < kBuildBelowArcs) {
      wxroute::GridSpec spec;
      spec.start = request.start;
      spec.finish = request.finish;
      spec.dn_nm = plan->grids_nm[g];
      spec.half_width_nm = request.half_width_nm;
      spec.max_arcs = request.max_arcs;
      auto grid = wxroute::RouteGrid::Build(spec);
      if (!grid.ok() || (*grid)->arc_count() != p.arcs) std::abort();
    }
  }
}

void FuzzRoute(const std::string& json) {
  wxroute::v1::SolveRouteRequest in;
  if (!ParseJson(json, &in)) return;
  wxroute::server::ServiceLimits limits;
  limits.max_arcs_per_grid = kMaxArcs;
  auto request = wxroute::server::RoutingService::ToRouteRequest(in, limits);
  if (!request.ok()) {
    if (request.status().message().empty()) std::abort();  // every refusal says why
    return;
  }
  CheckPlan(*request);
}

void FuzzStudy(const std::string& json) {
  wxroute::v1::StudySpec in;
  if (!ParseJson(json, &in)) return;
  wxroute::StudyLimits limits;  // the server's defaults
  auto spec = wxroute::api::StudySpecFromProto(in, limits);
  if (!spec.ok()) {
    if (spec.status().message().empty()) std::abort();
    return;
  }
  const int64_t departures = wxroute::DepartureCount(spec->schedule);
  if (departures < 1 || departures > 100000) std::abort();
  const int64_t solves = wxroute::PlannedSolves(*spec);
  if (solves < 1 || solves > limits.max_solves) std::abort();
  if (wxroute::StudyId(*spec).size() != 32) std::abort();
  // The first and last departure at the first and last factor: the routes the study solves.
  for (const int32_t d : {int32_t{0}, int32_t(departures - 1)}) {
    for (const int32_t f : {int32_t{0}, int32_t(spec->factors.size() - 1)}) {
      CheckPlan(wxroute::StudyRouteRequest(*spec, d, f));
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const std::string json(reinterpret_cast<const char*>(data) + 1, size - 1);
  if (data[0] % 2 == 0) {
    FuzzRoute(json);
  } else {
    FuzzStudy(json);
  }
  return 0;
}
