#include "api/route_convert.h"

#include <cmath>
#include <limits>

#include "absl/strings/str_format.h"
#include "api/set_if_finite.h"
#include "api/timestamps.h"
#include "core/common/units.h"
#include "core/router/passage.h"

namespace wxroute::api {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

void StatsToProto(const SolveStats& s, v1::SolveStats* out) {
  out->set_ranks(s.ranks);
  out->set_nodes_per_rank(s.nodes_per_rank);
  out->set_arcs_in_grid(s.arcs_in_grid);
  out->set_arcs_evaluated(s.arcs_evaluated);
  out->mutable_infeasible_arcs()->set_no_speed(s.infeasible.no_speed);
  out->mutable_infeasible_arcs()->set_no_data(s.infeasible.no_data);
  out->mutable_infeasible_arcs()->set_land(s.infeasible.land);
  out->set_solve_ms(s.solve_ms);
}

void MovedToProto(const MovedPoint& m, v1::MovedPoint* out) {
  out->mutable_from()->set_lat(m.from.lat_deg);
  out->mutable_from()->set_lon(m.from.lon_deg);
  out->mutable_to()->set_lat(m.to.lat_deg);
  out->mutable_to()->set_lon(m.to.lon_deg);
  out->set_distance_nm(m.distance_nm);
  out->set_reason(SnapReasonName(m.reason));
}

}  // namespace

void WaypointToProto(const Waypoint& w, v1::Waypoint* p) {
  *p->mutable_time() = ToTimestamp(w.time_hours);
  p->set_lat(w.position.lat_deg);
  p->set_lon(w.position.lon_deg);
  SetIfFinite(w.heading_deg, [&](double v) { p->set_heading_deg(v); });
  SetIfFinite(w.cog_deg, [&](double v) { p->set_cog_deg(v); });
  SetIfFinite(w.sog_kn, [&](double v) { p->set_sog_kn(v); });
  SetIfFinite(w.stw_kn, [&](double v) { p->set_stw_kn(v); });
  SetIfFinite(w.twa_deg, [&](double v) { p->set_twa_deg(v); });
  SetIfFinite(w.heading2_deg, [&](double v) { p->set_heading2_deg(v); });
  SetIfFinite(w.stw2_kn, [&](double v) { p->set_stw2_kn(v); });
  SetIfFinite(w.twa2_deg, [&](double v) { p->set_twa2_deg(v); });
  SetIfFinite(w.share1, [&](double v) { p->set_share1(v); });
  SetIfFinite(w.tws_kn, [&](double v) { p->set_tws_kn(v); });
  SetIfFinite(w.twd_deg, [&](double v) { p->set_twd_deg(v); });
  SetIfFinite(w.hs_m, [&](double v) { p->set_hs_m(v); });
  SetIfFinite(w.current_kn, [&](double v) { p->set_current_kn(v); });
  SetIfFinite(w.current_towards_deg, [&](double v) { p->set_current_towards_deg(v); });
  p->set_leg_nm(w.leg_nm);
  p->set_part(PathPartName(w.part));
}

void NoRouteToProto(const NoRoute& n, v1::NoRoute* p) {
  p->set_cause(std::string(NoRouteCauseName(n.cause)));
  p->set_message(n.message);
  p->set_last_rank(n.last_rank);
  p->set_ranks(n.ranks);
  p->mutable_position()->set_lat(n.position.lat_deg);
  p->mutable_position()->set_lon(NormalizeLonDeg(n.position.lon_deg));
  *p->mutable_time() = ToTimestamp(n.time_hours);
  p->set_onward_land(n.onward_land);
  p->set_onward_no_data(n.onward_no_data);
  p->set_onward_no_speed(n.onward_no_speed);
}

namespace {

SolveStats StatsFrom(const v1::SolveStats& s) {
  SolveStats out;
  out.ranks = s.ranks();
  out.nodes_per_rank = s.nodes_per_rank();
  out.arcs_in_grid = s.arcs_in_grid();
  out.arcs_evaluated = s.arcs_evaluated();
  out.infeasible.no_speed = s.infeasible_arcs().no_speed();
  out.infeasible.no_data = s.infeasible_arcs().no_data();
  out.infeasible.land = s.infeasible_arcs().land();
  out.solve_ms = s.solve_ms();
  return out;
}

std::optional<MovedPoint> MovedFrom(bool has, const v1::MovedPoint& m) {
  if (!has) return std::nullopt;
  return MovedPoint{{m.from().lat(), m.from().lon()},
                    {m.to().lat(), m.to().lon()},
                    m.distance_nm(),
                    SnapReasonFromName(m.reason())};
}

}  // namespace

