#include "core/router/router.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <system_error>
#include <thread>

#include "absl/functional/function_ref.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "core/common/time_utc.h"
#include "core/cost/arc_cost.h"
#include "core/land/water_path.h"
#include "core/router/passage.h"
#include "core/weather/held_weather.h"

namespace wxroute {
namespace {

using Clock = std::chrono::steady_clock;

double MsSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

std::string GridKey(const GridSpec& s) {
  return absl::StrFormat("%.17g,%.17g,%.17g,%.17g,%.17g,%s,%d,%s,%.17g", s.start.lat_deg,
                         s.start.lon_deg, s.finish.lat_deg, s.finish.lon_deg, s.dn_nm,
                         s.half_width_nm ? absl::StrFormat("%.17g", *s.half_width_nm) : "-",
                         s.max_arcs, LatticeName(s.lattice), s.cone_max_deg);
}

// A polar with a request's angles, keyed by everything Polar::Create reads (exact: the bytes of
// the tables) and the angles.
std::string PolarKey(const Polar& p, const RequestAngles& a) {
  std::string key = absl::StrFormat("%s|%d|%d|%.17g|%.17g|", p.name(), p.twa_deg().size(),
                                    p.tws_kn().size(), a.beat_deg, a.run_deg);
  for (const std::vector<double>* v :
       {&p.twa_deg(), &p.tws_kn(), &p.speed_kn(), &p.angles().beat_deg, &p.angles().run_deg}) {
    key.append(reinterpret_cast<const char*>(v->data()), v->size() * sizeof(double));
    key += '|';
  }
  return key;
}

Status ValidateAngles(const RequestAngles& a) {
  if (!std::isfinite(a.beat_deg) || (a.beat_deg != 0 && (a.beat_deg < 20 || a.beat_deg > 90))) {
    return InvalidArgument(
        "beat_angle_deg (--beat-angle) = %g is not allowed; the beat angle must be within 20 to "
        "90 degrees, or 0 for the polar's own",
        a.beat_deg);
  }
  if (!std::isfinite(a.run_deg) || (a.run_deg != 0 && (a.run_deg < 90 || a.run_deg > 180))) {
    return InvalidArgument(
        "run_angle_deg (--run-angle) = %g is not allowed; the run angle must be within 90 to 180 "
        "degrees, or 0 for the polar's own",
        a.run_deg);
  }
  if (a.beat_deg != 0 && a.run_deg != 0 && !(a.run_deg > a.beat_deg)) {
    return InvalidArgument(
        "run_angle_deg (--run-angle) = %g is not above beat_angle_deg (--beat-angle) = %g; the "
        "run angle must be the larger",
        a.run_deg, a.beat_deg);
  }
  return absl::OkStatus();
}

// The TWA range the route sails and the polar's at the winds it meets.
SailedTwa DescribeSailedTwa(const RouteSolution& route, const Polar& polar,
                            const RequestAngles& angles) {
  SailedTwa out;
  bool any = false;
  auto twa = [&](double t) {
    if (!std::isfinite(t)) return;
    const double a = std::fabs(t);
    out.min_deg = any ? std::min(out.min_deg, a) : a;
    out.max_deg = any ? std::max(out.max_deg, a) : a;
    any = true;
  };
  bool any_tws = false;
  for (const Waypoint& w : route.waypoints) {
    if (!std::isfinite(w.twa_deg)) continue;  // the finish: no leg after it
    twa(w.twa_deg);
    if (std::isfinite(w.share1) && w.share1 < 1) twa(w.twa2_deg);
    if (!std::isfinite(w.tws_kn)) continue;
    out.tws_min_kn = any_tws ? std::min(out.tws_min_kn, w.tws_kn) : w.tws_kn;
    out.tws_max_kn = any_tws ? std::max(out.tws_max_kn, w.tws_kn) : w.tws_kn;
    any_tws = true;
    const Polar::TwaRange r = polar.SailableRangeAt(w.tws_kn);
    if (r.from_deg < 0) continue;
    out.polar_from_deg =
        out.polar_from_deg < 0 ? r.from_deg : std::min(out.polar_from_deg, r.from_deg);
    out.polar_to_deg = std::max(out.polar_to_deg, r.to_deg);
  }
  auto span = [](const std::vector<double>& v) {
    const auto [lo, hi] = std::minmax_element(v.begin(), v.end());
    return *lo == *hi ? absl::StrFormat("%g", *lo) : absl::StrFormat("%g-%g", *lo, *hi);
  };
  if (angles.any()) {
    out.angles_source = "request";
    std::vector<std::string> parts;
    if (angles.beat_deg != 0) parts.push_back(absl::StrFormat("beat %g deg", angles.beat_deg));
    if (angles.run_deg != 0) parts.push_back(absl::StrFormat("run %g deg", angles.run_deg));
    out.angles_note = absl::StrCat(absl::StrJoin(parts, " and "),
                                   " from the request, at every TWS, in place of the polar's");
    // The other angle, when the request leaves it to the polar and the polar states it.
    if (angles.beat_deg == 0 && polar.has_beat()) {
      absl::StrAppend(&out.angles_note, "; beat ", span(polar.angles().beat_deg),
                      " deg as the polar states it");
    }
    if (angles.run_deg == 0 && !polar.angles().run_deg.empty()) {
      absl::StrAppend(&out.angles_note, "; run ", span(polar.angles().run_deg),
                      " deg as the polar states it");
    }
  } else if (polar.has_beat() || !polar.angles().run_deg.empty()) {
    out.angles_source = "polar";
    std::vector<std::string> parts;
    if (polar.has_beat()) parts.push_back("beat " + span(polar.angles().beat_deg) + " deg");
    if (!polar.angles().run_deg.empty()) {
      parts.push_back("run " + span(polar.angles().run_deg) + " deg");
    }
    out.angles_note = absl::StrCat(absl::StrJoin(parts, " and "), " as the polar states them");
  } else {
    out.angles_note = "neither the polar nor the request states beat or run angles";
  }
  return out;
}

GridSpec SpecFor(const RouteRequest& r, const LatLon& a, const LatLon& b, double dn_nm) {
  GridSpec s;
  s.start = a;
  s.finish = b;
  s.dn_nm = dn_nm;
  s.half_width_nm = r.half_width_nm;
  s.max_arcs = r.max_arcs;
  s.lattice = r.lattice;
  return s;
}

GridSpec SpecFor(const RouteRequest& r, double dn_nm) {
  return SpecFor(r, r.start, r.finish, dn_nm);
}

// The points a route sails through: the start, the via points, the finish.
std::vector<LatLon> ChainPoints(const RouteRequest& r) {
  std::vector<LatLon> points = {r.start};
  points.insert(points.end(), r.via.begin(), r.via.end());
  points.push_back(r.finish);
  return points;
}

// The via points: at most kMaxVia, each a valid position at least 0.1 nm from the point before
// it, and the finish at least 0.1 nm from the last.
Status ValidateVia(const RouteRequest& r) {
  if (r.via.empty()) return absl::OkStatus();
  if (r.via.size() > kMaxVia) {
    return InvalidArgument("%d via points given; at most %d are allowed", r.via.size(), kMaxVia);
  }
  if (Status s = ValidatePosition(r.start, "start"); !s.ok()) return s;
  if (Status s = ValidatePosition(r.finish, "finish"); !s.ok()) return s;
  constexpr double kMinApartNm = 0.1;
  for (size_t i = 0; i < r.via.size(); ++i) {
    const std::string what = absl::StrFormat("via[%d]", i);
    if (Status s = ValidatePosition(r.via[i], what.c_str()); !s.ok()) return s;
    const LatLon& before = i == 0 ? r.start : r.via[i - 1];
    if (HaversineNm(before, r.via[i]) < kMinApartNm) {
      return InvalidArgument(
          "via[%d] (%g, %g) is within %g nm of %s; each via point must be at least %g nm from "
          "the point before it",
          i, r.via[i].lat_deg, r.via[i].lon_deg, kMinApartNm,
          i == 0 ? std::string("the start") : absl::StrFormat("via[%d]", i - 1), kMinApartNm);
    }
  }
  if (HaversineNm(r.via.back(), r.finish) < kMinApartNm) {
    return InvalidArgument(
        "the finish is within %g nm of the last via point via[%d]; leave it out or move it",
        kMinApartNm, r.via.size() - 1);
  }
  return absl::OkStatus();
}

BoundingBox Union(const BoundingBox& a, const BoundingBox& b) {
  return {std::min(a.lat_min_deg, b.lat_min_deg), std::max(a.lat_max_deg, b.lat_max_deg),
          std::min(a.lon_min_deg, b.lon_min_deg), std::max(a.lon_max_deg, b.lon_max_deg)};
}

// Moves the ends that are on land or in enclosed water to the nearest water connected to the
// open sea or to the other end (LandMask::SnapToConnectedSea), and records where from, where to,
// how far and why in the report (unset for an end that stays).
// `snap` is LandMask::SnapToConnectedSea at the request's limit (Router::SnapToSea, cached).
Status SnapEnds(const LandMask& mask,
                absl::FunctionRef<StatusOr<SeaSnap>(const LatLon&, int32_t)> snap_to_sea,
                RouteRequest* request, LandReport* report) {
  // The other end's component (-1 when it is in open sea for certain: open water is allowed
  // anyway, and the water graph's coast cells need not be built).
  auto component = [&](const LatLon& p) {
    if (mask.InOpenSeaCell(p) || mask.IsLand(p)) return int32_t{-1};
    return mask.WaterComponent(p);
  };
  auto snap = [&](LatLon* p, int32_t other, const char* what,
                  std::optional<MovedPoint>* moved) -> Status {
    auto s = snap_to_sea(*p, other);
    if (!s.ok()) {
      return absl::Status(s.status().code(),
                          absl::StrCat("the ", what, ": ", s.status().message()));
    }
    if (s->reason != SnapReason::kNone) {
      *moved = MovedPoint{s->from, s->to, s->distance_nm, s->reason};
      *p = s->to;
    }
    return absl::OkStatus();
  };
  if (Status s = snap(&request->start, component(request->finish), "start", &report->start_moved);
      !s.ok()) {
    return s;
  }
  return snap(&request->finish, component(request->start), "finish", &report->finish_moved);
}

bool IsLandCause(NoRouteCause cause) {
  return cause == NoRouteCause::kLandAtStart || cause == NoRouteCause::kLandAtFinish ||
         cause == NoRouteCause::kLandCorridor;
}

std::string Pos(const LatLon& p) {
  return absl::StrFormat("(%.4f, %.4f)", p.lat_deg, NormalizeLonDeg(p.lon_deg));
}

// The last rank (0-based) with a node reached in the labels `earliest`; -1 when none is.
int LastReachedRank(const std::vector<double>& earliest, int n, int m) {
  for (int k = n - 1; k >= 0; --k) {
    for (int j = 0; j < m; ++j) {
      if (earliest[size_t(k) * m + j] < std::numeric_limits<double>::infinity()) return k;
    }
  }
  return -1;
}

// One onward arc: where it ends and its geometry in the source's frame.
struct Onward {
  LatLon to;
  double distance_nm, bearing_deg, bearing_sin, bearing_cos;
};

Onward RowArc(const RouteGrid::ArcRow& row, const LatLon& to, int a) {
  return Onward{to, row.distance_nm[a], row.frame_bearing_deg[a], row.frame_bearing_sin[a],
                row.frame_bearing_cos[a]};
}

// Sorts the arcs onward from the nodes a solve reached last into land, no weather and no speed
// (NoRoute's onward counts), and counts those without weather because the data had ended.
class OnwardCounter {
 public:
  OnwardCounter(const Polar& polar, const WeatherSource& weather, const RouteRequest& request,
                NoRoute* out)
      : polar_(polar),
        weather_(weather),
        request_(request),
        coverage_(weather.wind_time_coverage()),
        fields_{request.solve.use_waves, request.solve.use_currents},
        out_(out) {}

