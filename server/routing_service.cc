#include "server/routing_service.h"

#include <cmath>
#include <filesystem>
#include <numbers>
#include <set>

#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "core/common/time_utc.h"
#include "core/common/units.h"
#include "core/land/shoreline.h"
#include "core/polar/polar_io.h"
#include "core/router/passage.h"
#include "core/weather/weather_spec.h"
#include "google/protobuf/util/time_util.h"
#include "nlohmann/json.hpp"

namespace wxroute::server {
namespace {

using google::protobuf::Timestamp;
using google::protobuf::util::TimeUtil;

constexpr double kSecondsPerHour = 3600.0;

Timestamp ToTimestamp(double epoch_hours) {
  return TimeUtil::MillisecondsToTimestamp(std::llround(epoch_hours * kSecondsPerHour * 1000.0));
}

double ToEpochHours(const Timestamp& t) {
  return double(TimeUtil::TimestampToMilliseconds(t)) / (kSecondsPerHour * 1000.0);
}

absl::Status FieldError(const std::string& field, const absl::Status& s) {
  return absl::Status(s.code(), absl::StrFormat("%s: %s", field, std::string(s.message())));
}

template <typename Setter>
void SetIfFinite(double v, Setter set) {
  if (std::isfinite(v)) set(v);
}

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

absl::Status ValidatePositionField(const char* field, bool present, const v1::LatLon& p) {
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

}  // namespace

RoutingService::RoutingService(DataCache* cache, ServiceLimits limits)
    : cache_(cache), limits_(limits) {}

std::string RoutingService::RouteKey(const v1::SolveRouteRequest& r) {
  // The run log's format (never "-0.000"), so a client's MakeRouteKey finds the runs.
  return MakeRouteKey(r.start().lat(), r.start().lon(), r.finish().lat(), r.finish().lon());
}

StatusOr<RouteRequest> RoutingService::ToRouteRequest(const v1::SolveRouteRequest& in,
                                                      const ServiceLimits& limits) {
  if (absl::Status s = ValidatePositionField("start", in.has_start(), in.start()); !s.ok()) {
    return s;
  }
  if (absl::Status s = ValidatePositionField("finish", in.has_finish(), in.finish()); !s.ok()) {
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

void RoutingService::RecordDiscretisation(const RouteRequest& request, RunRecord* record) {
  // The discretisation, logged even when the solve fails later (the estimator is replaced by
  // the one the bar used).
  record->lattice = LatticeName(request.lattice);
  record->arc_model = ArcModelName(request.solve.arc_model);
  record->arc_weather = ArcWeatherName(request.solve.arc_weather);
  if (request.error_bars) record->estimator = std::string(ErrorEstimatorName(request.estimator));
  if (auto ladder = Router::LadderFor(request); ladder.ok()) {
    record->ladder_grids = int64_t(ladder->size());
  }
}

StatusOr<Polar> RoutingService::ResolvePolar(const v1::SolveRouteRequest& in, RunRecord* record) {
  // An id (default boeck-v2) or an inline table.
  if (in.has_polar_table()) {
    const v1::PolarTable& t = in.polar_table();
    auto p = Polar::Create(
        t.name().empty() ? "inline" : t.name(), {t.twa_deg().begin(), t.twa_deg().end()},
        {t.tws_kn().begin(), t.tws_kn().end()}, {t.speeds_kn().begin(), t.speeds_kn().end()});
    if (!p.ok()) return FieldError("polar_table", p.status());
    record->polar_id = "inline:" + p->name();
    return *p;
  }
  const std::string id = in.polar_id().empty() ? "boeck-v2" : in.polar_id();
  auto p = cache_->GetPolar(id);
  if (!p.ok()) return FieldError("polar_id", p.status());
  record->polar_id = id;
  record->polar_sha256 = p->sha256;
  return *p->polar;
}

absl::Status RoutingService::SolveRoute(const v1::SolveRouteRequest& in, const CancelToken* cancel,
                                        v1::SolveRouteResponse* out, RunRecord* record) {
  if (ValidatePositionField("start", in.has_start(), in.start()).ok() &&
      ValidatePositionField("finish", in.has_finish(), in.finish()).ok()) {
    record->route_key = RouteKey(in);
  }
  auto converted = ToRouteRequest(in, limits_);
  if (!converted.ok()) return converted.status();
  RouteRequest& request = *converted;
  RecordDiscretisation(request, record);

  auto polar = ResolvePolar(in, record);
  if (!polar.ok()) return polar.status();

  // Weather: a dataset id, or a generated field spec.
  if (in.dataset_id().empty()) {
    return absl::InvalidArgumentError(
        "dataset_id is required: a dataset id (see ListDatasets), \"synthetic:seed=N\" or "
        "\"uniform:tws=KN,twd=DEG\"");
  }
  std::shared_ptr<const WeatherSource> weather;
  std::vector<std::string> hashes;
  record->dataset_id = in.dataset_id();
  if (IsGeneratedWeatherSpec(in.dataset_id())) {
    auto region = router_.Region(request);
    if (!region.ok()) return region.status();
    auto w = MakeWeatherFromSpec(in.dataset_id(), *region, request.departure_hours);
    if (!w.ok()) return FieldError("dataset_id", w.status());
    weather = *w;
  } else {
    auto d = cache_->GetDataset(in.dataset_id());
    if (!d.ok()) return FieldError("dataset_id", d.status());
    weather = (*d)->weather();
    for (const DatasetFile& f : (*d)->files()) hashes.push_back(f.sha256);
    record->dataset_sha256 = absl::StrJoin(hashes, ",");
    record->dataset_version =
        (*d)->manifest().version.empty() ? (*d)->manifest().id : (*d)->manifest().version;
  }

  auto result = router_.Solve(request, *polar, *weather, cancel);
  if (!result.ok()) return result.status();

  // The response.
  const RouteSolution& s = result->route;
  out->set_reachable(s.reachable);
  *out->mutable_departure() = ToTimestamp(s.departure_hours);
  if (s.reachable) {
    *out->mutable_eta() = ToTimestamp(s.departure_hours + s.voyage_hours);
    out->set_voyage_hours(s.voyage_hours);
    out->set_distance_nm(s.distance_nm);
  }
  out->set_dn_nm(s.dn_nm);
  out->set_performance_scale(request.solve.performance_scale);
  out->set_arc_weather(ArcWeatherName(s.arc_weather));
  out->set_arc_model(ArcModelName(s.arc_model));
  if (s.hold_weather) {
    v1::HeldWeather* held = out->mutable_held_weather();
    if (std::isfinite(s.held_from_hours)) *held->mutable_from() = ToTimestamp(s.held_from_hours);
    held->set_hours(s.held_hours);
  }
  if (result->sailed_twa) {
    const SailedTwa& t = *result->sailed_twa;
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
    const Passage& passage = result->passage;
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
  int64_t arcs = s.stats.arcs_evaluated;
  double solve_ms = s.stats.solve_ms;
  if (result->error_bar) {
    const ErrorBar& b = *result->error_bar;
    const GciAnalysis& g = b.gci;
    v1::ErrorBar* e = out->mutable_error_bar();
    arcs = 0;
    solve_ms = 0;
    for (const GridRun& run : b.grids) {
      v1::GridResult* r = e->add_grids();
      r->set_dn_nm(run.dn_nm);
      if (run.reachable) r->set_voyage_hours(run.voyage_hours);
      StatsToProto(run.stats, r->mutable_stats());
      arcs += run.stats.arcs_evaluated;
      solve_ms += run.stats.solve_ms;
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
    record->convergence = e->convergence();
    if (e->has_gci_fine()) record->gci_fine = e->gci_fine();
    if (e->has_half_width_hours()) record->half_width_hours = e->half_width_hours();
    record->grids = int(b.grids.size());
    record->estimator = std::string(ErrorEstimatorName(b.estimator));
  } else {
    record->grids = 1;
  }
  if (result->no_route) NoRouteToProto(*result->no_route, out->mutable_no_route());
  if (result->land) {
    v1::LandReport* l = out->mutable_land();
    l->set_resolution(CoastResolutionLetter(result->land->resolution));
    if (result->land->start_moved)
      MovedToProto(*result->land->start_moved, l->mutable_start_moved());
    if (result->land->finish_moved) {
      MovedToProto(*result->land->finish_moved, l->mutable_finish_moved());
    }
    l->set_land_nodes(result->land->land_nodes);
    l->set_blocked_arcs(result->land->blocked_arcs);
  }
  v1::Provenance* prov = out->mutable_provenance();
  prov->set_dataset_id(in.dataset_id());
  for (const std::string& h : hashes) prov->add_dataset_sha256(h);
  prov->set_polar_id(record->polar_id);
  prov->set_polar_sha256(record->polar_sha256);
  prov->set_server_version(WXROUTE_VERSION);
  out->set_total_ms(result->total_ms);
  for (const Isochrone& line : result->isochrones) {
    v1::Isochrone* iso = out->add_isochrones();
    iso->set_hours(line.hours);
    *iso->mutable_time() = ToTimestamp(s.departure_hours + line.hours);
    for (const LatLon& p : line.points) {
      v1::LatLon* q = iso->add_points();
      q->set_lat(p.lat_deg);
      q->set_lon(p.lon_deg);
    }
  }
  if (s.reachable) record->voyage_hours = s.voyage_hours;
  record->arcs = arcs;
  record->solve_ms = solve_ms;
  return absl::OkStatus();
}

StatusOr<EnsemblePlan> RoutingService::PrepareEnsemble(const v1::SolveEnsembleRequest& in,
                                                       RunRecord* record) {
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
  const v1::SolveRouteRequest& route = in.route();
  if (ValidatePositionField("start", route.has_start(), route.start()).ok() &&
      ValidatePositionField("finish", route.has_finish(), route.finish()).ok()) {
    record->route_key = RouteKey(route);
  }
  auto converted = ToRouteRequest(route, limits_);
  if (!converted.ok()) return FieldError("route", converted.status());
  const RouteRequest& request = *converted;
  RecordDiscretisation(request, record);
  auto polar = ResolvePolar(route, record);
  if (!polar.ok()) return FieldError("route", polar.status());

  record->dataset_id = route.dataset_id();
  if (route.dataset_id().empty() || IsGeneratedWeatherSpec(route.dataset_id())) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "route.dataset_id \"%s\" is not an ensemble dataset; SolveEnsemble needs a dataset with "
        "members (ListDatasets lists them; docs/ensembles.md)",
        route.dataset_id()));
  }
  auto d = cache_->GetDataset(route.dataset_id());
  if (!d.ok()) return FieldError("route.dataset_id", d.status());
  const Dataset& dataset = **d;
  const std::vector<DatasetMember>& all = dataset.members();
  auto chosen = ChooseMembers(route.dataset_id(), all, {in.members().begin(), in.members().end()});
  if (!chosen.ok()) return chosen.status();
  std::vector<EnsembleMember> members = std::move(*chosen);
  std::vector<std::string> hashes;
  for (const DatasetFile& file : dataset.files()) hashes.push_back(file.sha256);
  record->dataset_sha256 = absl::StrJoin(hashes, ",");
  record->dataset_version =
      dataset.manifest().version.empty() ? dataset.manifest().id : dataset.manifest().version;

  EnsembleOptions options;
  options.performance_fraction = f;
  options.max_total_arcs = limits_.max_ensemble_arcs;
  auto run = EnsembleRun::Start(router_, request, *polar, std::move(members), options);
  if (!run.ok()) return run.status();

  EnsemblePlan plan;
  plan.run = std::move(*run);
  plan.departure_hours = request.departure_hours;
  v1::SolveEnsembleResponse& head = plan.head;
  head.set_dataset_id(route.dataset_id());
  *head.mutable_departure() = ToTimestamp(request.departure_hours);
  head.set_dn_nm(request.dn_nm);
  head.set_performance_scale(request.solve.performance_scale);
  v1::Provenance* prov = head.mutable_provenance();
  prov->set_dataset_id(route.dataset_id());
  for (const std::string& h : hashes) prov->add_dataset_sha256(h);
  prov->set_polar_id(record->polar_id);
  prov->set_polar_sha256(record->polar_sha256);
  prov->set_server_version(WXROUTE_VERSION);
  return plan;
}

void RoutingService::FinishEnsemble(const EnsembleResult& result, const EnsemblePlan& plan,
                                    v1::SolveEnsembleResponse* out, RunRecord* record) {
  *out = plan.head;
  const double t0 = plan.departure_hours;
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
  a->set_members(d.members);
  a->set_arrived(d.arrived);
  SetIfFinite(d.mean_hours, [&](double v) { a->set_mean_hours(v); });
  SetIfFinite(d.sd_hours, [&](double v) { a->set_sd_hours(v); });
  if (d.p10_hours) a->set_p10_hours(*d.p10_hours);
  if (d.p50_hours) {
    a->set_p50_hours(*d.p50_hours);
    *a->mutable_p50_eta() = ToTimestamp(t0 + *d.p50_hours);
  }
  if (d.p90_hours) a->set_p90_hours(*d.p90_hours);
  SetIfFinite(d.earliest_hours, [&](double v) { a->set_earliest_hours(v); });
  SetIfFinite(d.latest_hours, [&](double v) { a->set_latest_hours(v); });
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
  const UncertaintyBudget& b = result.budget;
  v1::UncertaintyBudget* pb = out->mutable_budget();
  SetIfFinite(b.numerical_hours, [&](double v) { pb->set_numerical_hours(v); });
  SetIfFinite(b.performance_hours, [&](double v) { pb->set_performance_hours(v); });
  pb->set_performance_fraction(b.performance_fraction);
  SetIfFinite(b.weather_hours, [&](double v) { pb->set_weather_hours(v); });
  pb->set_dominant(b.dominant);
  pb->set_verdict(b.verdict);
  SetIfFinite(result.performance_low_hours, [&](double v) { pb->set_performance_low_hours(v); });
  SetIfFinite(result.performance_high_hours, [&](double v) { pb->set_performance_high_hours(v); });
  pb->set_performance_member(result.performance_member);
  out->set_total_ms(result.total_ms);
  if (d.p50_hours) record->voyage_hours = *d.p50_hours;
  if (std::isfinite(b.numerical_hours)) record->half_width_hours = b.numerical_hours;
  record->arcs = arcs;
  record->solve_ms = result.total_ms;
  record->grids = record->ladder_grids ? int(*record->ladder_grids) : 1;
}

StatusOr<std::shared_ptr<const WeatherSource>> RoutingService::Weather(const std::string& id,
                                                                       const BoundingBox& region,
                                                                       double hours,
                                                                       std::string* version) {
  if (version != nullptr) version->clear();
  if (id.empty()) {
    return absl::InvalidArgumentError(
        "dataset_id is required: a dataset id (see ListDatasets), \"synthetic:seed=N\" or "
        "\"uniform:tws=KN,twd=DEG\"");
  }
  if (IsGeneratedWeatherSpec(id)) {
    auto w = MakeWeatherFromSpec(id, region, hours);
    if (!w.ok()) return FieldError("dataset_id", w.status());
    return *w;
  }
  auto d = cache_->GetDataset(id);
  if (!d.ok()) return FieldError("dataset_id", d.status());
  if (version != nullptr) {
    *version = (*d)->manifest().version.empty() ? (*d)->manifest().id : (*d)->manifest().version;
  }
  return (*d)->weather();
}

absl::Status RoutingService::GetWindField(const v1::GetWindFieldRequest& in, v1::WindField* out) {
  if (!in.has_time()) {
    return absl::InvalidArgumentError(
        "time is required: an RFC 3339 UTC time such as \"2000-07-01T00:00:00Z\"");
  }
  const double step = in.step_deg() == 0 ? 1.0 : in.step_deg();
  if (!std::isfinite(step) || step < 0.05 || step > 10) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "step_deg = %g is not allowed; use 0.05 to 10 degrees (default 1)", in.step_deg()));
  }
  const bool lat_ok = std::isfinite(in.lat_min()) && std::isfinite(in.lat_max()) &&
                      in.lat_min() >= -90 && in.lat_max() <= 90 && in.lat_min() < in.lat_max();
  const bool lon_ok = std::isfinite(in.lon_min()) && std::isfinite(in.lon_max()) &&
                      in.lon_min() >= -360 && in.lon_max() <= 360 && in.lon_min() < in.lon_max() &&
                      in.lon_max() - in.lon_min() <= 360;
  if (!lat_ok || !lon_ok) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "the box lat %g..%g, lon %g..%g is not allowed; need -90 <= lat_min < lat_max <= 90 and "
        "lon_min < lon_max within -360..360, at most 360 degrees wide",
        in.lat_min(), in.lat_max(), in.lon_min(), in.lon_max()));
  }
  const int64_t rows = int64_t(std::floor((in.lat_max() - in.lat_min()) / step)) + 1;
  const int64_t cols = int64_t(std::floor((in.lon_max() - in.lon_min()) / step)) + 1;
  if (rows * cols > 2500) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "the box at step_deg %g has %d x %d = %d points; at most 2500 are allowed (use a larger "
        "step or a smaller box)",
        step, rows, cols, rows * cols));
  }
  const double hours = ToEpochHours(in.time());
  BoundingBox region{in.lat_min(), in.lat_max(), in.lon_min(), in.lon_max()};
  auto weather = Weather(in.dataset_id(), region, hours);
  if (!weather.ok()) return weather.status();
  const TimeCoverage cover = (*weather)->wind_time_coverage();
  if (hours < cover.begin_hours || hours > cover.end_hours) {
    return absl::OutOfRangeError(absl::StrFormat(
        "time %s is outside the wind of dataset %s (%s to %s)", FormatUtcHours(hours),
        in.dataset_id(), FormatUtcHours(cover.begin_hours), FormatUtcHours(cover.end_hours)));
  }
  *out->mutable_time() = in.time();
  for (int64_t r = 0; r < rows; ++r) {
    for (int64_t c = 0; c < cols; ++c) {
      const double lat = in.lat_min() + double(r) * step;
      const double lon = in.lon_min() + double(c) * step;
      WeatherSample w;
      if (!(*weather)->Sample(lat, lon, hours, TimeInterpolation::kLinear, {false, false}, &w)) {
        continue;
      }
      v1::WindVector* vec = out->add_vectors();
      vec->set_lat(lat);
      vec->set_lon(NormalizeLonDeg(lon));
      vec->set_speed_kn(std::hypot(w.wind_u_mps, w.wind_v_mps) * kKnotsPerMps);
      // Blowing towards atan2(u, v); it comes from the opposite direction.
      double from = std::atan2(-w.wind_u_mps, -w.wind_v_mps) * 180.0 / std::numbers::pi;
      if (from < 0) from += 360;
      vec->set_from_deg(from);
    }
  }
  return absl::OkStatus();
}

