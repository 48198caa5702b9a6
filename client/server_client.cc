#include "client/server_client.h"

#include <grpcpp/grpcpp.h>

#include <chrono>
#include <cmath>
#include <limits>

#include "absl/strings/str_format.h"
#include "core/router/passage.h"
#include "google/protobuf/util/time_util.h"

namespace wxroute::cli {
namespace {

using google::protobuf::util::TimeUtil;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double Hours(const google::protobuf::Timestamp& t) {
  return double(TimeUtil::TimestampToMilliseconds(t)) / 3.6e6;
}

google::protobuf::Timestamp Stamp(double epoch_hours) {
  return TimeUtil::MillisecondsToTimestamp(std::llround(epoch_hours * 3.6e6));
}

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

ServerClient::ServerClient(const std::string& address, std::string token)
    : address_(address), token_(std::move(token)) {
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(64 << 20);
  stub_ = v1::Routing::NewStub(
      grpc::CreateCustomChannel(address, grpc::InsecureChannelCredentials(), args));
}

void ServerClient::Prepare(grpc::ClientContext* ctx) const {
  ctx->set_deadline(std::chrono::system_clock::now() +
                    std::chrono::milliseconds(std::llround(deadline_seconds_ * 1000)));
  if (!token_.empty()) ctx->AddMetadata("authorization", "Bearer " + token_);
}

Status ServerClient::FromGrpc(const grpc::Status& s) const {
  if (s.ok()) return absl::OkStatus();
  if (s.error_code() == grpc::StatusCode::UNAVAILABLE) {
    return absl::UnavailableError(absl::StrFormat(
        "wxroute-server at %s is not answering (%s); start it, give --server, or use --local",
        address_, s.error_message()));
  }
  return absl::Status(static_cast<absl::StatusCode>(s.error_code()), s.error_message());
}

StatusOr<v1::SolveRouteResponse> ServerClient::SolveRoute(const v1::SolveRouteRequest& request) {
  grpc::ClientContext ctx;
  Prepare(&ctx);
  v1::SolveRouteResponse response;
  if (Status s = FromGrpc(stub_->SolveRoute(&ctx, request, &response)); !s.ok()) return s;
  return response;
}

StatusOr<v1::SolveEnsembleResponse> ServerClient::SolveEnsemble(
    const v1::SolveEnsembleRequest& request) {
  grpc::ClientContext ctx;
  Prepare(&ctx);
  v1::SolveEnsembleResponse response;
  if (Status s = FromGrpc(stub_->SolveEnsemble(&ctx, request, &response)); !s.ok()) return s;
  return response;
}

StatusOr<v1::ListRunsResponse> ServerClient::ListRuns(const v1::ListRunsRequest& request) {
  grpc::ClientContext ctx;
  Prepare(&ctx);
  v1::ListRunsResponse response;
  if (Status s = FromGrpc(stub_->ListRuns(&ctx, request, &response)); !s.ok()) return s;
  return response;
}

StatusOr<v1::Run> ServerClient::GetRun(const std::string& id) {
  grpc::ClientContext ctx;
  Prepare(&ctx);
  v1::GetRunRequest request;
  request.set_id(id);
  v1::Run response;
  if (Status s = FromGrpc(stub_->GetRun(&ctx, request, &response)); !s.ok()) return s;
  return response;
}

StatusOr<v1::ListDatasetsResponse> ServerClient::ListDatasets() {
  grpc::ClientContext ctx;
  Prepare(&ctx);
  v1::ListDatasetsResponse response;
  if (Status s = FromGrpc(stub_->ListDatasets(&ctx, {}, &response)); !s.ok()) return s;
  return response;
}

StatusOr<v1::ListPolarsResponse> ServerClient::ListPolars() {
  grpc::ClientContext ctx;
  Prepare(&ctx);
  v1::ListPolarsResponse response;
  if (Status s = FromGrpc(stub_->ListPolars(&ctx, {}, &response)); !s.ok()) return s;
  return response;
}

v1::SolveRouteRequest ToProto(const RouteRequest& r, const std::string& dataset_id,
                              const std::string& polar_id) {
  v1::SolveRouteRequest out;
  out.mutable_start()->set_lat(r.start.lat_deg);
  out.mutable_start()->set_lon(r.start.lon_deg);
  out.mutable_finish()->set_lat(r.finish.lat_deg);
  out.mutable_finish()->set_lon(r.finish.lon_deg);
  for (const LatLon& v : r.via) {
    v1::LatLon* l = out.add_via();
    l->set_lat(v.lat_deg);
    l->set_lon(v.lon_deg);
  }
  *out.mutable_departure() = Stamp(r.departure_hours);
  out.set_dn_nm(r.dn_nm);
  out.set_performance_scale(r.solve.performance_scale);
  out.set_dataset_id(dataset_id);
  out.set_polar_id(polar_id);
  out.mutable_error_bars()->set_disabled(!r.error_bars);
  out.mutable_error_bars()->set_estimator(std::string(ErrorEstimatorName(r.estimator)));
  out.mutable_options()->set_lattice(LatticeName(r.lattice));
  for (double ratio : r.ladder_ratios) out.mutable_error_bars()->add_ladder_ratios(ratio);
  v1::RouteOptions* o = out.mutable_options();
  if (r.half_width_nm) o->set_half_width_nm(*r.half_width_nm);
  o->set_time_interpolation(r.solve.time_interpolation == TimeInterpolation::kNearest
                                ? v1::TIME_INTERPOLATION_NEAREST
                                : v1::TIME_INTERPOLATION_LINEAR);
  o->set_land_resolution(r.land ? CoastResolutionLetter(*r.land) : "off");
  o->set_no_waves(!r.solve.use_waves);
  o->set_no_currents(!r.solve.use_currents);
  o->set_max_snap_nm(r.max_snap_nm);
  o->set_arc_model(r.solve.arc_model == ArcModel::kPaper ? v1::ARC_MODEL_PAPER
                                                         : v1::ARC_MODEL_HULL);
  o->set_arc_weather(ArcWeatherName(r.solve.arc_weather));
  o->set_hold_weather(r.solve.hold_weather);
  if (r.angles.beat_deg != 0) o->set_beat_angle_deg(r.angles.beat_deg);
  if (r.angles.run_deg != 0) o->set_run_angle_deg(r.angles.run_deg);
  return out;
}

RouteResult FromProto(const v1::SolveRouteResponse& in) {
  RouteResult out;
  RouteSolution& s = out.route;
  s.reachable = in.reachable();
  s.dn_nm = in.dn_nm();
  s.arc_model = in.arc_model() == "paper" ? ArcModel::kPaper : ArcModel::kHull;
  s.arc_weather = in.arc_weather() == "start" ? ArcWeather::kStartNode : ArcWeather::kTrapezoid;
  s.departure_hours = Hours(in.departure());
  s.voyage_hours =
      in.has_voyage_hours() ? in.voyage_hours() : std::numeric_limits<double>::infinity();
  s.distance_nm = in.has_distance_nm() ? in.distance_nm() : 0.0;
  s.stats = StatsFrom(in.stats());
  if (in.has_held_weather()) {
    s.hold_weather = true;
    s.held_from_hours = in.held_weather().has_from() ? Hours(in.held_weather().from())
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
  for (const v1::Waypoint& w : in.waypoints()) {
    Waypoint p;
    p.time_hours = Hours(w.time());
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
    s.waypoints.push_back(p);
  }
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
    const v1::ErrorBar& e = in.error_bar();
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
    out.error_bar = bar;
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
  if (in.has_no_route()) {
    const v1::NoRoute& p = in.no_route();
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
    n.time_hours = Hours(p.time());
    n.onward_land = p.onward_land();
    n.onward_no_data = p.onward_no_data();
    n.onward_no_speed = p.onward_no_speed();
    out.no_route = n;
  }
  out.total_ms = in.total_ms();
  return out;
}

}  // namespace wxroute::cli