  // The arcs out of one source at time t (north offset `offset`): a destination's land flag in
  // `is_land(a)`, its geometry in `arc_of(a)`.
  template <typename IsLand, typename ArcOf>
  void Count(const LatLon& at, double offset, double t, int arcs, IsLand&& is_land,
             ArcOf&& arc_of) {
    WeatherSample sample;
    const bool data = weather_.Sample(at.lat_deg, NormalizeLonDeg(at.lon_deg), t,
                                      request_.solve.time_interpolation, fields_, &sample);
    NodeCost node;
    const bool both_ends = data && request_.solve.arc_weather == ArcWeather::kTrapezoid;
    if (both_ends) {
      MakeNodeCost(ConditionsFromSample(sample), polar_, request_.solve.performance_scale, offset,
                   request_.solve.arc_model, &node);
    }
    for (int a = 0; a < arcs; ++a) {
      bool ended = t >= coverage_.end_hours;
      if (is_land(a)) {
        ++out_->onward_land;
      } else if (!data || (both_ends && NoWeatherAtEnd(node, t, arc_of(a), &ended))) {
        ++out_->onward_no_data;
        weather_ended_ += ended;
      } else {
        ++out_->onward_no_speed;
      }
    }
  }

  int64_t weather_ended() const { return weather_ended_; }

 private:
  // With the weather at both ends of an arc (ArcWeather::kTrapezoid) an arc also needs weather
  // where it ends, when the boat gets there: an arc with weather at its start can still end
  // after the data do. True when the arc from a source with weather `node` has none at its end.
  bool NoWeatherAtEnd(const NodeCost& node, double t, const Onward& arc, bool* ended) const {
    const ArcSailing sail =
        SailArc(node, arc.distance_nm, arc.bearing_deg, arc.bearing_sin, arc.bearing_cos);
    if (!sail.feasible) return false;
    const double arrival = t + sail.hours;
    WeatherSample at_end;
    if (weather_.Sample(arc.to.lat_deg, NormalizeLonDeg(arc.to.lon_deg), arrival,
                        request_.solve.time_interpolation, fields_, &at_end)) {
      return false;
    }
    *ended = arrival >= coverage_.end_hours;
    return true;
  }