StatusOr<std::string> RoutingService::LandGeoJson(const BoundingBox& box,
                                                  const std::string& resolution) {
  auto r = ParseCoastResolution(resolution.empty() ? "l" : resolution);
  if (!r.ok()) return FieldError("resolution", r.status());
  if (Status s = ValidateBoundingBox(box, "bbox (WEST,SOUTH,EAST,NORTH)"); !s.ok()) return s;
  const double area = (box.lat_max_deg - box.lat_min_deg) * (box.lon_max_deg - box.lon_min_deg);
  const double max_area = *r == CoastResolution::kCrude ? 1e6
                          : *r == CoastResolution::kLow ? 8000
                                                        : 1500;
  if (area > max_area) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "a bbox of %.0f square degrees is too large at resolution %s (at most %.0f); use a coarser "
        "resolution (c for the globe, l up to 8000, i up to 1500) or a smaller box",
        area, CoastResolutionLetter(*r), max_area));
  }
  auto coast = Coastline::Load(*r, box);
  if (!coast.ok()) return coast.status();
  nlohmann::json features = nlohmann::json::array();
  for (const ShorelinePiece& p : ShorelinePieces(**coast, box, 2)) {
    nlohmann::json coords = nlohmann::json::array();
    for (const LatLon& q : p.points) coords.push_back({q.lon_deg, q.lat_deg});
    nlohmann::json geometry =
        p.closed
            ? nlohmann::json{{"type", "Polygon"}, {"coordinates", nlohmann::json::array({coords})}}
            : nlohmann::json{{"type", "LineString"}, {"coordinates", coords}};
    features.push_back({{"type", "Feature"},
                        {"geometry", geometry},
                        {"properties", {{"level", p.level}, {"closed", p.closed}}}});
  }
  nlohmann::json out = {{"type", "FeatureCollection"},
                        {"resolution", CoastResolutionLetter(*r)},
                        {"attribution", "GSHHG 2.3.7 (Wessel and Smith), LGPL"},
                        {"features", features}};
  return out.dump();
}

