#include "server/routing_service.h"

#include <cmath>
#include <filesystem>
#include <numbers>

#include "absl/strings/str_format.h"
#include "api/ensemble_convert.h"
#include "api/route_convert.h"
#include "api/timestamps.h"
#include "core/common/time_utc.h"
#include "core/common/units.h"
#include "core/land/shoreline.h"
#include "core/polar/polar_io.h"
#include "google/protobuf/util/time_util.h"
#include "nlohmann/json.hpp"

namespace wxroute::server {
namespace {

using api::FieldError;
using api::ToEpochHours;
using api::ToTimestamp;
using google::protobuf::util::TimeUtil;

// The run log's route key of a request whose start and finish are valid positions.
void KeyRoute(const v1::SolveRouteRequest& route, RunRecord* record) {
  if (api::CheckPosition("start", route.has_start(), route.start()).ok() &&
      api::CheckPosition("finish", route.has_finish(), route.finish()).ok()) {
    record->route_key = RoutingService::RouteKey(route);
  }
}

}  // namespace

RoutingService::RoutingService(DataCache* cache, ServiceLimits limits)
    : cache_(cache), limits_(limits), resolver_(cache), api_(resolver_, router_, limits_) {}

std::string RoutingService::RouteKey(const v1::SolveRouteRequest& r) {
  // The run log's format (never "-0.000"), so a client's MakeRouteKey finds the runs.
  return MakeRouteKey(r.start().lat(), r.start().lon(), r.finish().lat(), r.finish().lon());
}

StatusOr<RouteRequest> RoutingService::ToRouteRequest(const v1::SolveRouteRequest& in,
                                                      const ServiceLimits& limits) {
  return api::RouteRequestFromProto(in, limits);
}

void RoutingService::ApplyFacts(const api::RunFacts& f, RunRecord* record) {
  record->lattice = f.lattice;
  record->arc_model = f.arc_model;
  record->arc_weather = f.arc_weather;
  record->estimator = f.estimator;
  record->ladder_grids = f.ladder_grids;
  record->polar_id = f.polar_id;
  record->polar_sha256 = f.polar_sha256;
  record->dataset_id = f.dataset_id;
  record->dataset_sha256 = f.dataset_sha256;
  record->dataset_version = f.dataset_version;
  record->voyage_hours = f.voyage_hours;
  record->gci_fine = f.gci_fine;
  record->half_width_hours = f.half_width_hours;
  record->convergence = f.convergence;
  record->grids = f.grids;
  record->arcs = f.arcs;
  record->solve_ms = f.solve_ms;
}

absl::Status RoutingService::SolveRoute(const v1::SolveRouteRequest& in, const CancelToken* cancel,
                                        v1::SolveRouteResponse* out, RunRecord* record) {
  KeyRoute(in, record);
  api::RunFacts facts;
  absl::Status s = api_.SolveRoute(in, cancel, out, &facts);
  ApplyFacts(facts, record);
  return s;
}

StatusOr<EnsemblePlan> RoutingService::PrepareEnsemble(const v1::SolveEnsembleRequest& in,
                                                       RunRecord* record) {
  // As far as the checks got: the route key once the members and fraction pass.
  if (api::CheckEnsembleRequest(in).ok()) KeyRoute(in.route(), record);
  api::RunFacts facts;
  auto plan = api_.PrepareEnsemble(in, &facts);
  ApplyFacts(facts, record);
  return plan;
}

void RoutingService::FinishEnsemble(const EnsembleResult& result, const EnsemblePlan& plan,
                                    v1::SolveEnsembleResponse* out, RunRecord* record) {
  api::RunFacts facts;
  api::RouteApi::FinishEnsemble(result, plan, out, &facts);
  ApplyFacts(facts, record);
}

StatusOr<std::shared_ptr<const WeatherSource>> RoutingService::Weather(const std::string& id,
                                                                       const BoundingBox& region,
                                                                       double hours,
                                                                       std::string* version) {
  if (version != nullptr) version->clear();
  if (id.empty()) {
    return absl::InvalidArgumentError(api::kDatasetIdRequired);
  }
  auto w = resolver_.Weather(id, region, hours);
  if (!w.ok()) return FieldError("dataset_id", w.status());
  if (version != nullptr) *version = w->version;
  return w->source;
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