  const Polar& polar_;
  const WeatherSource& weather_;
  const RouteRequest& request_;
  const TimeCoverage coverage_;
  const FieldSelection fields_;
  NoRoute* out_;
  int64_t weather_ended_ = 0;
};

// Counts the arcs onward from the start (last < 0) or from every node reached at rank `last`,
// and sets out->position and time_hours to the earliest of those nodes.
void CountOnward(const RouteGrid& grid, const GridLand* land, const std::vector<double>& earliest,
                 int last, double departure_hours, OnwardCounter* counter, NoRoute* out) {
  const int n = grid.ranks(), m = grid.nodes_per_rank();
  if (last < 0) {
    const uint8_t* row = land ? land->BlockedFromStart() : nullptr;
    const RouteGrid::ArcRow start = grid.start_row();
    counter->Count(
        grid.start(), grid.start_north_offset_deg(), departure_hours, m,
        [&](int j) { return land && (land->NodeOnLand(0, j) || (row && row[j])); },
        [&](int j) { return RowArc(start, grid.node(0, j), j); });
    return;
  }
  double best = std::numeric_limits<double>::infinity();
  for (int i = 0; i < m; ++i) {
    const double t = earliest[size_t(last) * m + i];
    if (!(t < std::numeric_limits<double>::infinity())) continue;
    if (t < best) {
      best = t;
      out->position = grid.node(last, i);
      out->time_hours = t;
    }
    const double offset = grid.north_offset_deg(last, i);
    if (last == n - 1) {
      const RouteGrid::Arc f = grid.finish_arc(i);
      counter->Count(
          grid.node(last, i), offset, t, 1, [&](int) { return land && land->BlockedToFinish(i); },
          [&](int) {
            return Onward{grid.finish(), f.distance_nm, f.frame_bearing_deg, f.frame_bearing_sin,
                          f.frame_bearing_cos};
          });
    } else {
      const uint8_t* row = land ? land->BlockedArcs(last, i) : nullptr;
      const RouteGrid::ArcRow arcs = grid.row(i);
      counter->Count(
          grid.node(last, i), offset, t, arcs.len,
          [&](int a) {
            return land && (land->NodeOnLand(last + 1, arcs.lo + a) || (row && row[a]));
          },
          [&](int a) { return RowArc(arcs, grid.node(last + 1, arcs.lo + a), a); });
    }
  }
}

// The cause and message when every arc onward crosses land: at the start, into the finish or
// in the corridor between.
void ExplainLandNoRoute(const RouteGrid& grid, int last, const std::string& where,
                        const std::string& counts, NoRoute* out) {
  const int n = grid.ranks(), m = grid.nodes_per_rank();
  if (last < 0) {
    out->cause = NoRouteCause::kLandAtStart;
    out->message = absl::StrFormat(
        "no route: land lies between the start %s and the open sea: every arc from it to the "
        "first rank (%.3g nm on) crosses land or ends on it (%s). Give a start nearer open "
        "water, or a finer grid (a smaller d_n) so that the first arcs fit between the "
        "land",
        Pos(grid.start()), grid.rank_spacing_nm(), counts);
  } else if (last == n - 1) {
    out->cause = NoRouteCause::kLandAtFinish;
    out->message = absl::StrFormat(
        "no route: land lies between the open sea and the finish %s: every arc into it from "
        "the last rank (reached %s) crosses land (%s). Give a finish nearer open water, or a "
        "finer grid (a smaller d_n)",
        Pos(grid.finish()), where, counts);
  } else {
    out->cause = NoRouteCause::kLandCorridor;
    out->message = absl::StrFormat(
        "no route: the corridor is closed by land %s: every arc onward crosses land or ends "
        "on it (%s). The lattice follows the great circle within %.4g nm of it; a wider "
        "corridor (half width) or a finer grid may find a way round",
        where, counts, grid.spec().half_width_nm.value_or((m - 1) * 0.5 * grid.node_spacing_nm()));
  }
}

// The cause and message from the onward counts (out's) and the arcs that met the data's end.
void ExplainNoRoute(const RouteGrid& grid, int last, int64_t weather_ended,
                    const RouteSolution& solution, NoRoute* out) {
  const int n = grid.ranks();
  const int64_t onward = out->onward_land + out->onward_no_data + out->onward_no_speed;
  const std::string where =
      last < 0 ? absl::StrFormat("at the start %s", Pos(grid.start()))
               : absl::StrFormat("at rank %d of %d, %s at %s", last + 1, n, Pos(out->position),
                                 FormatUtcHours(out->time_hours));
  const std::string counts = absl::StrFormat(
      "%d of the %d arcs onward from there cross land, %d have no weather, %d no boat speed; "
      "on the whole %.4g nm grid %d arcs were refused for land, %d for weather, %d for speed",
      out->onward_land, onward, out->onward_no_data, out->onward_no_speed, grid.dn_nm(),
      solution.stats.infeasible.land, solution.stats.infeasible.no_data,
      solution.stats.infeasible.no_speed);
  if (onward > 0 && out->onward_land == onward) {
    ExplainLandNoRoute(grid, last, where, counts, out);
  } else if (out->onward_no_data > 0 && weather_ended > 0) {
    out->cause = NoRouteCause::kWeatherEnds;
    out->message = absl::StrFormat(
        "no route: the weather data end at %s, and the route had got only %s (%s). Choose an "
        "earlier departure, weather that lasts longer, or a faster boat (performance scale)",
        FormatUtcHours(out->weather_end_hours),
        last < 0 ? "as far as the start"
                 : absl::StrFormat("to rank %d of %d, %s, by %s", last + 1, n, Pos(out->position),
                                   FormatUtcHours(out->time_hours)),
        counts);
  } else if (out->onward_no_data > 0) {
    out->cause = NoRouteCause::kNoWeather;
    out->message = absl::StrFormat(
        "no route: there is no weather %s (outside the dataset's area or a masked value) "
        "(%s). Choose weather that covers the whole route",
        where, counts);
  } else {
    out->cause = NoRouteCause::kNoSpeed;
    out->message = absl::StrFormat(
        "no route: the boat has no speed over ground %s: the polar gives no speed towards "
        "the next rank in the wind (and current) there (%s). Choose another departure time, "
        "another polar, or check the polar's light-wind and upwind rows",
        where, counts);
  }
}

// Reads why the fine grid found no route from its labels (scratch.earliest after the solve).
NoRoute DiagnoseNoRoute(const RouteGrid& grid, const GridLand* land,
                        const std::vector<double>& earliest, const Polar& polar,
                        const WeatherSource& weather, const RouteRequest& request,
                        const RouteSolution& solution) {
  NoRoute out;
  out.ranks = grid.ranks();
  out.weather_end_hours = weather.wind_time_coverage().end_hours;
  const int last = LastReachedRank(earliest, grid.ranks(), grid.nodes_per_rank());
  out.last_rank = last + 1;
  out.position = grid.start();
  out.time_hours = request.departure_hours;
  OnwardCounter counter(polar, weather, request, &out);
  CountOnward(grid, land, earliest, last, request.departure_hours, &counter, &out);
  ExplainNoRoute(grid, last, counter.weather_ended(), solution, &out);
  return out;
}

// Runs fn(i) for i in 0..count-1 on up to `threads` threads (the caller's among them), each
// task on one thread; returns the first failure in task order (so the error does not depend on
// the threads). Used for the geometry of a request: every task builds a value of its own with
// the same code as the serial path, so the values do not depend on the threads either.
template <typename Fn>
Status ParallelFor(int threads, int count, Fn&& fn) {
  std::vector<Status> status(size_t(std::max(0, count)));
  std::atomic<int> next{0};
  auto work = [&] {
    for (int i = next.fetch_add(1); i < count; i = next.fetch_add(1)) status[i] = fn(i);
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < std::min(threads, count); ++t) {
    try {
      pool.emplace_back(work);
    } catch (const std::system_error&) {
      break;  // no more threads to be had: the ones running (and this one) do the rest
    }
  }
  work();
  for (std::thread& t : pool) t.join();
  for (Status& s : status) {
    if (!s.ok()) return s;
  }
  return absl::OkStatus();
}

}  // namespace

std::string_view NoRouteCauseName(NoRouteCause cause) {
  switch (cause) {
    case NoRouteCause::kLandAtStart:
      return "land_at_start";
    case NoRouteCause::kLandAtFinish:
      return "land_at_finish";
    case NoRouteCause::kLandCorridor:
      return "land_corridor";
    case NoRouteCause::kWeatherEnds:
      return "weather_ends";
    case NoRouteCause::kNoWeather:
      return "no_weather";
    case NoRouteCause::kNoSpeed:
      return "no_speed";
  }
  return "no_speed";
}

template <typename T>
std::shared_ptr<const T> Router::Cache<T>::Get(const std::string& key) {
  auto it = index_.find(key);
  if (it == index_.end()) return nullptr;
  lru_.splice(lru_.begin(), lru_, it->second);
  return it->second->second;
}

template <typename T>
void Router::Cache<T>::Put(const std::string& key, std::shared_ptr<const T> value) {
  if (index_.count(key)) return;
  lru_.emplace_front(key, std::move(value));
  index_[key] = lru_.begin();
  while (lru_.size() > capacity_) {
    index_.erase(lru_.back().first);
    lru_.pop_back();
  }
}

Router::Router(size_t grid_cache_capacity)
    : grids_(std::max<size_t>(1, grid_cache_capacity)),
      masks_(8),
      grid_lands_(std::max<size_t>(1, grid_cache_capacity)),
      boxes_(std::max<size_t>(1, grid_cache_capacity)),
      water_paths_(16 * std::max<size_t>(1, grid_cache_capacity)),
      snaps_(kSnapCacheCapacity),
      polars_(16) {}

size_t Router::cached_grids() const {
  std::lock_guard lock(mu_);
  return grids_.size();
}

StatusOr<std::shared_ptr<const RouteGrid>> Router::Grid(const GridSpec& spec) {
  const std::string key = GridKey(spec);
  {
    std::lock_guard lock(mu_);
    if (auto g = grids_.Get(key)) return g;
  }
  // Built outside the lock; two threads may build the same grid once each, which is harmless.
  auto grid = RouteGrid::Build(spec);
  if (!grid.ok()) return grid.status();
  std::lock_guard lock(mu_);
  grids_.Put(key, *grid);
  return *grid;
}

StatusOr<BoundingBox> Router::GridBox(const GridSpec& spec) {
  const std::string key = GridKey(spec);
  {
    std::lock_guard lock(mu_);
    if (auto g = grids_.Get(key)) return g->bounding_box();
    if (auto b = boxes_.Get(key)) return *b;
  }
  // The box alone (RouteGrid::BoundingBoxFor) costs a few per cent of building the grid: a
  // start or finish on land is moved before the grids are built, and these grids are never
  // needed then.
  auto box = RouteGrid::BoundingBoxFor(spec);
  if (!box.ok()) return box.status();
  std::lock_guard lock(mu_);
  boxes_.Put(key, std::make_shared<const BoundingBox>(*box));
  return *box;
}

StatusOr<std::shared_ptr<const LandMask>> Router::Mask(CoastResolution resolution,
                                                       const BoundingBox& region, double* build_ms,
                                                       const LandMaskOptions& options) {
  const std::string key = absl::StrFormat(
      "%s,%.6f,%.6f,%.6f,%.6f", CoastResolutionLetter(resolution), region.lat_min_deg,
      region.lat_max_deg, region.lon_min_deg, region.lon_max_deg);
  {
    std::lock_guard lock(mu_);
    if (auto m = masks_.Get(key)) return m;
  }
  const auto t0 = Clock::now();
  auto mask = LandMask::Build(resolution, region, options);
  if (!mask.ok()) return mask.status();
  *build_ms = MsSince(t0);
  std::lock_guard lock(mu_);
  masks_.Put(key, *mask);
  return *mask;
}

StatusOr<std::shared_ptr<const GridLand>> Router::LandFor(const std::string& grid_key,
                                                          const RouteGrid& grid,
                                                          const LandMask& mask, double* build_ms) {
  const std::string key = absl::StrFormat("%s|%p", grid_key, static_cast<const void*>(&mask));
  {
    std::lock_guard lock(mu_);
    if (auto l = grid_lands_.Get(key)) return l;
  }
  const auto t0 = Clock::now();
  auto land = GridLand::Build(grid, mask);
  if (!land.ok()) return land.status();
  *build_ms += MsSince(t0);
  std::lock_guard lock(mu_);
  grid_lands_.Put(key, *land);
  return *land;
}

namespace {
// Grids one request may solve on (a study's ladder has at most 10; adaptive refinement adds
// one at a time).
constexpr size_t kMaxGrids = 16;
// The coarsest grid of a ladder at most this many times the finest (beyond it the coarse grid
// says nothing about the fine one's error).
constexpr double kMaxLadderRatio = 10;
}  // namespace

StatusOr<Lattice> ParseLattice(std::string_view name) {
  if (name == "converging") return Lattice::kConverging;
  if (name == "paper") return Lattice::kPaper;
  return InvalidArgument(
      "lattice '%s' is not known; use converging (the default, docs/lattice.md) or paper (the "
      "paper's lattice and method)",
      name);
}

std::string_view ErrorEstimatorName(ErrorEstimator estimator) {
  return estimator == ErrorEstimator::kCelikGci ? "gci3" : "least_squares";
}

StatusOr<ErrorEstimator> ParseErrorEstimator(std::string_view name) {
  if (name == "least_squares" || name == "lsq") return ErrorEstimator::kLeastSquares;
  if (name == "gci3" || name == "gci") return ErrorEstimator::kCelikGci;
  return InvalidArgument(
      "error estimator '%s' is not known; use least_squares (Eca & Hoekstra over 4 or more "
      "grids, the default) or gci3 (Celik's three-grid GCI, the paper's)",
      name);
}

std::vector<double> DefaultLadderRatios(ErrorEstimator estimator) {
  if (estimator == ErrorEstimator::kCelikGci) return {1.5, 2.0};
  return {1.25, 1.5, 1.75, 2.0};
}

StatusOr<ErrorBar> EstimateErrorBar(const std::vector<GridRun>& runs, ErrorEstimator estimator) {
  if (runs.size() < 3) {
    return InvalidArgument("an error bar needs at least 3 grids, got %d", runs.size());
  }
  ErrorBar bar;
  bar.grids = runs;
  auto gci = AnalyzeGci({runs[0].dn_nm, runs[1].dn_nm, runs[2].dn_nm},
                        {runs[0].voyage_hours, runs[1].voyage_hours, runs[2].voyage_hours});
  if (!gci.ok()) return gci.status();
  bar.gci = *gci;
  const bool least_squares = estimator == ErrorEstimator::kLeastSquares && runs.size() >= 4;
  if (!least_squares) {
    bar.estimator = ErrorEstimator::kCelikGci;
    bar.half_width_hours = gci->HalfWidth();
    bar.extrapolated_hours = gci->extrapolated;
    bar.verdict = absl::StrFormat(
        "Celik's three-grid GCI%s: %s, %s",
        estimator == ErrorEstimator::kLeastSquares ? " (only 3 grids: the least squares need 4)"
                                                   : "",
        ConvergenceCaseName(gci->convergence), ConvergenceCaseDescription(gci->convergence));
    return bar;
  }
  std::vector<double> h, v;
  for (const GridRun& r : runs) {
    h.push_back(r.dn_nm);
    v.push_back(r.reachable ? r.voyage_hours : std::numeric_limits<double>::infinity());
  }
  auto lsq = EstimateLeastSquaresUncertainty(h, v, "h");
  if (!lsq.ok()) return lsq.status();
  bar.estimator = ErrorEstimator::kLeastSquares;
  bar.half_width_hours =
      lsq->bound_available ? lsq->uncertainty : std::numeric_limits<double>::quiet_NaN();
  bar.extrapolated_hours =
      lsq->bound_available ? lsq->phi0 : std::numeric_limits<double>::quiet_NaN();
  bar.verdict =
      absl::StrCat("least squares over ", runs.size(), " grids (Eca & Hoekstra): ",
                   lsq->bound_available ? lsq->verdict : absl::StrCat("no bound: ", lsq->reason),
                   lsq->warning.empty() ? "" : absl::StrCat("; ", lsq->warning));
  bar.least_squares = std::move(*lsq);
  return bar;
}

StatusOr<std::vector<double>> Router::LadderFor(const RouteRequest& request) {
  if (!request.grids_nm.empty()) {
    const auto& g = request.grids_nm;
    if (g.size() > kMaxGrids) {
      return InvalidArgument("%d grid spacings given; at most %d are allowed", g.size(), kMaxGrids);
    }
    if (request.error_bars && g.size() < 3) {
      return InvalidArgument("error bars need at least 3 grid spacings, got %d", g.size());
    }
    for (size_t i = 0; i < g.size(); ++i) {
      if (!std::isfinite(g[i]) || g[i] <= 0) {
        return InvalidArgument("grid spacing %g nm is not allowed; it must be a number > 0 nm",
                               g[i]);
      }
      if (i > 0 && g[i] <= g[i - 1] * 1.0001) {
        return InvalidArgument(
            "grid spacings must be strictly increasing, finest first; %g nm follows %g nm", g[i],
            g[i - 1]);
      }
    }
    return g;
  }
  if (!std::isfinite(request.dn_nm) || request.dn_nm <= 0) {
    return InvalidArgument("grid spacing d_n = %g nm is not allowed; it must be a number > 0 nm",
                           request.dn_nm);
  }
  std::vector<double> ladder = {request.dn_nm};
  if (!request.error_bars) return ladder;
  const std::vector<double> ratios = request.ladder_ratios.empty()
                                         ? DefaultLadderRatios(request.estimator)
                                         : request.ladder_ratios;
  if (request.estimator == ErrorEstimator::kCelikGci && ratios.size() != 2) {
    return InvalidArgument(
        "the GCI's ladder needs exactly 2 coarser grids (ratios such as 1.5,2), got %d",
        ratios.size());
  }
  if (request.estimator == ErrorEstimator::kLeastSquares &&
      (ratios.size() < 3 || ratios.size() + 1 > kMaxGrids)) {
    return InvalidArgument(
        "the least-squares ladder needs 3 to %d coarser grids (ratios such as 1.25,1.5,1.75,2), "
        "got %d",
        kMaxGrids - 1, ratios.size());
  }
  double previous = 1.0;
  for (double r : ratios) {
    if (!std::isfinite(r) || r <= previous * 1.0001 || r > kMaxLadderRatio) {
      return InvalidArgument(
          "ladder ratio %g is not allowed; the ratios must be strictly "
          "increasing numbers above 1 and at most %g (default 1.5, 2)",
          r, kMaxLadderRatio);
    }
    previous = r;
    ladder.push_back(request.dn_nm * r);
  }
  return ladder;
}

StatusOr<BoundingBox> Router::Region(const RouteRequest& request) {
  if (Status s = ValidateVia(request); !s.ok()) return s;
  auto ladder = LadderFor(request);
  if (!ladder.ok()) return ladder.status();
  const std::vector<LatLon> points = ChainPoints(request);
  BoundingBox box;
  bool first = true;
  for (double dn : *ladder) {
    for (size_t i = 0; i + 1 < points.size(); ++i) {
      auto b_or = GridBox(SpecFor(request, points[i], points[i + 1], dn));
      if (!b_or.ok()) return b_or.status();
      box = first ? *b_or : Union(box, *b_or);
      first = false;
    }
  }
  return box;
}

namespace {
// A chain segment's lattice at a ladder grid's d_n.
struct SegmentLattice {
  double dn_nm = 0;
  double scale = 1;  // dn_nm over the grid's d_n
  GridPlan plan;
};

// The lattice of a chain segment a -> b on the ladder grid of spacing dn_nm: when the ladder's
// coarsest grid (coarsest_nm) would have fewer than kMinSegmentRanks ranks on the segment, every
// grid's d_n is multiplied by one factor, the same for the whole ladder (so the ladder's ratios
// stay and the grids stay distinct), that gives the coarsest grid kMinSegmentRanks ranks (a
// spacing of at least kMinScaledCoarsestNm: fewer ranks on a segment under 4 nm). A scaled
// lattice over the arc budget is not taken (the d_n as given is). A route with no chain (one
// segment) is never scaled.
StatusOr<SegmentLattice> PlanSegment(const RouteRequest& request, const LatLon& a, const LatLon& b,
                                     double dn_nm, double coarsest_nm, bool chain) {
  SegmentLattice out;
  out.dn_nm = dn_nm;
  auto plan = RouteGrid::Plan(SpecFor(request, a, b, dn_nm));
  if (!plan.ok()) return plan.status();
  out.plan = *plan;
  if (!chain || !(coarsest_nm >= dn_nm)) return out;
  const GridDimensions coarsest =
      RouteGrid::Dimensions(plan->route_nm, coarsest_nm, request.half_width_nm, request.lattice);
  if (coarsest.ranks >= kMinSegmentRanks) return out;
  const double scale =
      std::max(plan->route_nm / kMinSegmentRanks, kMinScaledCoarsestNm) / coarsest_nm;
  if (!(scale < 1)) return out;
  auto scaled = RouteGrid::Plan(SpecFor(request, a, b, dn_nm * scale));
  if (!scaled.ok()) return out;
  out.dn_nm = dn_nm * scale;
  out.scale = scale;
  out.plan = *scaled;
  return out;
}
}  // namespace

StatusOr<RoutePlan> Router::Plan(const RouteRequest& request) {
  if (request.solve.performance_scale > 10) {
    return InvalidArgument(
        "performance scale P = %g is not allowed; use a number above 0 and at most 10 (1.0 "
        "sails the polar as published)",
        request.solve.performance_scale);
  }
  if (Status s = ValidateSolveOptions(request.solve); !s.ok()) return s;
  if (!std::isfinite(request.departure_hours)) {
    return InvalidArgument("departure time is not a finite time");
  }
  if (!std::isfinite(request.isochrone_every_hours) || request.isochrone_every_hours < 0 ||
      request.isochrone_every_hours > 1000) {
    return InvalidArgument(
        "isochrone interval %g h is not allowed; use a number of hours above 0 and at most 1000 "
        "(or 0 for none)",
        request.isochrone_every_hours);
  }
  if (request.land && (!std::isfinite(request.max_snap_nm) || request.max_snap_nm < 0 ||
                       request.max_snap_nm > 50)) {
    return InvalidArgument("max snap distance %g nm is not allowed; use 0 to 50 nm",
                           request.max_snap_nm);
  }
  if (Status s = ValidateVia(request); !s.ok()) return s;
  if (Status s = ValidateAngles(request.angles); !s.ok()) return s;
  auto ladder = LadderFor(request);
  if (!ladder.ok()) return ladder.status();
  RoutePlan plan;
  plan.grids_nm = *ladder;
  const std::vector<LatLon> points = ChainPoints(request);
  auto add = [](int64_t a, int64_t b) {
    return b > std::numeric_limits<int64_t>::max() - a ? std::numeric_limits<int64_t>::max()
                                                       : a + b;
  };
  for (double dn : *ladder) {
    // One grid per segment; a ladder grid is the chain of them, its budget counts them all.
    GridPlan chain;
    for (size_t i = 0; i + 1 < points.size(); ++i) {
      auto segment =
          PlanSegment(request, points[i], points[i + 1], dn, ladder->back(), points.size() > 2);
      auto grid = segment.ok() ? StatusOr<GridPlan>(segment->plan) : segment.status();
      if (!grid.ok()) {
        if (points.size() == 2) return grid.status();
        return absl::Status(grid.status().code(),
                            absl::StrFormat("segment %d of %d: %s", i + 1, points.size() - 1,
                                            grid.status().message()));
      }
      if (i == 0) {
        chain = *grid;
        continue;
      }
      chain.route_nm += grid->route_nm;
      chain.ranks += grid->ranks;
      chain.nodes_per_rank = std::max(chain.nodes_per_rank, grid->nodes_per_rank);
      chain.arcs = add(chain.arcs, grid->arcs);
      chain.table_entries = std::max(chain.table_entries, grid->table_entries);
    }
    if (points.size() > 2 && chain.arcs > request.max_arcs) {
      return absl::ResourceExhaustedError(absl::StrFormat(
          "the %d segments through the via points at d_n = %g nm have %d arcs together, over "
          "the budget of %d arcs per grid; choose a larger d_n or fewer via points",
          points.size() - 1, dn, chain.arcs, request.max_arcs));
    }
    plan.grids.push_back(chain);
    plan.total_arcs = add(plan.total_arcs, chain.arcs);
  }
  return plan;
}

// A request solved as a chain of segments through its via points (and the spine's), each
// segment its own lattice at the ladder grid's d_n, departing at the previous one's arrival; a
// segment end whose lattice finds no route for land gets a departure or arrival leg
// (docs/land.md).
struct Router::Chain {
  const RouteRequest& request;  // the ends and via points as moved off the land
  const Polar& polar;
  const WeatherSource& weather;
  const CancelToken* cancel;
  std::shared_ptr<const LandMask> mask;  // widened when a leg's lattice leaves it
  BoundingBox region;
  std::vector<LatLon> points;  // start, via and spine points, finish
  SolveOptions options;
  double leg_search_nm = 0;  // how far the water searches for legs reach
  double grid_land_ms = 0;
  double coarsest_nm = 0;  // the ladder's coarsest grid (PlanSegment scales short segments)
};

struct Router::ChainRun {
  RouteSolution route;
  std::optional<NoRoute> no_route;
  int failed_segment = -1;    // the segment that found no route (-1: routed)
  bool land_blocked = false;  // and land refused some of its arcs
  std::optional<Leg> departure_leg, arrival_leg;
  int64_t land_nodes = 0, blocked_arcs = 0;  // of the segments' lattices as sailed
  std::vector<ScaledSegment> scaled;         // segments solved at a scaled spacing
};

namespace {
// The legs tried, as multiples of the segment's rank spacing: the clearance from land a leg
// sails out to before the lattice takes over (0: the lattice alone).
constexpr double kLegLevels[] = {0, 0.5, 1, 2};
// Water searches reach at most this far (nm).
constexpr double kMaxLegSearchNm = 250;
}  // namespace

namespace {
// Each segment's lattice at the ladder grid's d_n (short segments of a chain scaled,
// PlanSegment), and the grid's arc budget over all of them, before anything is solved.
StatusOr<std::vector<SegmentLattice>> PlanChainLattices(const RouteRequest& request,
                                                        const std::vector<LatLon>& points,
                                                        double dn_nm, double coarsest_nm) {
  const size_t segments = points.size() - 1;
  std::vector<SegmentLattice> lattices;
  int64_t arcs = 0;
  for (size_t s = 0; s < segments; ++s) {
    auto lattice = PlanSegment(request, points[s], points[s + 1], dn_nm,
                               std::max(coarsest_nm, dn_nm), segments > 1);
    if (!lattice.ok()) return lattice.status();
    arcs = lattice->plan.arcs > std::numeric_limits<int64_t>::max() - arcs
               ? std::numeric_limits<int64_t>::max()
               : arcs + lattice->plan.arcs;
    lattices.push_back(*lattice);
  }
  if (segments > 1 && arcs > request.max_arcs) {
    return absl::ResourceExhaustedError(absl::StrFormat(
        "the %d segments of the route (through its via points and the via points added round "
        "land) at d_n = %g nm have %d arcs together, over the budget of %d arcs per grid; "
        "choose a larger d_n or fewer via points",
        segments, dn_nm, arcs, request.max_arcs));
  }
  return lattices;
}

// A later segment departing from `from` at t, after the weather ends.
NoRoute WeatherEndsBefore(const TimeCoverage& coverage, const LatLon& from, double t) {
  NoRoute no;
  no.cause = NoRouteCause::kWeatherEnds;
  no.position = from;
  no.time_hours = t;
  no.weather_end_hours = coverage.end_hours;
  no.message = absl::StrFormat(
      "no route: the weather data end at %s, before the route gets away from %s at %s",
      FormatUtcHours(coverage.end_hours), Pos(from), FormatUtcHours(t));
  return no;
}

// A segment's arc counts and solve time added to the chain's.
void AddSolveCounts(const SolveStats& s, SolveStats* total) {
  total->arcs_evaluated += s.arcs_evaluated;
  total->infeasible.land += s.infeasible.land;
  total->infeasible.no_data += s.infeasible.no_data;
  total->infeasible.no_speed += s.infeasible.no_speed;
  total->solve_ms += s.solve_ms;
}
}  // namespace

// One segment of a chain (SolveChain): the plain lattice, then departure and arrival legs out
// to each of kLegLevels from land, until one routes it.
struct Router::SegmentSolve {
  SegmentSolve(Router& router_in, Chain& chain_in, ChainRun& run_in,
               std::vector<Waypoint>& waypoints_in, double& t_in, size_t s_in, size_t segments_in,
               const SegmentLattice& lattice_in, bool skip_plain_in)
      : router(router_in),
        chain(chain_in),
        run(run_in),
        waypoints(waypoints_in),
        t(t_in),
        s(s_in),
        segments(segments_in),
        lattice(lattice_in),
        skip_plain(skip_plain_in) {}