absl::Status RoutingService::ListDatasets(v1::ListDatasetsResponse* out) {
  for (const DatasetInfo& info : cache_->ListDatasets()) {
    auto d = cache_->GetDataset(info.id);
    if (!d.ok()) return d.status();
    v1::DatasetInfo* p = out->add_datasets();
    p->set_id(info.id);
    p->set_description(info.description);
    p->set_licence(info.licence);
    p->set_attribution(info.attribution);
    p->set_version((*d)->manifest().version.empty() ? info.id : (*d)->manifest().version);
    for (const FieldSummary& f : (*d)->Summaries()) {
      v1::FieldInfo* fi = p->add_fields();
      fi->set_kind(f.kind);
      fi->set_nlat(f.grid.nlat);
      fi->set_nlon(f.grid.nlon);
      const double lat_end = f.grid.lat0_deg + f.grid.dlat_deg * (f.grid.nlat - 1);
      fi->set_lat_min(std::min(f.grid.lat0_deg, lat_end));
      fi->set_lat_max(std::max(f.grid.lat0_deg, lat_end));
      fi->set_lon_min(f.grid.lon0_deg);
      fi->set_lon_max(f.grid.lon0_deg + f.grid.dlon_deg * (f.grid.nlon - 1));
      fi->set_steps(int32_t(f.steps));
      *fi->mutable_begin() = ToTimestamp(f.begin_hours);
      *fi->mutable_end() = ToTimestamp(f.end_hours);
      fi->set_step_hours(f.step_hours);
    }
    for (const DatasetMember& m : (*d)->members()) {
      p->add_members(m.number);
      p->add_member_labels(m.label);
    }
    for (const DatasetFile& f : (*d)->files()) {
      p->add_sha256(f.sha256);
      for (const VariableChoice& c : f.choices) {
        p->add_variable_choices(absl::StrFormat("%s: %s <- %s (%s)",
                                                std::filesystem::path(f.path).filename().string(),
                                                c.role, c.variable, c.reason));
      }
    }
  }
  return absl::OkStatus();
}