Status FieldError(const std::string& field, const Status& s) {
  return absl::Status(s.code(), absl::StrFormat("%s: %s", field, std::string(s.message())));
}

Status CheckPosition(const char* field, bool present, const v1::LatLon& p) {
  if (!present) {
    return absl::InvalidArgumentError(
        absl::StrFormat("%s is required: {\"lat\": -90..90, \"lon\": -180..360}", field));
  }
  if (!std::isfinite(p.lat()) || p.lat() < -90 || p.lat() > 90) {
    return absl::InvalidArgumentError(
        absl::StrFormat("%s.lat = %g is out of range; allowed: -90 to 90 degrees", field, p.lat()));
  }
  if (!std::isfinite(p.lon()) || p.lon() < -180 || p.lon() > 360) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "%s.lon = %g is out of range; allowed: -180 to 360 degrees", field, p.lon()));
  }
  return absl::OkStatus();
}

StatusOr<RouteRequest> RouteRequestFromProto(const v1::SolveRouteRequest& in,
                                             const RequestLimits& limits) {
  if (absl::Status s = CheckPosition("start", in.has_start(), in.start()); !s.ok()) {
    return s;
  }
  if (absl::Status s = CheckPosition("finish", in.has_finish(), in.finish()); !s.ok()) {
    return s;
  }
  if (!in.has_departure()) {
    return absl::InvalidArgumentError(
        "departure is required: an RFC 3339 UTC time such as \"2000-07-01T00:00:00Z\"");
  }
  RouteRequest request;
  request.start = {in.start().lat(), in.start().lon()};
  request.finish = {in.finish().lat(), in.finish().lon()};
  // Checked (count, ranges, spacing) by Router::Plan, as for --local.
  for (const v1::LatLon& v : in.via()) request.via.push_back({v.lat(), v.lon()});
  request.departure_hours = ToEpochHours(in.departure());
  request.dn_nm = in.dn_nm() == 0 ? 10.0 : in.dn_nm();
  if (!std::isfinite(request.dn_nm) || request.dn_nm <= 0) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "dn_nm = %g is not allowed; the grid spacing must be > 0 nm (default 10)", in.dn_nm()));
  }
  const double scale = in.performance_scale() == 0 ? 1.0 : in.performance_scale();
  if (!std::isfinite(scale) || scale <= 0 || scale > 10) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "performance_scale = %g is not allowed; use a number above 0 and at most 10 (default 1)",
        in.performance_scale()));
  }
  request.solve.performance_scale = scale;
  request.solve.threads = 1;  // the server runs solves side by side on its workers
  request.max_arcs = limits.max_arcs_per_grid;
  request.error_bars = !in.error_bars().disabled();
  if (!in.options().lattice().empty()) {
    auto lattice = ParseLattice(in.options().lattice());
    if (!lattice.ok()) return FieldError("options.lattice", lattice.status());
    request.lattice = *lattice;
    // The paper's method: its lattice and its three-grid GCI unless the estimator is given.
    if (*lattice == Lattice::kPaper) request.estimator = ErrorEstimator::kCelikGci;
  }
  if (!in.error_bars().estimator().empty()) {
    auto estimator = ParseErrorEstimator(in.error_bars().estimator());
    if (!estimator.ok()) return FieldError("error_bars.estimator", estimator.status());
    request.estimator = *estimator;
  }
  if (in.error_bars().ladder_ratios_size() > 0) {
    request.ladder_ratios.assign(in.error_bars().ladder_ratios().begin(),
                                 in.error_bars().ladder_ratios().end());
  }
  const v1::RouteOptions& o = in.options();
  if (o.half_width_nm() < 0 || !std::isfinite(o.half_width_nm())) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "options.half_width_nm = %g is not allowed; use a distance > 0 nm, or 0 for the default",
        o.half_width_nm()));
  }
  if (o.half_width_nm() > 0) request.half_width_nm = o.half_width_nm();
  request.solve.time_interpolation = o.time_interpolation() == v1::TIME_INTERPOLATION_NEAREST
                                         ? TimeInterpolation::kNearest
                                         : TimeInterpolation::kLinear;
  request.solve.use_waves = !o.no_waves();
  request.solve.use_currents = !o.no_currents();
  request.solve.hold_weather = o.hold_weather();
  // Bounded by Router::Plan (below), as for --local.
  request.angles.beat_deg = o.beat_angle_deg();
  request.angles.run_deg = o.run_angle_deg();
  switch (o.arc_model()) {
    case v1::ARC_MODEL_UNSPECIFIED:  // the lattice's own: single-heading arcs with the paper's
      request.solve.arc_model =
          request.lattice == Lattice::kPaper ? ArcModel::kPaper : ArcModel::kHull;
      break;
    case v1::ARC_MODEL_HULL:
      request.solve.arc_model = ArcModel::kHull;
      break;
    case v1::ARC_MODEL_PAPER:
      request.solve.arc_model = ArcModel::kPaper;
      break;
    default:
      return absl::InvalidArgumentError(absl::StrFormat(
          "options.arc_model = %d is not allowed; use ARC_MODEL_HULL (1) or ARC_MODEL_PAPER (2)",
          int(o.arc_model())));
  }
  // The lattice's own by default: the paper's start-node weather with the paper's lattice.
  request.solve.arc_weather =
      request.lattice == Lattice::kPaper ? ArcWeather::kStartNode : ArcWeather::kTrapezoid;
  if (!o.arc_weather().empty()) {
    auto weather = ParseArcWeather(o.arc_weather());
    if (!weather.ok()) return FieldError("options.arc_weather", weather.status());
    request.solve.arc_weather = *weather;
  }
  if (o.land_resolution() == "off") {
    request.land.reset();
  } else if (!o.land_resolution().empty()) {
    auto r = ParseCoastResolution(o.land_resolution());
    if (!r.ok()) return FieldError("options.land_resolution", r.status());
    request.land = *r;
  }
  if (o.max_snap_nm() != 0) request.max_snap_nm = o.max_snap_nm();
  if (in.has_isochrones()) {
    const double every = in.isochrones().every_hours();
    if (!std::isfinite(every) || every <= 0 || every > 1000) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "isochrones.every_hours = %g is not allowed; use a number of hours above 0 and at most "
          "1000 (e.g. 12)",
          every));
    }
    request.isochrone_every_hours = every;
  }
  // Every count the request implies (grids, ranks, nodes, arcs) within its limit.
  if (auto plan = Router::Plan(request); !plan.ok()) return plan.status();
  return request;
}

