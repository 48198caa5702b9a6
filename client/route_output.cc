#include "client/route_output.h"

#include <cmath>

#include "absl/strings/str_format.h"
#include "core/common/time_utc.h"

namespace wxroute::cli {
namespace {

// NaN and infinities have no JSON form: they are written as null.
nlohmann::json Num(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }

nlohmann::json StatsToJson(const SolveStats& s) {
  return {{"ranks", s.ranks},
          {"nodesPerRank", s.nodes_per_rank},
          {"arcsInGrid", s.arcs_in_grid},
          {"arcsEvaluated", s.arcs_evaluated},
          {"infeasibleArcs",
           {{"noSpeed", s.infeasible.no_speed},
            {"noData", s.infeasible.no_data},
            {"land", s.infeasible.land}}},
          {"solveMs", s.solve_ms}};
}

std::string Hours(double h) {
  return std::isfinite(h) ? absl::StrFormat("%.2f h", h) : std::string("no route");
}

}  // namespace

nlohmann::json GciToJson(const GciAnalysis& g) {
  nlohmann::json grids = nlohmann::json::array();
  for (int i = 0; i < 3; ++i) grids.push_back({{"dnNm", g.h[i]}, {"voyageHours", Num(g.value[i])}});
  return {{"grids", grids},
          {"convergence", std::string(ConvergenceCaseName(g.convergence))},
          {"verdict", std::string(ConvergenceCaseDescription(g.convergence))},
          {"order", Num(g.order)},
          {"orderPlausible", g.order_plausible},
          {"orderSolved", g.order_solved},
          {"r21", Num(g.r21)},
          {"r32", Num(g.r32)},
          {"extrapolatedHours", Num(g.extrapolated)},
          {"eA", Num(g.e_a)},
          {"eExt", Num(g.e_ext)},
          {"gciFine", Num(g.gci_fine)},
          {"gciCoarse", Num(g.gci_coarse)},
          {"asymptoticRatio", Num(g.asymptotic_ratio)},
          {"halfWidthHours", Num(g.HalfWidth())},
          {"iterations", g.iterations}};
}

nlohmann::json RouteResultToJson(const RouteResult& r, const RouteContext& c) {
  const RouteSolution& s = r.route;
  nlohmann::json waypoints = nlohmann::json::array();
  for (const Waypoint& w : s.waypoints) {
    waypoints.push_back({{"time", FormatUtcHours(w.time_hours, true)},
                         {"lat", w.position.lat_deg},
                         {"lon", w.position.lon_deg},
                         {"headingDeg", Num(w.heading_deg)},
                         {"cogDeg", Num(w.cog_deg)},
                         {"sogKn", Num(w.sog_kn)},
                         {"stwKn", Num(w.stw_kn)},
                         {"twsKn", Num(w.tws_kn)},
                         {"twdDeg", Num(w.twd_deg)},
                         {"twaDeg", Num(w.twa_deg)},
                         {"hsM", Num(w.hs_m)},
                         {"currentKn", Num(w.current_kn)},
                         {"currentTowardsDeg", Num(w.current_towards_deg)},
                         {"legNm", w.leg_nm}});
  }
  nlohmann::json out = {
      {"reachable", s.reachable},
      {"departure", FormatUtcHours(s.departure_hours, true)},
      {"eta", s.reachable ? nlohmann::json(FormatUtcHours(s.departure_hours + s.voyage_hours, true))
                          : nlohmann::json()},
      {"voyageHours", Num(s.voyage_hours)},
      {"distanceNm", s.reachable ? nlohmann::json(s.distance_nm) : nlohmann::json()},
      {"dnNm", s.dn_nm},
      {"performanceScale", c.performance_scale},
      {"polar", c.polar_name},
      {"weather", c.weather},
      {"waypoints", waypoints},
      {"stats", StatsToJson(s.stats)},
      {"totalMs", r.total_ms}};
  if (r.land) {
    auto moved = [](const std::optional<MovedPoint>& m) {
      if (!m) return nlohmann::json();
      return nlohmann::json{{"fromLat", m->from.lat_deg},
                            {"fromLon", m->from.lon_deg},
                            {"toLat", m->to.lat_deg},
                            {"toLon", m->to.lon_deg},
                            {"distanceNm", m->distance_nm}};
    };
    out["land"] = {{"resolution", CoastResolutionLetter(r.land->resolution)},
                   {"startMoved", moved(r.land->start_moved)},
                   {"finishMoved", moved(r.land->finish_moved)},
                   {"landNodes", r.land->land_nodes},
                   {"blockedArcs", r.land->blocked_arcs},
                   {"maskMs", r.land->mask_ms},
                   {"gridLandMs", r.land->grid_land_ms}};
  } else {
    out["land"] = nullptr;
  }
  if (r.error_bar) {
    nlohmann::json bar = GciToJson(r.error_bar->gci);
    bar["halfWidthHours"] = Num(r.error_bar->half_width_hours);
    for (size_t i = 0; i < r.error_bar->grids.size() && i < bar["grids"].size(); ++i) {
      bar["grids"][i]["stats"] = StatsToJson(r.error_bar->grids[i].stats);
    }
    out["errorBar"] = bar;
  } else {
    out["errorBar"] = nullptr;
  }
  return out;
}

std::string GciToTable(const GciAnalysis& g) {
  std::string out;
  out += absl::StrFormat("convergence        %s: %s\n", ConvergenceCaseName(g.convergence),
                         ConvergenceCaseDescription(g.convergence));
  for (int i = 0; i < 3; ++i) {
    out +=
        absl::StrFormat("grid %d             h = %-10g value = %.10g\n", i + 1, g.h[i], g.value[i]);
  }
  out += absl::StrFormat("observed order p   %.6f%s\n", g.order,
                         g.order_plausible ? "" : "  (outside 0.5-4: not a trustworthy bound)");
  out += absl::StrFormat("extrapolated       %.10g\n", g.extrapolated);
  out += absl::StrFormat("e_a                %.6f\n", g.e_a);
  out += absl::StrFormat("e_ext              %.6f\n", g.e_ext);
  out += absl::StrFormat("GCI fine           %.6f (%.4f %%)\n", g.gci_fine, 100 * g.gci_fine);
  out += absl::StrFormat("GCI coarse         %.6f\n", g.gci_coarse);
  out += absl::StrFormat("asymptotic ratio   %.6f\n", g.asymptotic_ratio);
  out += absl::StrFormat("error bar          +- %.6g\n", g.HalfWidth());
  return out;
}

std::string RouteResultToTable(const RouteResult& r, const RouteContext& c) {
  const RouteSolution& s = r.route;
  std::string out;
  const Waypoint* first = s.waypoints.empty() ? nullptr : &s.waypoints.front();
  out += absl::StrFormat("Departure    %s\n", FormatUtcHours(s.departure_hours));
  if (!s.reachable) {
    out += absl::StrFormat(
        "No route     the finish cannot be reached on the %.1f nm grid: %d arcs without speed, "
        "%d without weather data, %d across land\n",
        s.dn_nm, s.stats.infeasible.no_speed, s.stats.infeasible.no_data, s.stats.infeasible.land);
  } else {
    const double half = r.error_bar ? r.error_bar->half_width_hours : std::nan("");
    out += absl::StrFormat("ETA          %s\n", FormatUtcHours(s.departure_hours + s.voyage_hours));
    if (std::isfinite(half)) {
      out += absl::StrFormat("Voyage time  %.1f h ± %.1f h  (%.2f days, GCI %.3f %%)\n",
                             s.voyage_hours, half, s.voyage_hours / 24.0,
                             100 * r.error_bar->gci.gci_fine);
    } else {
      out += absl::StrFormat("Voyage time  %.1f h  (%.2f days)%s\n", s.voyage_hours,
                             s.voyage_hours / 24.0, r.error_bar ? ", no error bar" : "");
    }
    out += absl::StrFormat("Distance     %.1f nm sailed\n", s.distance_nm);
  }
  if (r.error_bar) {
    const GciAnalysis& g = r.error_bar->gci;
    out += absl::StrFormat("Convergence  %s: %s\n", ConvergenceCaseName(g.convergence),
                           ConvergenceCaseDescription(g.convergence));
    std::string grids;
    for (const GridRun& run : r.error_bar->grids) {
      grids += absl::StrFormat("%s%.1f nm: %s", grids.empty() ? "" : ", ", run.dn_nm,
                               Hours(run.voyage_hours));
    }
    out += absl::StrFormat("Grids        %s\n", grids);
    if (std::isfinite(g.order)) {
      out += absl::StrFormat("             observed order %.2f%s, extrapolated %s\n", g.order,
                             g.order_plausible ? "" : " (implausible)", Hours(g.extrapolated));
    }
  }
  if (r.land) {
    out += absl::StrFormat(
        "Land         avoided (GSHHG %s): %d nodes on land dropped, %d arcs "
        "across land refused\n",
        CoastResolutionName(r.land->resolution), r.land->land_nodes, r.land->blocked_arcs);
    for (const auto& [what, m] :
         {std::pair{"start", &r.land->start_moved}, std::pair{"finish", &r.land->finish_moved}}) {
      if (!*m) continue;
      out += absl::StrFormat(
          "             the %s (%.4f, %.4f) is on land: moved %.2f nm to the "
          "sea at (%.4f, %.4f)\n",
          what, (*m)->from.lat_deg, (*m)->from.lon_deg, (*m)->distance_nm, (*m)->to.lat_deg,
          (*m)->to.lon_deg);
    }
  } else {
    out += "Land         not checked (--land off)\n";
  }
  out += absl::StrFormat("Polar        %s at P = %.2f\n", c.polar_name, c.performance_scale);
  out += absl::StrFormat("Weather      %s\n", c.weather);
  int64_t arcs = s.stats.arcs_evaluated;
  if (r.error_bar) {
    arcs = 0;
    for (const GridRun& run : r.error_bar->grids) arcs += run.stats.arcs_evaluated;
  }
  out +=
      absl::StrFormat("Solve        %d ranks x %d nodes at %.1f nm, %.2f M arcs in all, %.0f ms\n",
                      s.stats.ranks, s.stats.nodes_per_rank, s.dn_nm, arcs / 1e6, r.total_ms);
  if (s.reachable && first) {
    out += "\n";
    out += absl::StrFormat("%4s  %-17s %8s %9s %5s %5s %5s %5s %5s %5s %5s %5s %5s\n", "#",
                           "time (UTC)", "lat", "lon", "hdg", "cog", "sog", "stw", "tws", "twd",
                           "twa", "hs", "cur");
    for (size_t i = 0; i < s.waypoints.size(); ++i) {
      const Waypoint& w = s.waypoints[i];
      auto d1 = [](double v) {
        return std::isfinite(v) ? absl::StrFormat("%.1f", v) : std::string("-");
      };
      auto d0 = [](double v) {
        return std::isfinite(v) ? absl::StrFormat("%.0f", v) : std::string("-");
      };
      out +=
          absl::StrFormat("%4d  %-17s %8.3f %9.3f %5s %5s %5s %5s %5s %5s %5s %5s %5s\n", i,
                          FormatUtcHours(w.time_hours), w.position.lat_deg, w.position.lon_deg,
                          d0(w.heading_deg), d0(w.cog_deg), d1(w.sog_kn), d1(w.stw_kn),
                          d1(w.tws_kn), d0(w.twd_deg), d0(w.twa_deg), d1(w.hs_m), d1(w.current_kn));
    }
  }
  return out;
}

}  // namespace wxroute::cli