namespace {
absl::Status FillPolarInfo(DataCache* cache, const std::string& id, bool user, v1::PolarInfo* p) {
  auto h = cache->GetPolar(id);
  if (!h.ok()) return h.status();
  p->set_id(id);
  p->set_twa_count(int32_t(h->polar->twa_deg().size()));
  p->set_tws_count(int32_t(h->polar->tws_kn().size()));
  p->set_max_speed_kn(h->polar->max_speed_kn());
  p->set_sha256(h->sha256);
  p->set_user(user);
  return absl::OkStatus();
}
}  // namespace

absl::Status RoutingService::ListPolars(v1::ListPolarsResponse* out) {
  for (const PolarInfo& info : cache_->ListPolars()) {
    if (absl::Status s = FillPolarInfo(cache_, info.id, !info.shipped, out->add_polars());
        !s.ok()) {
      return s;
    }
  }
  return absl::OkStatus();
}

absl::Status RoutingService::PutPolar(const v1::PutPolarRequest& in, v1::PutPolarResponse* out) {
  if (absl::Status s = cache_->PutPolar(in.id(), in.text()); !s.ok()) return s;
  // The linter's warnings as `wxroute polar lint <id>.csv` prints them (the text is stored as
  // <id>.csv; a 256 KiB text lints in milliseconds).
  for (const PolarDefect& w : LintPolarText(in.text(), in.id() + ".csv").warnings) {
    out->add_warnings(FormatPolarDefect(w));
  }
  return FillPolarInfo(cache_, in.id(), true, out->mutable_polar());
}

