#include "api/ensemble_convert.h"

#include <cmath>
#include <set>

#include "absl/strings/str_format.h"
#include "api/route_convert.h"
#include "api/set_if_finite.h"
#include "api/timestamps.h"
#include "core/common/units.h"
#include "nlohmann/json.hpp"

namespace wxroute::api {
void ArrivalToProto(const ArrivalDistribution& a, double departure_hours,
                    v1::ArrivalDistribution* p) {
  p->set_members(a.members);
  p->set_arrived(a.arrived);
  SetIfFinite(a.mean_hours, [&](double v) { p->set_mean_hours(v); });
  SetIfFinite(a.sd_hours, [&](double v) { p->set_sd_hours(v); });
  if (a.p10_hours) p->set_p10_hours(*a.p10_hours);
  if (a.p50_hours) {
    p->set_p50_hours(*a.p50_hours);
    *p->mutable_p50_eta() = ToTimestamp(departure_hours + *a.p50_hours);
  }
  if (a.p90_hours) p->set_p90_hours(*a.p90_hours);
  SetIfFinite(a.earliest_hours, [&](double v) { p->set_earliest_hours(v); });
  SetIfFinite(a.latest_hours, [&](double v) { p->set_latest_hours(v); });
}

void BudgetToProto(const UncertaintyBudget& b, double low, double high, int member,
                   v1::UncertaintyBudget* p) {
  SetIfFinite(b.numerical_hours, [&](double v) { p->set_numerical_hours(v); });
  SetIfFinite(b.performance_hours, [&](double v) { p->set_performance_hours(v); });
  p->set_performance_fraction(b.performance_fraction);
  SetIfFinite(b.weather_hours, [&](double v) { p->set_weather_hours(v); });
  p->set_dominant(b.dominant);
  p->set_verdict(b.verdict);
  SetIfFinite(low, [&](double v) { p->set_performance_low_hours(v); });
  SetIfFinite(high, [&](double v) { p->set_performance_high_hours(v); });
  p->set_performance_member(member);
}

StatusOr<EnsembleAsk> CheckEnsembleRequest(const v1::SolveEnsembleRequest& in) {
  // The member count first: nothing else is looked at for a request over the bound.
  if (in.members_size() > kMaxEnsembleMembers) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "members lists %d member numbers; at most %d are allowed in one ensemble request",
        in.members_size(), kMaxEnsembleMembers));
  }
  std::set<int> asked;
  for (int number : in.members()) {
    if (number < 0 || number > 999) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "members: %d is not a member number; use 0 (the control) to 999", number));
    }
    if (!asked.insert(number).second) {
      return absl::InvalidArgumentError(
          absl::StrFormat("members: %d appears twice; list each member once", number));
    }
  }
  const double f = in.has_performance_fraction() ? in.performance_fraction() : 0.05;
  if (!std::isfinite(f) || f < 0 || f > 0.5) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "performance_fraction = %g is not allowed; use 0 to 0.5 (default 0.05 = P +-5 %%; 0 "
        "leaves the performance term out)",
        f));
  }
  if (!in.has_route()) {
    return absl::InvalidArgumentError(
        "route is required: the SolveRouteRequest to solve on every member");
  }
  EnsembleAsk ask;
  ask.members.assign(in.members().begin(), in.members().end());
  ask.performance_fraction = f;
  return ask;
}

int64_t EnsembleResultToProto(const EnsembleResult& result, double departure_hours,
                              v1::SolveEnsembleResponse* out) {
  const double t0 = departure_hours;
  int64_t arcs = 0;
  v1::ArrivalDistribution* a = out->mutable_arrival();
  for (const MemberRoute& m : result.members) {
    v1::EnsembleMemberRoute* p = out->add_members();
    p->set_number(m.number);
    p->set_label(m.label);
    p->set_reachable(m.reachable);
    if (m.reachable) {
      p->set_voyage_hours(m.voyage_hours);
      *p->mutable_eta() = ToTimestamp(t0 + m.voyage_hours);
    }
    SetIfFinite(m.half_width_hours, [&](double v) { p->set_half_width_hours(v); });
    p->set_bar_verdict(m.bar_verdict);
    for (const Waypoint& w : m.waypoints) WaypointToProto(w, p->add_waypoints());
    if (m.no_route) NoRouteToProto(*m.no_route, p->mutable_no_route());
    p->set_error(m.error);
    p->set_arcs_evaluated(m.arcs_evaluated);
    arcs += m.arcs_evaluated;
    if (!m.reachable) {
      v1::MemberNotArrived* n = a->add_not_arrived();
      n->set_number(m.number);
      n->set_reason(!m.error.empty() ? "not solved: " + m.error
                    : m.no_route     ? m.no_route->message
                                     : std::string("no route to the finish"));
    }
  }
  const ArrivalDistribution& d = result.arrival;
  ArrivalToProto(d, t0, a);
  nlohmann::json ring = nlohmann::json::array();
  for (const LatLon& q : result.corridor) {
    v1::LatLon* l = out->add_corridor();
    l->set_lat(q.lat_deg);
    l->set_lon(NormalizeLonDeg(q.lon_deg));
    ring.push_back({NormalizeLonDeg(q.lon_deg), q.lat_deg});
  }
  nlohmann::json feature = {
      {"type", "Feature"},
      {"geometry", ring.empty() ? nlohmann::json(nullptr)
                                : nlohmann::json{{"type", "Polygon"},
                                                 {"coordinates", nlohmann::json::array({ring})}}},
      {"properties",
       {{"kind", "ensemble_corridor"}, {"members", d.members}, {"arrived", d.arrived}}}};
  out->set_corridor_geojson(feature.dump());
  BudgetToProto(result.budget, result.performance_low_hours, result.performance_high_hours,
                result.performance_member, out->mutable_budget());
  out->set_total_ms(result.total_ms);
  return arcs;
}

}  // namespace wxroute::api