  Router& router;
  Chain& chain;
  ChainRun& run;
  std::vector<Waypoint>& waypoints;
  double& t;  // the departure, moved to the arrival when routed
  size_t s;   // the segment: chain.points[s] -> chain.points[s + 1]
  size_t segments;
  const SegmentLattice& lattice;
  bool skip_plain;  // the caller saw the plain lattice fail for land
  std::optional<NoRoute> failure;
  bool land_blocked = false;

  // The segment's ends with legs; false when this level gives no lattice to solve (no path, no
  // leg needed, or the legs meet).
  bool LegEnds(double r, double rank_spacing, LatLon* a2, LatLon* b2, std::vector<LatLon>* dep,
               std::vector<LatLon>* arr) {
    // The water path out of point i to clearance r, towards `toward` (nullopt: none).
    auto path_out = [&](size_t i, const LatLon& toward) -> std::optional<std::vector<LatLon>> {
      return router
          .LegPath(*chain.mask, chain.points[i], r, toward,
                   std::min(chain.leg_search_nm, 3 * r + 30))
          ->points;
    };
    if (chain.mask->ClearanceNm(chain.points[s]) < r) {
      auto path = path_out(s, chain.points[s + 1]);
      if (!path || path->size() < 2) return false;
      *dep = std::move(*path);
      *a2 = dep->back();
    }
    if (chain.mask->ClearanceNm(chain.points[s + 1]) < r) {
      auto path = path_out(s + 1, *a2);
      if (!path || path->size() < 2) return false;
      arr->assign(path->rbegin(), path->rend());
      *b2 = arr->front();
    }
    if (dep->empty() && arr->empty()) return false;
    return !(HaversineNm(*a2, *b2) < 2 * rank_spacing);  // the legs meet: no lattice
  }