void RunToProto(const RunRecord& r, v1::Run* run) {
  run->set_id(r.id);
  run->set_method(r.method);
  run->set_transport(r.transport);
  if (r.received_unix_ms)
    *run->mutable_received() = TimeUtil::MillisecondsToTimestamp(r.received_unix_ms);
  if (r.started_unix_ms)
    *run->mutable_started() = TimeUtil::MillisecondsToTimestamp(r.started_unix_ms);
  if (r.finished_unix_ms)
    *run->mutable_finished() = TimeUtil::MillisecondsToTimestamp(r.finished_unix_ms);
  run->set_peer(r.peer);
  run->set_request_json(r.request_json);
  run->set_status_code(r.status_code);
  run->set_status_message(r.status_message);
  run->set_route_key(r.route_key);
  if (r.voyage_hours) run->set_voyage_hours(*r.voyage_hours);
  if (r.gci_fine) run->set_gci_fine(*r.gci_fine);
  run->set_convergence(r.convergence);
  run->set_grids(r.grids);
  run->set_arcs(r.arcs);
  run->set_solve_ms(r.solve_ms);
  run->set_dataset_id(r.dataset_id);
  run->set_dataset_sha256(r.dataset_sha256);
  run->set_polar_id(r.polar_id);
  run->set_polar_sha256(r.polar_sha256);
  run->set_server_version(r.server_version);
  run->set_request_bytes(r.request_json_bytes);
  run->set_request_sha256(r.request_sha256);
  run->set_request_truncated(r.request_json_truncated);
  if (r.lattice) run->set_lattice(*r.lattice);
  if (r.arc_model) run->set_arc_model(*r.arc_model);
  if (r.estimator) run->set_estimator(*r.estimator);
  if (r.ladder_grids) run->set_ladder_grids(int32_t(*r.ladder_grids));
  if (r.arc_weather) run->set_arc_weather(*r.arc_weather);
  if (r.dataset_version) run->set_dataset_version(*r.dataset_version);
}

}  // namespace wxroute::server
