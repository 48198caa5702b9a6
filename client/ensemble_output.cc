#include "client/ensemble_output.h"

#include <cmath>

#include "absl/strings/str_format.h"
#include "api/timestamps.h"
#include "core/common/time_utc.h"

namespace wxroute::cli {
namespace {

using api::ToEpochHours;

std::string Figure(bool has, double hours, const char* none = "-") {
  return has ? absl::StrFormat("%.2f", hours) : std::string(none);
}

}  // namespace

std::string EnsembleToTable(const v1::SolveEnsembleResponse& r, const std::string& polar_name) {
  const v1::ArrivalDistribution& a = r.arrival();
  const v1::UncertaintyBudget& b = r.budget();
  const double t0 = ToEpochHours(r.departure());
  std::string out;
  out += absl::StrFormat("Ensemble     %s: %d members, %d arrived\n", r.dataset_id(), a.members(),
                         a.arrived());
  out += absl::StrFormat("Polar        %s at P %g, d_n %g nm\n", polar_name, r.performance_scale(),
                         r.dn_nm());
  out += absl::StrFormat("Departure    %s\n\n", FormatUtcHours(t0));
  out +=
      absl::StrFormat("%6s  %-14s %10s %9s  %-17s\n", "member", "label", "voyage h", "+- h", "ETA");
  for (const v1::EnsembleMemberRoute& m : r.members()) {
    out += absl::StrFormat(
        "%6d  %-14s %10s %9s  %-17s\n", m.number(), m.label(),
        Figure(m.has_voyage_hours(), m.voyage_hours(), "no route"),
        Figure(m.has_half_width_hours(), m.half_width_hours()),
        m.has_voyage_hours() ? FormatUtcHours(t0 + m.voyage_hours()) : std::string("-"));
  }
  out += "\nArrival      ";
  if (a.arrived() == 0) {
    out += "no member arrived\n";
  } else {
    out += absl::StrFormat("mean %s h, sd %s h, earliest %s h, latest %s h\n",
                           Figure(a.has_mean_hours(), a.mean_hours()),
                           Figure(a.has_sd_hours(), a.sd_hours()),
                           Figure(a.has_earliest_hours(), a.earliest_hours()),
                           Figure(a.has_latest_hours(), a.latest_hours()));
    out += absl::StrFormat(
        "             P10 %s h, P50 %s h, P90 %s h%s\n",
        Figure(a.has_p10_hours(), a.p10_hours(), "not reached"),
        Figure(a.has_p50_hours(), a.p50_hours(), "not reached"),
        Figure(a.has_p90_hours(), a.p90_hours(), "not reached"),
        a.has_p50_hours() ? " (P50 ETA " + FormatUtcHours(t0 + a.p50_hours()) + ")" : "");
  }
  for (const v1::MemberNotArrived& n : a.not_arrived()) {
    out += absl::StrFormat("Not arrived  member %d: %s\n", n.number(), n.reason());
  }
  out += "\nUncertainty budget (hours, +-)\n";
  out += absl::StrFormat("  numerical    %8s   median of the members' error bars\n",
                         Figure(b.has_numerical_hours(), b.numerical_hours(), "none"));
  out += absl::StrFormat(
      "  performance  %8s   P +-%g %% on member %d%s\n",
      Figure(b.has_performance_hours(), b.performance_hours(), "none"),
      100 * b.performance_fraction(), b.performance_member(),
      b.has_performance_low_hours() && b.has_performance_high_hours()
          ? absl::StrFormat(" (%.2f h at P x %g, %.2f h at P x %g)", b.performance_low_hours(),
                            1 - b.performance_fraction(), b.performance_high_hours(),
                            1 + b.performance_fraction())
          : std::string());
  out += absl::StrFormat("  weather      %8s   half the members' P10-P90 range\n",
                         Figure(b.has_weather_hours(), b.weather_hours(), "none"));
  out += absl::StrFormat("  verdict      %s\n", b.dominant().empty()
                                                    ? std::string("no source could be quantified")
                                                    : b.dominant() + " dominates");
  if (!r.run_id().empty()) out += absl::StrFormat("Run          %s\n", r.run_id());
  return out;
}

nlohmann::json EnsembleToGeoJson(const v1::SolveEnsembleResponse& r) {
  nlohmann::json features = nlohmann::json::array();
  if (r.corridor_size() > 0) {
    nlohmann::json ring = nlohmann::json::array();
    for (const v1::LatLon& p : r.corridor()) ring.push_back({p.lon(), p.lat()});
    features.push_back({{"type", "Feature"},
                        {"geometry", {{"type", "Polygon"}, {"coordinates", {ring}}}},
                        {"properties", {{"kind", "ensemble_corridor"}}}});
  }
  for (const v1::EnsembleMemberRoute& m : r.members()) {
    if (!m.reachable()) continue;
    nlohmann::json line = nlohmann::json::array();
    for (const v1::Waypoint& w : m.waypoints()) line.push_back({w.lon(), w.lat()});
    features.push_back({{"type", "Feature"},
                        {"geometry", {{"type", "LineString"}, {"coordinates", line}}},
                        {"properties",
                         {{"kind", "member_route"},
                          {"number", m.number()},
                          {"label", m.label()},
                          {"voyageHours", m.voyage_hours()}}}});
  }
  return {{"type", "FeatureCollection"}, {"features", features}};
}

}  // namespace wxroute::cli