  // The segment's grid and its land flags (the chain's raster widened when the grid leaves it).
  Status GridAndLand(const GridSpec& spec, std::shared_ptr<const RouteGrid>* grid,
                     std::shared_ptr<const GridLand>* land) {
    auto g = router.Grid(spec);
    if (!g.ok()) return g.status();
    *grid = *g;
    if (!chain.mask) return absl::OkStatus();
    if (!chain.mask->ContainsBox((*grid)->bounding_box())) {
      chain.region = Union(chain.region, (*grid)->bounding_box());
      double ms = 0;
      auto wider = router.Mask(*chain.request.land, chain.region, &ms);
      if (!wider.ok()) return wider.status();
      chain.mask = *wider;
    }
    auto l = router.LandFor(GridKey(spec), **grid, *chain.mask, &chain.grid_land_ms);
    if (!l.ok()) return l.status();
    *land = *l;
    return absl::OkStatus();
  }

  // The routed segment's legs and lattice route added to the chain's.
  void Append(const SailedLeg& dep, const RouteSolution& solution, const SailedLeg& arr,
              const GridLand* land, double t2, const std::vector<LatLon>& dep_points,
              const std::vector<LatLon>& arr_points) {
    RouteSolution& total = run.route;
    waypoints.insert(waypoints.end(), dep.waypoints.begin(), dep.waypoints.end());
    waypoints.insert(waypoints.end(), solution.waypoints.begin(), solution.waypoints.end() - 1);
    waypoints.insert(waypoints.end(), arr.waypoints.begin(), arr.waypoints.end());
    total.distance_nm += dep.distance_nm + solution.distance_nm + arr.distance_nm;
    total.stats.ranks += solution.stats.ranks;
    total.stats.nodes_per_rank =
        std::max(total.stats.nodes_per_rank, solution.stats.nodes_per_rank);
    total.stats.arcs_in_grid += solution.stats.arcs_in_grid;
    if (land) {
      run.land_nodes += land->land_node_count();
      run.blocked_arcs += land->blocked_arc_count();
    }
    t = t2 + arr.hours;
    if (s == 0 && !dep_points.empty()) {
      run.departure_leg = Leg{dep_points, dep.distance_nm, dep.hours};
    }
    if (s + 1 == segments && !arr_points.empty()) {
      run.arrival_leg = Leg{arr_points, arr.distance_nm, arr.hours};
    }
    if (s + 1 == segments) {
      waypoints.push_back(
          FinishWaypoint(chain.points[s + 1], t, chain.weather, chain.options,
                         arr_points.empty() ? PathPart::kLattice : PathPart::kArrivalLeg));
    }
  }