void RouteResultToProto(const RouteResult& result, double performance_scale,
                        v1::SolveRouteResponse* out) {
  const RouteSolution& s = result.route;
  out->set_reachable(s.reachable);
  *out->mutable_departure() = ToTimestamp(s.departure_hours);
  if (s.reachable) {
    *out->mutable_eta() = ToTimestamp(s.departure_hours + s.voyage_hours);
    out->set_voyage_hours(s.voyage_hours);
    out->set_distance_nm(s.distance_nm);
  }
  out->set_dn_nm(s.dn_nm);
  out->set_performance_scale(performance_scale);
  out->set_arc_weather(ArcWeatherName(s.arc_weather));
  out->set_arc_model(ArcModelName(s.arc_model));
  if (s.hold_weather) {
    v1::HeldWeather* held = out->mutable_held_weather();
    if (std::isfinite(s.held_from_hours)) *held->mutable_from() = ToTimestamp(s.held_from_hours);
    held->set_hours(s.held_hours);
  }
  if (result.sailed_twa) {
    const SailedTwa& t = *result.sailed_twa;
    v1::SailedTwa* st = out->mutable_sailed_twa();
    st->set_min_deg(t.min_deg);
    st->set_max_deg(t.max_deg);
    st->set_tws_min_kn(t.tws_min_kn);
    st->set_tws_max_kn(t.tws_max_kn);
    if (t.polar_from_deg >= 0) st->set_polar_from_deg(t.polar_from_deg);
    if (t.polar_to_deg >= 0) st->set_polar_to_deg(t.polar_to_deg);
    st->set_angles_source(t.angles_source);
    st->set_angles_note(t.angles_note);
  }
  for (const Waypoint& w : s.waypoints) WaypointToProto(w, out->add_waypoints());
  {
    const Passage& passage = result.passage;
    auto points = [](const std::vector<LatLon>& from, auto* to) {
      for (const LatLon& q : from) {
        v1::LatLon* l = to->Add();
        l->set_lat(q.lat_deg);
        l->set_lon(NormalizeLonDeg(q.lon_deg));
      }
    };
    auto leg = [&](const Leg& from, v1::Leg* to) {
      points(from.points, to->mutable_points());
      to->set_distance_nm(from.distance_nm);
      to->set_hours(from.hours);
    };
    v1::Passage* p = out->mutable_passage();
    points(passage.via, p->mutable_via());
    points(passage.spine, p->mutable_spine());
    if (passage.departure_leg) leg(*passage.departure_leg, p->mutable_departure_leg());
    if (passage.arrival_leg) leg(*passage.arrival_leg, p->mutable_arrival_leg());
  }
  StatsToProto(s.stats, out->mutable_stats());
  if (result.error_bar) {
    const ErrorBar& b = *result.error_bar;
    const GciAnalysis& g = b.gci;
    v1::ErrorBar* e = out->mutable_error_bar();
    for (const GridRun& run : b.grids) {
      v1::GridResult* r = e->add_grids();
      r->set_dn_nm(run.dn_nm);
      if (run.reachable) r->set_voyage_hours(run.voyage_hours);
      StatsToProto(run.stats, r->mutable_stats());
    }
    e->set_convergence(std::string(ConvergenceCaseName(g.convergence)));
    e->set_verdict(b.verdict);
    e->set_estimator(std::string(ErrorEstimatorName(b.estimator)));
    SetIfFinite(g.order, [&](double v) { e->set_order(v); });
    e->set_order_plausible(g.order_plausible);
    SetIfFinite(b.extrapolated_hours, [&](double v) { e->set_extrapolated_hours(v); });
    if (b.least_squares && b.least_squares->bound_available) {
      const LeastSquaresUncertainty& l = *b.least_squares;
      e->set_fit(std::string(ErrorFitName(l.fit)));
      e->set_fit_weighted(l.weighted);
      SetIfFinite(l.order, [&](double v) { e->set_fit_order(v); });
      SetIfFinite(l.safety_factor, [&](double v) { e->set_safety_factor(v); });
      SetIfFinite(l.std_dev, [&](double v) { e->set_fit_std_dev_hours(v); });
    }
    SetIfFinite(g.e_a, [&](double v) { e->set_e_a(v); });
    SetIfFinite(g.e_ext, [&](double v) { e->set_e_ext(v); });
    SetIfFinite(g.gci_fine, [&](double v) { e->set_gci_fine(v); });
    SetIfFinite(g.gci_coarse, [&](double v) { e->set_gci_coarse(v); });
    SetIfFinite(g.asymptotic_ratio, [&](double v) { e->set_asymptotic_ratio(v); });
    SetIfFinite(b.half_width_hours, [&](double v) { e->set_half_width_hours(v); });
  }
  if (result.no_route) NoRouteToProto(*result.no_route, out->mutable_no_route());
  if (result.land) {
    v1::LandReport* l = out->mutable_land();
    l->set_resolution(CoastResolutionLetter(result.land->resolution));
    if (result.land->start_moved) MovedToProto(*result.land->start_moved, l->mutable_start_moved());
    if (result.land->finish_moved) {
      MovedToProto(*result.land->finish_moved, l->mutable_finish_moved());
    }
    l->set_land_nodes(result.land->land_nodes);
    l->set_blocked_arcs(result.land->blocked_arcs);
  }
  out->set_total_ms(result.total_ms);
  for (const Isochrone& line : result.isochrones) {
    v1::Isochrone* iso = out->add_isochrones();
    iso->set_hours(line.hours);
    *iso->mutable_time() = ToTimestamp(s.departure_hours + line.hours);
    for (const LatLon& p : line.points) {
      v1::LatLon* q = iso->add_points();
      q->set_lat(p.lat_deg);
      q->set_lon(p.lon_deg);
    }
  }
}

