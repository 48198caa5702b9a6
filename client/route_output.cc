#include "client/route_output.h"

#include <cmath>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/common/time_utc.h"
#include "core/geodesy/great_circle.h"
#include "core/router/passage.h"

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

namespace {

nlohmann::json WaypointJson(const Waypoint& w) {
  return nlohmann::json{{"time", FormatUtcHours(w.time_hours, true)},
                        {"lat", w.position.lat_deg},
                        {"lon", w.position.lon_deg},
                        {"headingDeg", Num(w.heading_deg)},
                        {"cogDeg", Num(w.cog_deg)},
                        {"sogKn", Num(w.sog_kn)},
                        {"stwKn", Num(w.stw_kn)},
                        {"twsKn", Num(w.tws_kn)},
                        {"twdDeg", Num(w.twd_deg)},
                        {"twaDeg", Num(w.twa_deg)},
                        {"heading2Deg", Num(w.heading2_deg)},
                        {"stw2Kn", Num(w.stw2_kn)},
                        {"twa2Deg", Num(w.twa2_deg)},
                        {"share1", Num(w.share1)},
                        {"hsM", Num(w.hs_m)},
                        {"currentKn", Num(w.current_kn)},
                        {"currentTowardsDeg", Num(w.current_towards_deg)},
                        {"legNm", w.leg_nm},
                        {"part", PathPartName(w.part)}};
}

nlohmann::json ErrorBarJson(const ErrorBar& b) {
  nlohmann::json bar = GciToJson(b.gci);  // the GCI fields of the three finest grids
  bar["estimator"] = std::string(ErrorEstimatorName(b.estimator));
  bar["verdict"] = b.verdict;
  bar["halfWidthHours"] = Num(b.half_width_hours);
  bar["extrapolatedHours"] = Num(b.extrapolated_hours);
  bar["grids"] = nlohmann::json::array();
  for (const GridRun& g : b.grids) {
    bar["grids"].push_back({{"dnNm", g.dn_nm},
                            {"voyageHours", Num(g.reachable ? g.voyage_hours : std::nan(""))},
                            {"stats", StatsToJson(g.stats)}});
  }
  if (b.least_squares) {
    const LeastSquaresUncertainty& l = *b.least_squares;
    bar["leastSquares"] = {{"boundAvailable", l.bound_available},
                           {"reason", l.reason},
                           {"warning", l.warning},
                           {"fit", std::string(ErrorFitName(l.fit))},
                           {"weighted", l.weighted},
                           {"order", Num(l.order)},
                           {"observedOrder", Num(l.observed_order)},
                           {"safetyFactor", Num(l.safety_factor)},
                           {"stdDevHours", Num(l.std_dev)},
                           {"uncertaintyHours", Num(l.uncertainty)}};
  }
  return bar;
}

// The route as the GeoJSON's properties: lowerCamelCase fields (the names the API uses).
nlohmann::json RouteSummaryJson(const RouteResult& r, const RouteContext& c) {
  const RouteSolution& s = r.route;
  nlohmann::json waypoints = nlohmann::json::array();
  for (const Waypoint& w : s.waypoints) waypoints.push_back(WaypointJson(w));
  nlohmann::json out = {
      {"reachable", s.reachable},
      {"departure", FormatUtcHours(s.departure_hours, true)},
      {"eta", s.reachable ? nlohmann::json(FormatUtcHours(s.departure_hours + s.voyage_hours, true))
                          : nlohmann::json()},
      {"voyageHours", Num(s.voyage_hours)},
      {"distanceNm", s.reachable ? nlohmann::json(s.distance_nm) : nlohmann::json()},
      {"dnNm", s.dn_nm},
      {"arcModel", ArcModelName(s.arc_model)},
      {"arcWeather", ArcWeatherName(s.arc_weather)},
      {"heldWeather",
       s.hold_weather
           ? nlohmann::json{{"from", std::isfinite(s.held_from_hours)
                                         ? nlohmann::json(FormatUtcHours(s.held_from_hours, true))
                                         : nlohmann::json()},
                            {"hours", s.held_hours}}
           : nlohmann::json()},
      {"performanceScale", c.performance_scale},
      {"polar", c.polar_name},
      {"weather", c.weather},
      {"waypoints", waypoints},
      {"stats", StatsToJson(s.stats)},
      {"totalMs", r.total_ms}};
  {
    // The contract's JSON (proto Passage): via, spine and the legs (absent when none).
    auto points = [](const std::vector<LatLon>& v) {
      nlohmann::json a = nlohmann::json::array();
      for (const LatLon& p : v) a.push_back({{"lat", p.lat_deg}, {"lon", p.lon_deg}});
      return a;
    };
    auto leg = [&](const Leg& l) {
      return nlohmann::json{
          {"points", points(l.points)}, {"distanceNm", l.distance_nm}, {"hours", l.hours}};
    };
    nlohmann::json passage = {{"via", points(r.passage.via)}, {"spine", points(r.passage.spine)}};
    if (r.passage.departure_leg) passage["departureLeg"] = leg(*r.passage.departure_leg);
    if (r.passage.arrival_leg) passage["arrivalLeg"] = leg(*r.passage.arrival_leg);
    out["passage"] = passage;
  }
  if (r.sailed_twa) {
    // The contract's JSON (proto SailedTwa).
    const SailedTwa& t = *r.sailed_twa;
    out["sailedTwa"] = {
        {"minDeg", t.min_deg},
        {"maxDeg", t.max_deg},
        {"twsMinKn", t.tws_min_kn},
        {"twsMaxKn", t.tws_max_kn},
        {"polarFromDeg",
         t.polar_from_deg >= 0 ? nlohmann::json(t.polar_from_deg) : nlohmann::json()},
        {"polarToDeg", t.polar_to_deg >= 0 ? nlohmann::json(t.polar_to_deg) : nlohmann::json()},
        {"anglesSource", t.angles_source},
        {"anglesNote", t.angles_note}};
  }
  if (r.no_route) {
    const NoRoute& n = *r.no_route;
    out["noRoute"] = {{"cause", std::string(NoRouteCauseName(n.cause))},
                      {"message", n.message},
                      {"lastRank", n.last_rank},
                      {"ranks", n.ranks},
                      {"lat", n.position.lat_deg},
                      {"lon", n.position.lon_deg},
                      {"time", FormatUtcHours(n.time_hours)},
                      {"onwardLand", n.onward_land},
                      {"onwardNoData", n.onward_no_data},
                      {"onwardNoSpeed", n.onward_no_speed}};
  }
  if (r.land) {
    auto moved = [](const std::optional<MovedPoint>& m) {
      if (!m) return nlohmann::json();
      return nlohmann::json{{"fromLat", m->from.lat_deg},   {"fromLon", m->from.lon_deg},
                            {"toLat", m->to.lat_deg},       {"toLon", m->to.lon_deg},
                            {"distanceNm", m->distance_nm}, {"reason", SnapReasonName(m->reason)}};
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
    out["errorBar"] = ErrorBarJson(*r.error_bar);
  } else {
    out["errorBar"] = nullptr;
  }
  return out;
}

}  // namespace

nlohmann::json RouteResultToGeoJson(const RouteResult& r, const RouteContext& c) {
  const nlohmann::json full = RouteSummaryJson(r, c);
  nlohmann::json features = nlohmann::json::array();
  nlohmann::json line = nlohmann::json::array();
  for (const Waypoint& w : r.route.waypoints)
    line.push_back({w.position.lon_deg, w.position.lat_deg});
  nlohmann::json summary = full;
  summary.erase("waypoints");
  features.push_back({{"type", "Feature"},
                      {"geometry", {{"type", "LineString"}, {"coordinates", line}}},
                      {"properties", summary}});
  size_t i = 0;
  for (const auto& w : full["waypoints"]) {
    nlohmann::json props = w;
    props["index"] = i++;
    features.push_back({{"type", "Feature"},
                        {"geometry", {{"type", "Point"}, {"coordinates", {w["lon"], w["lat"]}}}},
                        {"properties", props}});
  }
  return {{"type", "FeatureCollection"}, {"features", features}};
}

std::string TackText(const Waypoint& w) {
  if (!std::isfinite(w.share1) || !std::isfinite(w.heading_deg) || !std::isfinite(w.heading2_deg) ||
      w.share1 >= 1 - kSingleHeadingShare || w.share1 <= 0) {
    return std::string();
  }
  const auto deg = [](double d) {
    d = std::fmod(d, 360.0);
    if (d < 0) d += 360;
    return static_cast<int>(std::lround(d)) % 360;
  };
  const int first = static_cast<int>(std::lround(100 * w.share1));
  return absl::StrFormat("tack: %d%% on %03d deg, %d%% on %03d deg", first, deg(w.heading_deg),
                         100 - first, deg(w.heading2_deg));
}

std::string RouteResultToGpx(const RouteResult& r, const RouteContext& c) {
  const auto& wps = r.route.waypoints;
  std::string points_rte, points_trk;
  for (size_t i = 0; i < wps.size(); ++i) {
    const Waypoint& w = wps[i];
    std::string ext;
    auto add = [&](const char* tag, double v) {
      if (std::isfinite(v)) ext += absl::StrFormat("<wxroute:%s>%.3f</wxroute:%s>", tag, v, tag);
    };
    add("tws_kn", w.tws_kn);
    add("twd_deg", w.twd_deg);
    add("twa_deg", w.twa_deg);
    add("stw_kn", w.stw_kn);
    add("sog_kn", w.sog_kn);
    add("heading_deg", w.heading_deg);
    add("hs_m", w.hs_m);
    // The leg's second heading (a tack or gybe within the leg); on a single heading
    // heading2 = heading and share1 = 1. No leg starts at the finish.
    const bool leg = i + 1 < wps.size();
    if (leg) {
      add("heading2_deg", w.heading2_deg);
      add("twa2_deg", w.twa2_deg);
      add("stw2_kn", w.stw2_kn);
      add("share1", w.share1);
    }
    const std::string tack = leg ? TackText(w) : std::string();
    const std::string body =
        absl::StrFormat("<time>%s</time><name>%d</name>%s<extensions>%s</extensions>",
                        FormatUtcHours(w.time_hours, true), i,
                        tack.empty() ? "" : absl::StrCat("<desc>", tack, "</desc>"), ext);
    points_rte += absl::StrFormat("    <rtept lat=\"%.6f\" lon=\"%.6f\">%s</rtept>\n",
                                  w.position.lat_deg, w.position.lon_deg, body);
    points_trk += absl::StrFormat("      <trkpt lat=\"%.6f\" lon=\"%.6f\">%s</trkpt>\n",
                                  w.position.lat_deg, w.position.lon_deg, body);
  }
  const std::string desc = absl::StrFormat(
      "wxroute: %s, polar %s, P %.2f, weather %s",
      r.route.reachable ? absl::StrFormat("%.2f h", r.route.voyage_hours) : std::string("no route"),
      c.polar_name, c.performance_scale, c.weather);
  std::string escaped;
  for (char ch : desc) {
    if (ch == '&')
      escaped += "&amp;";
    else if (ch == '<')
      escaped += "&lt;";
    else if (ch == '>')
      escaped += "&gt;";
    else
      escaped += ch;
  }
  return absl::StrFormat(
      "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
      "<gpx version=\"1.1\" creator=\"wxroute %s\" xmlns=\"http://www.topografix.com/GPX/1/1\" "
      "xmlns:wxroute=\"https://wxroute.invalid/gpx/1\">\n"
      "  <metadata><desc>%s</desc></metadata>\n"
      "  <rte><name>wxroute route</name>\n%s  </rte>\n"
      "  <trk><name>wxroute track</name><trkseg>\n%s    </trkseg></trk>\n</gpx>\n",
      WXROUTE_VERSION, escaped, points_rte, points_trk);
}

std::string RouteResultToCsv(const RouteResult& r) {
  const auto& w = r.route.waypoints;
  std::string out =
      "time_utc,lat,lon,heading_deg,cog_deg,sog_kn,stw_kn,tws_kn,twd_deg,twa_deg,hs_m,current_kn,"
      "heading2_deg,twa2_deg,stw2_kn,share1\n";
  if (w.empty()) return out;
  auto num = [](double v) { return std::isfinite(v) ? absl::StrFormat("%.3f", v) : std::string(); };
  // Every whole hour from the departure, positions along each leg's great circle (linear in
  // time), sailing values of the leg under way.
  const double t0 = w.front().time_hours, t1 = w.back().time_hours;
  size_t leg = 0;
  for (double t = t0; t <= t1 + 1e-9; t += 1.0) {
    while (leg + 2 < w.size() && w[leg + 1].time_hours <= t) ++leg;
    const Waypoint& a = w[leg];
    const Waypoint& b = w[std::min(leg + 1, w.size() - 1)];
    const double span = b.time_hours - a.time_hours;
    const double f = span > 0 ? std::clamp((t - a.time_hours) / span, 0.0, 1.0) : 0.0;
    const double d = HaversineNm(a.position, b.position);
    const LatLon p =
        d > 0 ? DestinationPoint(a.position, InitialBearingDeg(a.position, b.position), f * d)
              : a.position;
    out += absl::StrFormat(
        "%s,%.5f,%.5f,%s,%s,%s,%s,%s,%s,%s,%s,%s,%s,%s,%s,%s\n", FormatUtcHours(t, true), p.lat_deg,
        p.lon_deg, num(a.heading_deg), num(a.cog_deg), num(a.sog_kn), num(a.stw_kn), num(a.tws_kn),
        num(a.twd_deg), num(a.twa_deg), num(a.hs_m), num(a.current_kn), num(a.heading2_deg),
        num(a.twa2_deg), num(a.stw2_kn),
        std::isfinite(a.share1) ? absl::StrFormat("%.4f", a.share1) : std::string());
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

namespace {

// The departure and either the ETA, voyage time and distance or why there is no route.
void AppendOutcome(const RouteResult& r, std::string& out) {
  const RouteSolution& s = r.route;
  out += absl::StrFormat("Departure    %s\n", FormatUtcHours(s.departure_hours));
  if (!s.reachable) {
    out += absl::StrFormat(
        "No route     the finish cannot be reached on the %.1f nm grid: %d arcs across land, %d "
        "without speed, %d without weather data\n",
        s.dn_nm, s.stats.infeasible.land, s.stats.infeasible.no_speed, s.stats.infeasible.no_data);
    if (r.no_route) {
      out += absl::StrFormat("Why          %s: %s\n", NoRouteCauseName(r.no_route->cause),
                             r.no_route->message);
    }
    return;
  }
  const double half = r.error_bar ? r.error_bar->half_width_hours : std::nan("");
  out += absl::StrFormat("ETA          %s\n", FormatUtcHours(s.departure_hours + s.voyage_hours));
  if (std::isfinite(half)) {
    out += absl::StrFormat("Voyage time  %.1f h ± %.1f h  (%.2f days, ±%.3f %%, %s)\n",
                           s.voyage_hours, half, s.voyage_hours / 24.0, 100 * half / s.voyage_hours,
                           ErrorEstimatorName(r.error_bar->estimator));
  } else {
    out += absl::StrFormat("Voyage time  %.1f h  (%.2f days)%s\n", s.voyage_hours,
                           s.voyage_hours / 24.0, r.error_bar ? ", no error bar" : "");
  }
  out += absl::StrFormat("Distance     %.1f nm sailed\n", s.distance_nm);
}

// The error bar's verdict, its grids and the fit or observed order behind it.
void AppendErrorBar(const ErrorBar& e, std::string& out) {
  const GciAnalysis& g = e.gci;
  out += absl::StrFormat("Error bar    %s\n", e.verdict);
  std::string grids;
  for (const GridRun& run : e.grids) {
    grids += absl::StrFormat("%s%.1f nm: %s", grids.empty() ? "" : ", ", run.dn_nm,
                             Hours(run.voyage_hours));
  }
  out += absl::StrFormat("Grids        %s\n", grids);
  if (e.least_squares) {
    const LeastSquaresUncertainty& l = *e.least_squares;
    if (l.bound_available) {
      out += absl::StrFormat("             %s fit%s, order %.2f, extrapolated %s\n",
                             ErrorFitName(l.fit), l.weighted ? " (weighted)" : "", l.order,
                             Hours(l.phi0));
    }
  } else if (std::isfinite(g.order)) {
    out += absl::StrFormat("             observed order %.2f%s, extrapolated %s\n", g.order,
                           g.order_plausible ? "" : " (implausible)", Hours(g.extrapolated));
  }
}

// The land check: what it dropped and refused, and the ends it moved off land.
void AppendLand(const RouteResult& r, std::string& out) {
  if (!r.land) {
    out += "Land         not checked (--land off)\n";
    return;
  }
  out += absl::StrFormat(
      "Land         avoided (GSHHG %s): %d nodes on land dropped, %d arcs "
      "across land refused\n",
      CoastResolutionName(r.land->resolution), r.land->land_nodes, r.land->blocked_arcs);
  for (const auto& [what, m] :
       {std::pair{"start", &r.land->start_moved}, std::pair{"finish", &r.land->finish_moved}}) {
    if (!*m) continue;
    out += absl::StrFormat(
        "             the %s (%.4f, %.4f) is %s: moved %.2f nm to connected water at "
        "(%.4f, %.4f)\n",
        what, (*m)->from.lat_deg, (*m)->from.lon_deg,
        (*m)->reason == SnapReason::kEnclosedWater ? "in enclosed water" : "on land",
        (*m)->distance_nm, (*m)->to.lat_deg, (*m)->to.lon_deg);
  }
}

// The passage's via points, spine round land and legs outside the lattice, if any.
void AppendPassage(const Passage& p, std::string& out) {
  if (p.via.empty() && p.spine.empty() && !p.departure_leg && !p.arrival_leg) return;
  auto list = [](const std::vector<LatLon>& v) {
    std::string t;
    for (const LatLon& q : v) {
      absl::StrAppend(&t, t.empty() ? "" : ", ",
                      absl::StrFormat("(%.4f, %.4f)", q.lat_deg, q.lon_deg));
    }
    return t;
  };
  std::string head = "Passage      ";
  auto line = [&](const std::string& text) {
    out += head + text + "\n";
    head = "             ";
  };
  if (!p.via.empty())
    line(absl::StrFormat("through %d via point(s): %s", p.via.size(), list(p.via)));
  if (!p.spine.empty()) {
    line(
        absl::StrFormat("round land through %d spine point(s): %s", p.spine.size(), list(p.spine)));
  }
  for (const auto& [what, leg] :
       {std::pair{"departure", &p.departure_leg}, std::pair{"arrival", &p.arrival_leg}}) {
    if (!*leg) continue;
    line(absl::StrFormat(
        "%s leg %.2f nm, %.2f h, %d turning points (out of the lattice's reach of land)", what,
        (*leg)->distance_nm, (*leg)->hours, (*leg)->points.size()));
  }
}

// The polar, the weather (and its hold past the end) and the angles sailed.
void AppendConditions(const RouteResult& r, const RouteContext& c, std::string& out) {
  const RouteSolution& s = r.route;
  out += absl::StrFormat("Polar        %s at P = %.2f\n", c.polar_name, c.performance_scale);
  out += absl::StrFormat("Weather      %s\n", c.weather);
  if (s.hold_weather) {
    out += std::isfinite(s.held_from_hours)
               ? absl::StrFormat(
                     "             held: the data end at %s; its last step was kept after that "
                     "(--hold-weather), %.2f h of the route sailed on it\n",
                     FormatUtcHours(s.held_from_hours), s.held_hours)
               : std::string("             held (--hold-weather): this weather has no end\n");
  }
  if (r.sailed_twa) {
    const SailedTwa& t = *r.sailed_twa;
    out += absl::StrFormat("TWA sailed   %.1f-%.1f deg at TWS %.1f-%.1f kn; the polar sails %s\n",
                           t.min_deg, t.max_deg, t.tws_min_kn, t.tws_max_kn,
                           t.polar_from_deg >= 0 ? absl::StrFormat("%.1f-%.1f deg there",
                                                                   t.polar_from_deg, t.polar_to_deg)
                                                 : std::string("nothing there"));
    out += absl::StrFormat("             angles: %s\n", t.angles_note);
  }
}

// The solve's size and time (arcs over all the error bar's grids) and the arc model.
void AppendSolve(const RouteResult& r, std::string& out) {
  const RouteSolution& s = r.route;
  int64_t arcs = s.stats.arcs_evaluated;
  if (r.error_bar) {
    arcs = 0;
    for (const GridRun& run : r.error_bar->grids) arcs += run.stats.arcs_evaluated;
  }
  out +=
      absl::StrFormat("Solve        %d ranks x %d nodes at %.1f nm, %.2f M arcs in all, %.0f ms\n",
                      s.stats.ranks, s.stats.nodes_per_rank, s.dn_nm, arcs / 1e6, r.total_ms);
  out += absl::StrFormat(
      "Arcs         %s, weather %s\n",
      s.arc_model == ArcModel::kHull ? "hull (tacking within arcs)" : "paper (one heading)",
      s.arc_weather == ArcWeather::kTrapezoid ? "at both ends (trapezoid)"
                                              : "at the start node (the paper's)");
}

// One row a waypoint, after a blank line and the column heads.
void AppendWaypointTable(const std::vector<Waypoint>& waypoints, std::string& out) {
  out += "\n";
  out += absl::StrFormat("%4s  %-17s %8s %9s %5s %5s %5s %5s %5s %5s %5s %5s %5s  %s\n", "#",
                         "time (UTC)", "lat", "lon", "hdg", "cog", "sog", "stw", "tws", "twd",
                         "twa", "hs", "cur", "tack/gybe: hdg2 twa2 (time on hdg2)");
  auto d1 = [](double v) {
    return std::isfinite(v) ? absl::StrFormat("%.1f", v) : std::string("-");
  };
  auto d0 = [](double v) {
    return std::isfinite(v) ? absl::StrFormat("%.0f", v) : std::string("-");
  };
  for (size_t i = 0; i < waypoints.size(); ++i) {
    const Waypoint& w = waypoints[i];
    // A leg sailed on two headings (the hull's arcs) names the second and its share of time.
    const std::string second = std::isfinite(w.share1) && w.share1 < 1
                                   ? absl::StrFormat("  %3.0f %3.0f (%2.0f %%)", w.heading2_deg,
                                                     w.twa2_deg, 100 * (1 - w.share1))
                                   : std::string();
    out +=
        absl::StrFormat("%4d  %-17s %8.3f %9.3f %5s %5s %5s %5s %5s %5s %5s %5s %5s%s\n", i,
                        FormatUtcHours(w.time_hours), w.position.lat_deg, w.position.lon_deg,
                        d0(w.heading_deg), d0(w.cog_deg), d1(w.sog_kn), d1(w.stw_kn), d1(w.tws_kn),
                        d0(w.twd_deg), d0(w.twa_deg), d1(w.hs_m), d1(w.current_kn), second);
  }
}

}  // namespace

std::string RouteResultToTable(const RouteResult& r, const RouteContext& c) {
  std::string out;
  AppendOutcome(r, out);
  if (r.error_bar) AppendErrorBar(*r.error_bar, out);
  AppendLand(r, out);
  AppendPassage(r.passage, out);
  AppendConditions(r, c, out);
  AppendSolve(r, out);
  if (r.route.reachable && !r.route.waypoints.empty()) AppendWaypointTable(r.route.waypoints, out);
  return out;
}

}  // namespace wxroute::cli