  // True when routed; false with `failure` and `land_blocked` set when no level routes it.
  StatusOr<bool> Solve() {
    const RouteRequest& request = chain.request;
    const LatLon a = chain.points[s], b = chain.points[s + 1];
    const GridPlan* plan = &lattice.plan;
    const double seg_dn = lattice.dn_nm;
    const double rank_spacing = plan->route_nm / (plan->ranks + 1);
    land_blocked = skip_plain && segments == 1;
    for (double level : kLegLevels) {
      if (level == 0 && skip_plain && segments == 1) continue;
      if (level > 0 && (!chain.mask || !request.passages)) break;
      LatLon a2 = a, b2 = b;
      std::vector<LatLon> dep_points, arr_points;
      if (level > 0 &&
          !LegEnds(level * rank_spacing, rank_spacing, &a2, &b2, &dep_points, &arr_points)) {
        continue;
      }
      const double piece_nm = 0.5 * std::min(seg_dn, rank_spacing);
      SailedLeg dep, arr;
      double t1 = t;
      if (!dep_points.empty()) {
        dep = SailPolyline(dep_points, t, piece_nm, chain.polar, chain.weather, chain.options,
                           PathPart::kDepartureLeg);
        if (!dep.feasible) continue;
        t1 += dep.hours;
      }
      const GridSpec spec = SpecFor(request, a2, b2, seg_dn);
      std::shared_ptr<const RouteGrid> grid;
      std::shared_ptr<const GridLand> land;
      if (Status st = GridAndLand(spec, &grid, &land); !st.ok()) return st;
      const TimeCoverage coverage = chain.weather.wind_time_coverage();
      if (!coverage.Contains(t1)) {
        failure = WeatherEndsBefore(coverage, a2, t1);
        land_blocked = false;
        return false;
      }
      SolverScratch scratch;
      auto solution = SolveOnGrid(*grid, chain.polar, chain.weather, t1, chain.options,
                                  chain.cancel, &scratch, land.get());
      if (!solution.ok()) return solution.status();
      AddSolveCounts(solution->stats, &run.route.stats);
      if (!solution->reachable) {
        RouteRequest at = request;
        at.start = a2;
        at.finish = b2;
        at.departure_hours = t1;
        failure = DiagnoseNoRoute(*grid, land.get(), scratch.earliest, chain.polar, chain.weather,
                                  at, *solution);
        land_blocked = IsLandCause(failure->cause);
        if (!land_blocked) return false;  // no leg can help
        continue;
      }
      const double t2 = t1 + solution->voyage_hours;
      if (!arr_points.empty()) {
        arr = SailPolyline(arr_points, t2, piece_nm, chain.polar, chain.weather, chain.options,
                           PathPart::kArrivalLeg);
        if (!arr.feasible) continue;
      }
      Append(dep, *solution, arr, land.get(), t2, dep_points, arr_points);
      return true;
    }
    return false;
  }
};

StatusOr<Router::ChainRun> Router::SolveChain(Chain& chain, double dn_nm, bool skip_plain_first) {
  const RouteRequest& request = chain.request;
  ChainRun run;
  RouteSolution& total = run.route;
  total.dn_nm = dn_nm;
  total.departure_hours = request.departure_hours;
  total.arc_model = chain.options.arc_model;
  total.arc_weather = chain.options.arc_weather;
  total.voyage_hours = std::numeric_limits<double>::infinity();
  const size_t segments = chain.points.size() - 1;
  auto lattices = PlanChainLattices(request, chain.points, dn_nm, chain.coarsest_nm);
  if (!lattices.ok()) return lattices.status();
  double t = request.departure_hours;
  std::vector<Waypoint> waypoints;
  for (size_t s = 0; s < segments; ++s) {
    const SegmentLattice& lattice = (*lattices)[s];
    const LatLon a = chain.points[s], b = chain.points[s + 1];
    if (lattice.scale < 1) {
      run.scaled.push_back({static_cast<int>(s), a, b, lattice.plan.route_nm, lattice.scale,
                            lattice.dn_nm, lattice.plan.ranks});
    }
    SegmentSolve segment(*this, chain, run, waypoints, t, s, segments, lattice, skip_plain_first);
    auto routed = segment.Solve();
    if (!routed.ok()) return routed.status();
    if (!*routed) {
      run.failed_segment = static_cast<int>(s);
      run.land_blocked = segment.land_blocked;
      if (segment.failure && segments > 1) {
        segment.failure->message =
            absl::StrFormat("segment %d of %d, %s to %s: %s", s + 1, segments, Pos(a), Pos(b),
                            segment.failure->message);
      }
      run.no_route = segment.failure;
      return run;
    }
  }
  total.reachable = true;
  total.voyage_hours = t - request.departure_hours;
  total.waypoints = std::move(waypoints);
  return run;
}

namespace {
// The cache key of a land raster: its resolution, cell and extent (a raster is a function of
// them), then the numbers that follow.
std::string WaterPathKey(const char* what, const LandMask& mask, std::initializer_list<double> v) {
  std::string key =
      absl::StrFormat("%s|%s,%.17g,%.17g,%.17g,%.17g,%.17g", what,
                      CoastResolutionLetter(mask.coastline().resolution()), mask.cell_nm(),
                      mask.extent().lat_min_deg, mask.extent().lat_max_deg,
                      mask.extent().lon_min_deg, mask.extent().lon_max_deg);
  for (double x : v) absl::StrAppendFormat(&key, ",%.17g", x);
  return key;
}

// The water path out of `from` to clearance r towards `toward` on a lattice of `step` (nullopt:
// none within the radius).
std::optional<std::vector<LatLon>> SearchOut(const LandMask& mask, const LatLon& from, double r,
                                             const LatLon& toward, double radius, double step,
                                             double origin_reach_nm = 0) {
  WaterSearchOptions options;
  options.stop_clearance_nm = r;
  options.origin_reach_nm = origin_reach_nm;
  auto search = WaterSearch::Run(mask, from, radius, step, options);
  if (!search.ok()) return std::nullopt;
  return search->PathOut(r, toward);
}
}  // namespace

std::shared_ptr<const Router::WaterPath> Router::LegPath(const LandMask& mask, const LatLon& from,
                                                         double r, const LatLon& toward,
                                                         double radius_nm) {
  const std::string key = WaterPathKey(
      "leg", mask, {from.lat_deg, from.lon_deg, r, toward.lat_deg, toward.lon_deg, radius_nm});
  {
    std::lock_guard lock(mu_);
    if (auto cached = water_paths_.Get(key)) return cached;
  }
  auto out = std::make_shared<WaterPath>();
  const double step = std::max(mask.cell_nm() / 4, radius_nm / 400);
  out->points = SearchOut(mask, from, r, toward, radius_nm, step);
  if (!out->points) {
    // A harbour point in a creek or a gap narrower than the lattice's step (the snapping's
    // water graph joins sub-cells by any clear line, the lattice only along its 8 directions):
    // a search at a fifth of the step, its origin joined to every node within 20 of those
    // steps by a land-free arc, first finds the way out to water two steps clear of land, and
    // the leg goes on from there (docs/land.md).
    const double fine = std::max(0.05, step / 5);
    const double clear = std::min(r, 2 * step);
    auto exit =
        SearchOut(mask, from, clear, toward, std::min(radius_nm, 400 * fine), fine, 20 * fine);
    if (exit && exit->size() >= 2) {
      auto rest = SearchOut(mask, exit->back(), r, toward, radius_nm, step);
      if (rest) {
        exit->insert(exit->end(), rest->begin() + 1, rest->end());
        out->points = SmoothByLineOfSight(mask, *exit);
      }
    }
  }
  std::lock_guard lock(mu_);
  water_paths_.Put(key, out);
  return out;
}

StatusOr<SeaSnap> Router::SnapToSea(const LandMask& mask, const LatLon& p, double max_nm,
                                    int32_t also_connected) {
  // The point's exact bits (%.17g round-trips a double), the limit and the other end's
  // component, on this raster.
  const std::string key = WaterPathKey(
      "snap", mask, {p.lat_deg, p.lon_deg, max_nm, static_cast<double>(also_connected)});
  {
    std::lock_guard lock(mu_);
    if (auto cached = snaps_.Get(key)) return *cached;
  }
  auto snap = mask.SnapToConnectedSea(p, max_nm, also_connected);
  if (!snap.ok()) return snap.status();  // errors are not cached (bad input is rare and cheap)
  std::lock_guard lock(mu_);
  snaps_.Put(key, std::make_shared<const SeaSnap>(*snap));
  return *snap;
}

// A shortest water path from a to b on a coarse lattice kept `margin` off the coast, smoothed
// to a few turning points: the spine's via points between them (empty when a straight arc is
// clear; none when there is no water path within reach).
std::shared_ptr<const Router::WaterPath> Router::Spine(const LandMask& mask, const LatLon& a,
                                                       const LatLon& b) {
  const std::string key = WaterPathKey("spine", mask, {a.lat_deg, a.lon_deg, b.lat_deg, b.lon_deg});
  {
    std::lock_guard lock(mu_);
    if (auto cached = water_paths_.Get(key)) return cached;
  }
  auto out = std::make_shared<WaterPath>();
  const double d = HaversineNm(a, b);
  const double radius = std::min(900.0, 1.6 * d + 40);
  const double step = std::max(mask.cell_nm(), radius / 300);
  const double margin = std::max(2.0, 1.5 * step);
  // Kept off the coast, then not; then with the ends joined to every node within 4 steps that a
  // land-free arc reaches (an end in a creek narrower than the step, as LegPath).
  for (const auto& [keep_off, reach] : {std::pair{margin, 0.0}, {0.0, 0.0}, {0.0, 4 * step}}) {
    WaterSearchOptions options;
    options.min_clearance_nm = keep_off;
    options.free_radius_nm = 2 * keep_off + 2 * step;
    options.target = b;
    options.origin_reach_nm = reach;
    auto search = WaterSearch::Run(mask, a, radius, step, options);
    if (!search.ok()) break;
    if (auto path = search->PathTo(b)) {
      out->points = std::vector<LatLon>(path->begin() + 1, path->end() - 1);
      break;
    }
  }
  std::lock_guard lock(mu_);
  water_paths_.Put(key, out);
  return out;
}

void AddChainVerdict(const Passage& passage, const std::vector<GridRun>& runs, ErrorBar* bar) {
  std::string note;
  if (!passage.spine.empty()) {
    absl::StrAppendFormat(
        &note,
        "; the route goes round land through %d turning points the router fixed (the spine): "
        "this bar is the numerical uncertainty of the route through them on every grid, not of "
        "the optimum route, which may pass elsewhere and be faster or slower",
        passage.spine.size());
  }
  if (!passage.scaled_segments.empty()) {
    absl::StrAppendFormat(
        &note,
        "; %d short segment%s solved at a spacing scaled to the segment (every grid's d_n times "
        "one factor, so that the coarsest grid has %d ranks on it, or fewer on a segment under "
        "%g nm), the fine grid's:",
        passage.scaled_segments.size(), passage.scaled_segments.size() == 1 ? "" : "s",
        kMinSegmentRanks, kMinSegmentRanks * kMinScaledCoarsestNm);
    for (const ScaledSegment& seg : passage.scaled_segments) {
      absl::StrAppendFormat(&note, " segment %d (%.1f nm) at d_n x %.3g = %.3g nm, %d ranks,",
                            seg.segment + 1, seg.length_nm, seg.scale, seg.dn_nm, seg.ranks);
    }
    note.pop_back();
  }
  const bool chain = !passage.spine.empty() || !passage.via.empty();
  bool lattices_differ = false, agree = true;
  for (const GridRun& r : runs) {
    lattices_differ |= r.stats.ranks != runs[0].stats.ranks;
    agree &= r.reachable && r.voyage_hours == runs[0].voyage_hours;
  }
  if (chain && agree && lattices_differ) {
    absl::StrAppend(
        &note,
        "; every grid gives the same time to the last digit although their lattices differ: "
        "U = 0 says only that the ladder saw no change, not that the answer is certain (the "
        "points the chain passes through are not refined by the ladder)");
  }
  bar->verdict += note;
}

// The phases of Solve on one request's ladder, with the state they share: the polar with the
// request's angles, the land raster and the ends moved off it, every grid built, flagged and
// solved, the passages (a chain through via points, legs and spines round land), the result.
struct Router::LadderSolve {
  LadderSolve(Router& router_in, RouteRequest& request_in, const WeatherSource& weather_in,
              const CancelToken* cancel_in, const std::vector<double>& ladder_in,
              RouteResult& result_in)
      : router(router_in),
        request(request_in),
        weather(weather_in),
        cancel(cancel_in),
        ladder(ladder_in),
        result(result_in) {}