void ProvenanceToProto(const std::string& dataset_id, const std::vector<std::string>& hashes,
                       const std::string& polar_id, const std::string& polar_sha256,
                       v1::Provenance* out) {
  out->set_dataset_id(dataset_id);
  for (const std::string& h : hashes) out->add_dataset_sha256(h);
  out->set_polar_id(polar_id);
  out->set_polar_sha256(polar_sha256);
  out->set_server_version(WXROUTE_VERSION);
}

namespace {

Waypoint WaypointFromProto(const v1::Waypoint& w) {
  Waypoint p;
  p.time_hours = ToEpochHours(w.time());
  p.position = {w.lat(), w.lon()};
  p.heading_deg = w.has_heading_deg() ? w.heading_deg() : kNaN;
  p.cog_deg = w.has_cog_deg() ? w.cog_deg() : kNaN;
  p.sog_kn = w.has_sog_kn() ? w.sog_kn() : kNaN;
  p.stw_kn = w.has_stw_kn() ? w.stw_kn() : kNaN;
  p.twa_deg = w.has_twa_deg() ? w.twa_deg() : kNaN;
  p.heading2_deg = w.has_heading2_deg() ? w.heading2_deg() : kNaN;
  p.stw2_kn = w.has_stw2_kn() ? w.stw2_kn() : kNaN;
  p.twa2_deg = w.has_twa2_deg() ? w.twa2_deg() : kNaN;
  p.share1 = w.has_share1() ? w.share1() : kNaN;
  p.tws_kn = w.has_tws_kn() ? w.tws_kn() : kNaN;
  p.twd_deg = w.has_twd_deg() ? w.twd_deg() : kNaN;
  p.hs_m = w.has_hs_m() ? w.hs_m() : kNaN;
  p.current_kn = w.has_current_kn() ? w.current_kn() : kNaN;
  p.current_towards_deg = w.has_current_towards_deg() ? w.current_towards_deg() : kNaN;
  p.leg_nm = w.leg_nm();
  p.part = PathPartFromName(w.part());
  return p;
}

ErrorBar ErrorBarFromProto(const v1::ErrorBar& e) {
  ErrorBar bar;
  GciAnalysis& g = bar.gci;
  for (int i = 0; i < e.grids_size(); ++i) {
    const v1::GridResult& r = e.grids(i);
    const double v =
        r.has_voyage_hours() ? r.voyage_hours() : std::numeric_limits<double>::infinity();
    bar.grids.push_back({r.dn_nm(), r.has_voyage_hours(), v, StatsFrom(r.stats())});
    if (i < 3) {
      g.h[i] = r.dn_nm();
      g.value[i] = v;
    }
  }
  if (auto estimator = ParseErrorEstimator(e.estimator()); estimator.ok()) {
    bar.estimator = *estimator;
  }
  bar.verdict = e.verdict();
  bar.extrapolated_hours = e.has_extrapolated_hours() ? e.extrapolated_hours() : kNaN;
  if (!e.fit().empty()) {
    LeastSquaresUncertainty l;
    l.bound_available = e.has_half_width_hours();
    for (ErrorFit f : {ErrorFit::kPower, ErrorFit::kFirstOrder, ErrorFit::kSecondOrder,
                       ErrorFit::kFirstAndSecond}) {
      if (ErrorFitName(f) == e.fit()) l.fit = f;
    }
    l.weighted = e.fit_weighted();
    l.order = e.has_fit_order() ? e.fit_order() : kNaN;
    l.safety_factor = e.has_safety_factor() ? e.safety_factor() : kNaN;
    l.std_dev = e.has_fit_std_dev_hours() ? e.fit_std_dev_hours() : kNaN;
    l.phi0 = bar.extrapolated_hours;
    l.uncertainty = e.has_half_width_hours() ? e.half_width_hours() : kNaN;
    bar.least_squares = l;
  }
  for (ConvergenceCase c :
       {ConvergenceCase::kMonotone, ConvergenceCase::kOscillatory, ConvergenceCase::kDiverging,
        ConvergenceCase::kDegenerate, ConvergenceCase::kNoRoute}) {
    if (ConvergenceCaseName(c) == e.convergence()) g.convergence = c;
  }
  g.order = e.has_order() ? e.order() : kNaN;
  g.order_plausible = e.order_plausible();
  g.order_solved = e.has_order();
  g.extrapolated = bar.estimator == ErrorEstimator::kCelikGci ? bar.extrapolated_hours : kNaN;
  g.e_a = e.has_e_a() ? e.e_a() : kNaN;
  g.e_ext = e.has_e_ext() ? e.e_ext() : kNaN;
  g.gci_fine = e.has_gci_fine() ? e.gci_fine() : kNaN;
  g.gci_coarse = e.has_gci_coarse() ? e.gci_coarse() : kNaN;
  g.asymptotic_ratio = e.has_asymptotic_ratio() ? e.asymptotic_ratio() : kNaN;
  g.r21 = g.h[1] / g.h[0];
  g.r32 = g.h[2] / g.h[1];
  bar.half_width_hours = e.has_half_width_hours() ? e.half_width_hours() : kNaN;
  return bar;
}

NoRoute NoRouteFromProto(const v1::NoRoute& p) {
  NoRoute n;
  for (NoRouteCause c :
       {NoRouteCause::kLandAtStart, NoRouteCause::kLandAtFinish, NoRouteCause::kLandCorridor,
        NoRouteCause::kWeatherEnds, NoRouteCause::kNoWeather, NoRouteCause::kNoSpeed}) {
    if (NoRouteCauseName(c) == p.cause()) n.cause = c;
  }
  n.message = p.message();
  n.last_rank = p.last_rank();
  n.ranks = p.ranks();
  n.position = {p.position().lat(), p.position().lon()};
  n.time_hours = ToEpochHours(p.time());
  n.onward_land = p.onward_land();
  n.onward_no_data = p.onward_no_data();
  n.onward_no_speed = p.onward_no_speed();
  return n;
}

}  // namespace