  Router& router;
  RouteRequest& request;  // its ends and via points as moved off the land
  const WeatherSource& weather;
  const CancelToken* cancel;
  const std::vector<double>& ladder;  // the grids' d_n, finest first
  RouteResult& result;

  std::shared_ptr<const Polar> angled;  // the polar with the request's angles, when it has any
  const Polar* polar = nullptr;         // the polar solved with
  Clock::time_point phase;              // the start of the phase being timed
  std::shared_ptr<const LandMask> mask;

  int n_grids = 0, threads = 1, plain_grids = 0;
  bool chained = false;   // via points: solved as a chain of segments, not from S to F
  bool by_grid = false;   // one thread per grid
  bool pipeline = false;  // each grid built, flagged and solved in one go
  std::vector<std::shared_ptr<const RouteGrid>> grids;
  std::vector<std::shared_ptr<const GridLand>> lands;
  std::vector<double> land_ms, grid_ms, solve_ms;
  std::atomic<bool> built{false}, failed{false};
  SolveOptions options;
  std::vector<SolverScratch> scratch;
  std::vector<std::optional<RouteSolution>> solutions;
  // Grids that found no route for land (a land cause of DiagnoseNoRoute).
  std::vector<uint8_t> land_failed;
  double pipeline_solve_ms = 0;  // the solves' share of the pipeline's wall time

  // The request's beat and run angles: the polar rebuilt with them, cached with its hull.
  Status UsePolar(const Polar& given) {
    polar = &given;
    if (!request.angles.any()) return absl::OkStatus();
    const std::string key = PolarKey(given, request.angles);
    {
      std::lock_guard lock(router.mu_);
      angled = router.polars_.Get(key);
    }
    if (!angled) {
      auto p = WithRequestAngles(given, request.angles);
      if (!p.ok()) return p.status();
      angled = std::make_shared<const Polar>(std::move(*p));
      std::lock_guard lock(router.mu_);
      router.polars_.Put(key, angled);
    }
    polar = angled.get();
    return absl::OkStatus();
  }

  // The polar's hull (built once per polar): with a second thread and land on, on the land
  // raster's helper thread while this one loads the coastline (LandMaskOptions::alongside);
  // else first. Then the land.
  Status HullAndLand() {
    const bool hull = request.solve.arc_model == ArcModel::kHull;
    const bool hull_alongside = hull && request.land && request.solve.threads > 1;
    phase = Clock::now();
    if (hull && !hull_alongside) {
      polar->hull();
      result.timings.hull_ms = MsSince(phase);
    }
    if (request.land) {
      if (Status s = Land(hull_alongside); !s.ok()) return s;
    }
    if (hull_alongside) {
      // Built on the raster's helper, unless the raster came from the cache.
      phase = Clock::now();
      polar->hull();
      result.timings.hull_ms = MsSince(phase);
    }
    return absl::OkStatus();
  }

  // Land: one raster over the region of every grid (with a margin that also covers grids whose
  // ends moved off the land), then the start and finish moved to the sea if they are on land.
  Status Land(bool hull_alongside) {
    phase = Clock::now();
    auto region = router.Region(request);
    if (!region.ok()) return region.status();
    result.timings.region_ms = MsSince(phase);
    phase = Clock::now();
    LandReport report;
    report.resolution = *request.land;
    LandMaskOptions mask_options;
    if (request.solve.threads > 1) {
      // Two threads: the raster's memory first touched and its distance field computed on a
      // helper, the hull there too, the water graph here (docs/lattice.md, "The first request").
      mask_options.threads = 2;
      mask_options.water_points = ChainPoints(request);
      if (hull_alongside) mask_options.alongside = [p = polar] { p->hull(); };
    }
    auto m = router.Mask(*request.land, *region, &report.mask_ms, mask_options);
    if (!m.ok()) return m.status();
    mask = *m;
    const double water_before = mask->water_build_ms();
    if (Status s = SnapToWater(&report); !s.ok()) return s;
    report.water_ms = mask->water_build_ms() - water_before;
    result.land = report;
    result.timings.land_mask_ms = report.mask_ms > 0 ? MsSince(phase) : 0;
    return absl::OkStatus();
  }

  // The ends, then the via points on land or in enclosed water moved like the ends (to water
  // connected to the open sea or to the start's).
  Status SnapToWater(LandReport* report) {
    auto snap_to_sea = [&](const LatLon& p, int32_t other) {
      return router.SnapToSea(*mask, p, request.max_snap_nm, other);
    };
    if (Status s = SnapEnds(*mask, snap_to_sea, &request, report); !s.ok()) return s;
    const int32_t start_component =
        mask->InOpenSeaCell(request.start) || mask->IsLand(request.start)
            ? -1
            : mask->WaterComponent(request.start);
    for (size_t i = 0; i < request.via.size(); ++i) {
      auto v = snap_to_sea(request.via[i], start_component);
      if (!v.ok()) {
        return absl::Status(v.status().code(),
                            absl::StrFormat("via[%d]: %s", i, v.status().message()));
      }
      request.via[i] = v->to;
    }
    return absl::OkStatus();
  }

  Status BuildGrid(int g) {
    const auto t0 = Clock::now();
    const GridSpec spec = SpecFor(request, ladder[g]);
    {
      std::lock_guard lock(router.mu_);
      if (auto cached = router.grids_.Get(GridKey(spec))) {
        grids[g] = cached;
        return absl::OkStatus();
      }
    }
    auto grid = router.Grid(spec);
    if (!grid.ok()) return grid.status();
    grids[g] = *grid;
    built = true;
    grid_ms[g] = MsSince(t0);
    return absl::OkStatus();
  }

  Status BuildLand(int g) {
    auto land = router.LandFor(GridKey(SpecFor(request, ladder[g])), *grids[g], *mask, &land_ms[g]);
    if (!land.ok()) return land.status();
    lands[g] = *land;
    return absl::OkStatus();
  }

  void ReportLand() {
    for (double ms : land_ms) result.land->grid_land_ms += ms;
    result.land->land_nodes = lands[0]->land_node_count();
    result.land->blocked_arcs = lands[0]->blocked_arc_count();
  }

  // Every grid built (or fetched) first so that a budget error comes before any solving; then
  // their land flags. Each grid and each set of flags is built by one thread, several at a time
  // when the request has threads to spare.
  Status BuildGeometry() {
    Status status = ParallelFor(threads, plain_grids, [this](int g) { return BuildGrid(g); });
    if (!status.ok()) return status;
    if (built) result.timings.grids_ms = MsSince(phase);
    if (mask && !chained) {
      phase = Clock::now();
      status = ParallelFor(threads, plain_grids, [this](int g) { return BuildLand(g); });
      if (!status.ok()) return status;
      ReportLand();
      if (result.land->grid_land_ms > 0) result.timings.grid_land_ms = MsSince(phase);
    }
    phase = Clock::now();
    return absl::OkStatus();
  }

  // Reads the fine grid's labels before another grid reuses the scratch: why it found no
  // route, its isochrones.
  void ReadFineLabels(const SolverScratch& buf, const RouteSolution& solution) {
    if (!solution.reachable) {
      // Diagnosed on the weather the solve saw (held beyond its end when asked).
      std::optional<HeldWeather> held;
      if (request.solve.hold_weather) held.emplace(weather);
      result.no_route = DiagnoseNoRoute(*grids[0], lands[0].get(), buf.earliest, *polar,
                                        held ? static_cast<const WeatherSource&>(*held) : weather,
                                        request, solution);
      land_failed[0] = IsLandCause(result.no_route->cause);
    }
    if (request.isochrone_every_hours > 0) {
      result.isochrones = TraceIsochrones(*grids[0], buf.earliest, request.departure_hours,
                                          request.isochrone_every_hours);
    }
  }