RouteResult RouteResultFromProto(const v1::SolveRouteResponse& in) {
  RouteResult out;
  RouteSolution& s = out.route;
  s.reachable = in.reachable();
  s.dn_nm = in.dn_nm();
  s.arc_model = in.arc_model() == "paper" ? ArcModel::kPaper : ArcModel::kHull;
  s.arc_weather = in.arc_weather() == "start" ? ArcWeather::kStartNode : ArcWeather::kTrapezoid;
  s.departure_hours = ToEpochHours(in.departure());
  s.voyage_hours =
      in.has_voyage_hours() ? in.voyage_hours() : std::numeric_limits<double>::infinity();
  s.distance_nm = in.has_distance_nm() ? in.distance_nm() : 0.0;
  s.stats = StatsFrom(in.stats());
  if (in.has_held_weather()) {
    s.hold_weather = true;
    s.held_from_hours = in.held_weather().has_from() ? ToEpochHours(in.held_weather().from())
                                                     : std::numeric_limits<double>::infinity();
    s.held_hours = in.held_weather().hours();
  }
  if (in.has_sailed_twa()) {
    const v1::SailedTwa& t = in.sailed_twa();
    SailedTwa& st = out.sailed_twa.emplace();
    st.min_deg = t.min_deg();
    st.max_deg = t.max_deg();
    st.tws_min_kn = t.tws_min_kn();
    st.tws_max_kn = t.tws_max_kn();
    st.polar_from_deg = t.has_polar_from_deg() ? t.polar_from_deg() : -1;
    st.polar_to_deg = t.has_polar_to_deg() ? t.polar_to_deg() : -1;
    st.angles_source = t.angles_source();
    st.angles_note = t.angles_note();
  }
  for (const v1::Waypoint& w : in.waypoints()) s.waypoints.push_back(WaypointFromProto(w));
  if (in.has_passage()) {
    const v1::Passage& pp = in.passage();
    auto points = [](const auto& list) {
      std::vector<LatLon> v;
      for (const v1::LatLon& l : list) v.push_back({l.lat(), l.lon()});
      return v;
    };
    auto leg = [&](const v1::Leg& l) {
      return Leg{points(l.points()), l.distance_nm(), l.hours()};
    };
    out.passage.via = points(pp.via());
    out.passage.spine = points(pp.spine());
    if (pp.has_departure_leg()) out.passage.departure_leg = leg(pp.departure_leg());
    if (pp.has_arrival_leg()) out.passage.arrival_leg = leg(pp.arrival_leg());
  }
  if (in.has_error_bar() && in.error_bar().grids_size() >= 3) {
    out.error_bar = ErrorBarFromProto(in.error_bar());
  }
  if (in.has_land()) {
    LandReport l;
    auto r = ParseCoastResolution(in.land().resolution());
    if (r.ok()) l.resolution = *r;
    l.start_moved = MovedFrom(in.land().has_start_moved(), in.land().start_moved());
    l.finish_moved = MovedFrom(in.land().has_finish_moved(), in.land().finish_moved());
    l.land_nodes = in.land().land_nodes();
    l.blocked_arcs = in.land().blocked_arcs();
    out.land = l;
  }
  if (in.has_no_route()) out.no_route = NoRouteFromProto(in.no_route());
  out.total_ms = in.total_ms();
  return out;
}

}  // namespace wxroute::api