  Status SolveGrid(int g) {
    if (failed) return absl::OkStatus();  // an earlier grid's error is the answer
    const auto t0 = Clock::now();
    SolverScratch& buf = scratch[by_grid ? size_t(g) : 0];
    // The coarser grids give the error bar their voyage times only: their routes are not
    // described.
    auto solution = SolveOnGrid(*grids[g], *polar, weather, request.departure_hours, options,
                                cancel, &buf, lands[g].get(), /*describe=*/g == 0);
    if (!solution.ok()) {
      failed = true;
      return solution.status();
    }
    if (g == 0) ReadFineLabels(buf, *solution);
    if (g > 0 && !solution->reachable && mask && request.passages &&
        solution->stats.infeasible.land > 0) {
      land_failed[g] = IsLandCause(DiagnoseNoRoute(*grids[g], lands[g].get(), buf.earliest, *polar,
                                                   weather, request, *solution)
                                       .cause);
    }
    solutions[g] = std::move(*solution);
    solve_ms[g] = MsSince(t0);
    return absl::OkStatus();
  }

  // Each grid built, flagged and solved by one thread; a grid's build or land error is the
  // answer, in the ladder's order, before any solve's.
  Status Pipeline() {
    std::vector<Status> geometry(n_grids);
    Status status = ParallelFor(threads, plain_grids, [&](int g) -> Status {
      if (failed) return absl::OkStatus();
      Status s = BuildGrid(g);
      if (s.ok() && mask) s = BuildLand(g);
      if (!s.ok()) {
        failed = true;
        geometry[g] = s;
        return s;
      }
      return SolveGrid(g);
    });
    for (const Status& s : geometry) {
      if (!s.ok()) return s;
    }
    if (!status.ok()) return status;
    if (mask) ReportLand();
    // The pipeline's wall time, shared out by the parts' sums over the grids.
    const double wall = MsSince(phase);
    double sums[3] = {0, 0, 0};
    for (int g = 0; g < n_grids; ++g) {
      sums[0] += grid_ms[g];
      sums[1] += land_ms[g];
      sums[2] += solve_ms[g];
    }
    const double total = sums[0] + sums[1] + sums[2];
    if (total > 0) {
      result.timings.grids_ms = wall * sums[0] / total;
      result.timings.grid_land_ms = wall * sums[1] / total;
    }
    pipeline_solve_ms = total > 0 ? wall * sums[2] / total : 0;
    phase = Clock::now();
    return absl::OkStatus();
  }

  // With threads to spare the ladder's grids are built, flagged and solved side by side, one
  // thread each (the fine grid first, the others taken in turn), as one pipeline per grid:
  // each grid's answer is the one its serial solve gives, bit for bit, and this costs no
  // barrier per rank nor between the phases. A single grid uses the threads within it.
  Status SolveGrids() {
    n_grids = static_cast<int>(ladder.size());
    threads = request.solve.threads;
    chained = !request.via.empty();
    plain_grids = chained ? 0 : n_grids;
    grids.resize(n_grids);
    lands.resize(n_grids);
    land_ms.assign(n_grids, 0.0);
    by_grid = threads > 1 && n_grids > 1;
    pipeline = by_grid && !chained;
    grid_ms.assign(n_grids, 0.0);
    solve_ms.assign(n_grids, 0.0);
    phase = Clock::now();
    if (!pipeline) {
      if (Status s = BuildGeometry(); !s.ok()) return s;
    }
    options = request.solve;
    if (by_grid) options.threads = 1;
    scratch.resize(by_grid ? size_t(n_grids) : 1);
    solutions.resize(n_grids);
    land_failed.assign(n_grids, 0);
    Status status = pipeline ? Pipeline()
                             : ParallelFor(by_grid ? threads : 1, plain_grids,
                                           [this](int g) { return SolveGrid(g); });
    if (!status.ok()) return status;
    result.passage.via = request.via;
    return absl::OkStatus();
  }

  // Passages: a request with via points is solved as a chain of segments on every grid; with
  // land on, a grid that found no route for land is solved again with departure and arrival
  // legs, and if that fails too, through a spine of via points around the land on every grid
  // (docs/land.md). A route the lattice alone solves is not touched.
  Status Passages() {
    bool any_land_failure = false;
    for (int g = 0; g < n_grids; ++g) any_land_failure |= land_failed[g] != 0;
    const bool passages = mask && request.passages;
    if (!(chained || (passages && any_land_failure))) return absl::OkStatus();
    Chain chain{request,
                *polar,
                weather,
                cancel,
                mask,
                mask ? mask->extent() : BoundingBox{},
                ChainPoints(request),
                request.solve,
                0,
                0};
    // Legs reach out to twice the coarsest grid's rank spacing (about its d_n) from land.
    chain.leg_search_nm = std::min(kMaxLegSearchNm, 4 * ladder.back() + 30);
    chain.coarsest_nm = ladder.back();
    std::vector<bool> is_spine(chain.points.size(), false);
    std::vector<std::optional<ChainRun>> chain_runs(n_grids);
    if (Status s = SolveChains(chain, !chained, &chain_runs); !s.ok()) return s;
    if (passages) {
      if (Status s = AddSpines(chain, &is_spine, &chain_runs); !s.ok()) return s;
    }
    for (size_t i = 0; i < chain.points.size(); ++i) {
      if (is_spine[i]) result.passage.spine.push_back(chain.points[i]);
    }
    TakeChainRuns(&chain_runs);
    if (result.land) result.land->grid_land_ms += chain.grid_land_ms;
    return absl::OkStatus();
  }

  // Every grid solved as the chain (only those that failed for land when the plain lattice
  // has been solved).
  Status SolveChains(Chain& chain, bool plain_done, std::vector<std::optional<ChainRun>>* runs) {
    for (int g = 0; g < n_grids; ++g) {
      if (plain_done && !land_failed[g]) continue;
      auto run = router.SolveChain(chain, ladder[g], plain_done);
      if (!run.ok()) return run.status();
      (*runs)[g] = std::move(*run);
    }
    return absl::OkStatus();
  }

  // A spine around the land where a segment stays blocked on some grid (a few rounds: each
  // adds the spine of one segment, and every grid is solved again through it).
  Status AddSpines(Chain& chain, std::vector<bool>* is_spine,
                   std::vector<std::optional<ChainRun>>* runs) {
    for (int round = 0; round < 3; ++round) {
      int segment = -1;
      for (int g = 0; g < n_grids && segment < 0; ++g) {
        if ((*runs)[g] && (*runs)[g]->land_blocked) segment = (*runs)[g]->failed_segment;
      }
      if (segment < 0) break;
      const auto found =
          router.Spine(*chain.mask, chain.points[segment], chain.points[segment + 1]);
      const auto& spine = found->points;
      if (!spine || spine->empty()) break;
      chain.points.insert(chain.points.begin() + segment + 1, spine->begin(), spine->end());
      is_spine->insert(is_spine->begin() + segment + 1, spine->size(), true);
      if (Status s = SolveChains(chain, false, runs); !s.ok()) return s;
    }
    return absl::OkStatus();
  }

  // The chain's routes in place of the grids' own.
  void TakeChainRuns(std::vector<std::optional<ChainRun>>* runs) {
    for (int g = 0; g < n_grids; ++g) {
      if (!(*runs)[g]) continue;
      ChainRun& run = *(*runs)[g];
      // A grid the lattice alone solved keeps its route unless the chain (via points) is the
      // request itself.
      if (!run.route.reachable && !chained && solutions[g]->reachable) continue;
      if (g == 0) {
        result.isochrones.clear();  // traced on the plain lattice only
        if (run.no_route || run.route.reachable) result.no_route = run.no_route;
        result.passage.departure_leg = run.departure_leg;
        result.passage.arrival_leg = run.arrival_leg;
        result.passage.scaled_segments = run.scaled;
        if (result.land) {
          result.land->land_nodes = run.land_nodes;
          result.land->blocked_arcs = run.blocked_arcs;
        }
      }
      solutions[g] = std::move(run.route);
    }
  }

  // The fine grid's route, its TWA, and the error bar over the grids.
  Status Assemble() {
    std::vector<GridRun> runs;
    for (int g = 0; g < n_grids; ++g) {
      const RouteSolution& solution = *solutions[g];
      runs.push_back({ladder[g], solution.reachable, solution.voyage_hours, solution.stats});
    }
    result.route = std::move(*solutions[0]);
    if (result.route.reachable) {
      result.sailed_twa = DescribeSailedTwa(result.route, *polar, request.angles);
    }
    if (request.error_bars) {
      auto bar = EstimateErrorBar(runs, request.estimator);
      if (!bar.ok()) return bar.status();
      result.error_bar = std::move(*bar);
      if (result.route.reachable) AddChainVerdict(result.passage, runs, &*result.error_bar);
    }
    return absl::OkStatus();
  }
};

StatusOr<RouteResult> Router::Solve(const RouteRequest& original, const Polar& given_polar,
                                    const WeatherSource& weather, const CancelToken* cancel) {
  const auto started = Clock::now();
  RouteRequest request = original;
  RouteResult result;
  auto plan = Plan(request);
  if (!plan.ok()) return plan.status();
  LadderSolve solve(*this, request, weather, cancel, plan->grids_nm, result);
  if (Status s = solve.UsePolar(given_polar); !s.ok()) return s;
  if (Status s = solve.HullAndLand(); !s.ok()) return s;
  if (Status s = solve.SolveGrids(); !s.ok()) return s;
  if (Status s = solve.Passages(); !s.ok()) return s;
  if (Status s = solve.Assemble(); !s.ok()) return s;
  result.timings.solve_ms = MsSince(solve.phase) + solve.pipeline_solve_ms;
  result.total_ms = MsSince(started);
  return result;
}

}  // namespace wxroute
