#include "core/router/router.h"

#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <system_error>
#include <thread>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/common/time_utc.h"
#include "core/cost/arc_cost.h"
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

GridSpec SpecFor(const RouteRequest& r, double dn_nm) {
  GridSpec s;
  s.start = r.start;
  s.finish = r.finish;
  s.dn_nm = dn_nm;
  s.half_width_nm = r.half_width_nm;
  s.max_arcs = r.max_arcs;
  s.lattice = r.lattice;
  return s;
}

// Moves the ends that are on land or in enclosed water to the nearest water connected to the
// open sea or to the other end (LandMask::SnapToConnectedSea), and records where from, where to,
// how far and why in the report (unset for an end that stays).
Status SnapEnds(const LandMask& mask, double max_nm, RouteRequest* request, LandReport* report) {
  // The other end's component (-1 when it is in open sea for certain: open water is allowed
  // anyway, and the water graph's coast cells need not be built).
  auto component = [&](const LatLon& p) {
    if (mask.InOpenSeaCell(p) || mask.IsLand(p)) return int32_t{-1};
    return mask.WaterComponent(p);
  };
  auto snap = [&](LatLon* p, int32_t other, const char* what,
                  std::optional<MovedPoint>* moved) -> Status {
    auto s = mask.SnapToConnectedSea(*p, max_nm, other);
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

std::string Pos(const LatLon& p) {
  return absl::StrFormat("(%.4f, %.4f)", p.lat_deg, NormalizeLonDeg(p.lon_deg));
}

// Reads why the fine grid found no route from its labels (scratch.earliest after the solve).
NoRoute DiagnoseNoRoute(const RouteGrid& grid, const GridLand* land,
                        const std::vector<double>& earliest, const Polar& polar,
                        const WeatherSource& weather, const RouteRequest& request,
                        const RouteSolution& solution) {
  const int n = grid.ranks(), m = grid.nodes_per_rank();
  NoRoute out;
  out.ranks = n;
  const TimeCoverage coverage = weather.wind_time_coverage();
  out.weather_end_hours = coverage.end_hours;
  int last = -1;  // 0-based rank
  for (int k = n - 1; k >= 0 && last < 0; --k) {
    for (int j = 0; j < m; ++j) {
      if (earliest[size_t(k) * m + j] < std::numeric_limits<double>::infinity()) {
        last = k;
        break;
      }
    }
  }
  out.last_rank = last + 1;
  out.position = grid.start();
  out.time_hours = request.departure_hours;
  const FieldSelection fields{request.solve.use_waves, request.solve.use_currents};
  int64_t weather_ended = 0;
  // One onward arc: where it ends and its geometry in the source's frame.
  struct Onward {
    LatLon to;
    double distance_nm, bearing_deg, bearing_sin, bearing_cos;
  };
  auto row_arc = [](const RouteGrid::ArcRow& row, const LatLon& to, int a) {
    return Onward{to, row.distance_nm[a], row.frame_bearing_deg[a], row.frame_bearing_sin[a],
                  row.frame_bearing_cos[a]};
  };
  // With the weather at both ends of an arc (ArcWeather::kTrapezoid) an arc also needs weather
  // where it ends, when the boat gets there: an arc with weather at its start can still end
  // after the data do. True when the arc from a source with weather `node` has none at its end.
  auto no_weather_at_end = [&](const NodeCost& node, double t, const Onward& arc, bool* ended) {
    const ArcSailing sail =
        SailArc(node, arc.distance_nm, arc.bearing_deg, arc.bearing_sin, arc.bearing_cos);
    if (!sail.feasible) return false;
    const double arrival = t + sail.hours;
    WeatherSample at_end;
    if (weather.Sample(arc.to.lat_deg, NormalizeLonDeg(arc.to.lon_deg), arrival,
                       request.solve.time_interpolation, fields, &at_end)) {
      return false;
    }
    *ended = arrival >= coverage.end_hours;
    return true;
  };
  // The arcs out of one source at time t (north offset `offset`): a destination's land flag in
  // `is_land(a)`, its geometry in `arc_of(a)`.
  auto count = [&](const LatLon& at, double offset, double t, int arcs, auto&& is_land,
                   auto&& arc_of) {
    WeatherSample sample;
    const bool data = weather.Sample(at.lat_deg, NormalizeLonDeg(at.lon_deg), t,
                                     request.solve.time_interpolation, fields, &sample);
    NodeCost node;
    const bool both_ends = data && request.solve.arc_weather == ArcWeather::kTrapezoid;
    if (both_ends) {
      MakeNodeCost(ConditionsFromSample(sample), polar, request.solve.performance_scale, offset,
                   request.solve.arc_model, &node);
    }
    for (int a = 0; a < arcs; ++a) {
      bool ended = t >= coverage.end_hours;
      if (is_land(a)) {
        ++out.onward_land;
      } else if (!data || (both_ends && no_weather_at_end(node, t, arc_of(a), &ended))) {
        ++out.onward_no_data;
        weather_ended += ended;
      } else {
        ++out.onward_no_speed;
      }
    }
  };
  if (last < 0) {
    const uint8_t* row = land ? land->BlockedFromStart() : nullptr;
    const RouteGrid::ArcRow start = grid.start_row();
    count(
        grid.start(), grid.start_north_offset_deg(), request.departure_hours, m,
        [&](int j) { return land && (land->NodeOnLand(0, j) || (row && row[j])); },
        [&](int j) { return row_arc(start, grid.node(0, j), j); });
  } else {
    double best = std::numeric_limits<double>::infinity();
    for (int i = 0; i < m; ++i) {
      const double t = earliest[size_t(last) * m + i];
      if (!(t < std::numeric_limits<double>::infinity())) continue;
      if (t < best) {
        best = t;
        out.position = grid.node(last, i);
        out.time_hours = t;
      }
      const double offset = grid.north_offset_deg(last, i);
      if (last == n - 1) {
        const RouteGrid::Arc f = grid.finish_arc(i);
        count(
            grid.node(last, i), offset, t, 1, [&](int) { return land && land->BlockedToFinish(i); },
            [&](int) {
              return Onward{grid.finish(), f.distance_nm, f.frame_bearing_deg, f.frame_bearing_sin,
                            f.frame_bearing_cos};
            });
      } else {
        const uint8_t* row = land ? land->BlockedArcs(last, i) : nullptr;
        const RouteGrid::ArcRow arcs = grid.row(i);
        count(
            grid.node(last, i), offset, t, arcs.len,
            [&](int a) {
              return land && (land->NodeOnLand(last + 1, arcs.lo + a) || (row && row[a]));
            },
            [&](int a) { return row_arc(arcs, grid.node(last + 1, arcs.lo + a), a); });
      }
    }
  }
  const int64_t onward = out.onward_land + out.onward_no_data + out.onward_no_speed;
  const std::string where =
      last < 0 ? absl::StrFormat("at the start %s", Pos(grid.start()))
               : absl::StrFormat("at rank %d of %d, %s at %s", last + 1, n, Pos(out.position),
                                 FormatUtcHours(out.time_hours));
  const std::string counts = absl::StrFormat(
      "%d of the %d arcs onward from there cross land, %d have no weather, %d no boat speed; "
      "on the whole %.4g nm grid %d arcs were refused for land, %d for weather, %d for speed",
      out.onward_land, onward, out.onward_no_data, out.onward_no_speed, grid.dn_nm(),
      solution.stats.infeasible.land, solution.stats.infeasible.no_data,
      solution.stats.infeasible.no_speed);
  if (onward > 0 && out.onward_land == onward) {
    if (last < 0) {
      out.cause = NoRouteCause::kLandAtStart;
      out.message = absl::StrFormat(
          "no route: land lies between the start %s and the open sea: every arc from it to the "
          "first rank (%.3g nm on) crosses land or ends on it (%s). Give a start nearer open "
          "water, or a finer grid (a smaller d_n) so that the first arcs fit between the "
          "land",
          Pos(grid.start()), grid.rank_spacing_nm(), counts);
    } else if (last == n - 1) {
      out.cause = NoRouteCause::kLandAtFinish;
      out.message = absl::StrFormat(
          "no route: land lies between the open sea and the finish %s: every arc into it from "
          "the last rank (reached %s) crosses land (%s). Give a finish nearer open water, or a "
          "finer grid (a smaller d_n)",
          Pos(grid.finish()), where, counts);
    } else {
      out.cause = NoRouteCause::kLandCorridor;
      out.message = absl::StrFormat(
          "no route: the corridor is closed by land %s: every arc onward crosses land or ends "
          "on it (%s). The lattice follows the great circle within %.4g nm of it; a wider "
          "corridor (half width) or a finer grid may find a way round",
          where, counts,
          grid.spec().half_width_nm.value_or((m - 1) * 0.5 * grid.node_spacing_nm()));
    }
  } else if (out.onward_no_data > 0 && weather_ended > 0) {
    out.cause = NoRouteCause::kWeatherEnds;
    out.message = absl::StrFormat(
        "no route: the weather data end at %s, and the route had got only %s (%s). Choose an "
        "earlier departure, weather that lasts longer, or a faster boat (performance scale)",
        FormatUtcHours(coverage.end_hours),
        last < 0 ? "as far as the start"
                 : absl::StrFormat("to rank %d of %d, %s, by %s", last + 1, n, Pos(out.position),
                                   FormatUtcHours(out.time_hours)),
        counts);
  } else if (out.onward_no_data > 0) {
    out.cause = NoRouteCause::kNoWeather;
    out.message = absl::StrFormat(
        "no route: there is no weather %s (outside the dataset's area or a masked value) "
        "(%s). Choose weather that covers the whole route",
        where, counts);
  } else {
    out.cause = NoRouteCause::kNoSpeed;
    out.message = absl::StrFormat(
        "no route: the boat has no speed over ground %s: the polar gives no speed towards "
        "the next rank in the wind (and current) there (%s). Choose another departure time, "
        "another polar, or check the polar's light-wind and upwind rows",
        where, counts);
  }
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
      boxes_(std::max<size_t>(1, grid_cache_capacity)) {}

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
                                                       const BoundingBox& region,
                                                       double* build_ms) {
  const std::string key = absl::StrFormat(
      "%s,%.6f,%.6f,%.6f,%.6f", CoastResolutionLetter(resolution), region.lat_min_deg,
      region.lat_max_deg, region.lon_min_deg, region.lon_max_deg);
  {
    std::lock_guard lock(mu_);
    if (auto m = masks_.Get(key)) return m;
  }
  const auto t0 = Clock::now();
  auto mask = LandMask::Build(resolution, region);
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
  auto ladder = LadderFor(request);
  if (!ladder.ok()) return ladder.status();
  BoundingBox box;
  bool first = true;
  for (double dn : *ladder) {
    auto b_or = GridBox(SpecFor(request, dn));
    if (!b_or.ok()) return b_or.status();
    const BoundingBox b = *b_or;
    if (first) {
      box = b;
      first = false;
    } else {
      box.lat_min_deg = std::min(box.lat_min_deg, b.lat_min_deg);
      box.lat_max_deg = std::max(box.lat_max_deg, b.lat_max_deg);
      box.lon_min_deg = std::min(box.lon_min_deg, b.lon_min_deg);
      box.lon_max_deg = std::max(box.lon_max_deg, b.lon_max_deg);
    }
  }
  return box;
}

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
  auto ladder = LadderFor(request);
  if (!ladder.ok()) return ladder.status();
  RoutePlan plan;
  plan.grids_nm = *ladder;
  for (double dn : *ladder) {
    auto grid = RouteGrid::Plan(SpecFor(request, dn));
    if (!grid.ok()) return grid.status();
    plan.grids.push_back(*grid);
    plan.total_arcs = grid->arcs > std::numeric_limits<int64_t>::max() - plan.total_arcs
                          ? std::numeric_limits<int64_t>::max()
                          : plan.total_arcs + grid->arcs;
  }
  return plan;
}

StatusOr<RouteResult> Router::Solve(const RouteRequest& original, const Polar& polar,
                                    const WeatherSource& weather, const CancelToken* cancel) {
  const auto started = Clock::now();
  RouteRequest request = original;
  RouteResult result;
  auto plan = Plan(request);
  if (!plan.ok()) return plan.status();
  const std::vector<double>* ladder = &plan->grids_nm;

  // The polar's hull (built once per polar): alongside the land raster when the request has a
  // second thread, else first.
  const bool hull = request.solve.arc_model == ArcModel::kHull;
  std::thread hull_thread;
  Clock::time_point phase = Clock::now();
  if (hull && request.solve.threads > 1) {
    try {
      hull_thread = std::thread([&polar] { polar.hull(); });
    } catch (const std::system_error&) {
      polar.hull();  // no thread to be had: built here
    }
  } else if (hull) {
    polar.hull();
    result.timings.hull_ms = MsSince(phase);
  }
  struct JoinHull {
    std::thread* t;
    ~JoinHull() {
      if (t->joinable()) t->join();
    }
  } join_hull{&hull_thread};

  // Land: one raster over the region of every grid (with a margin that also covers grids whose
  // ends moved off the land), then the start and finish moved to the sea if they are on land.
  std::shared_ptr<const LandMask> mask;
  if (request.land) {
    phase = Clock::now();
    auto region = Region(request);
    if (!region.ok()) return region.status();
    result.timings.region_ms = MsSince(phase);
    phase = Clock::now();
    LandReport report;
    report.resolution = *request.land;
    auto m = Mask(*request.land, *region, &report.mask_ms);
    if (!m.ok()) return m.status();
    mask = *m;
    const double water_before = mask->water_build_ms();
    if (Status s = SnapEnds(*mask, request.max_snap_nm, &request, &report); !s.ok()) return s;
    report.water_ms = mask->water_build_ms() - water_before;
    result.land = report;
    result.timings.land_mask_ms = report.mask_ms > 0 ? MsSince(phase) : 0;
  }
  if (hull_thread.joinable()) {
    phase = Clock::now();
    hull_thread.join();
    result.timings.hull_ms = MsSince(phase);
  }

  // Build (or fetch) every grid first so that a budget error comes before any solving; then
  // their land flags. Each grid and each set of flags is built by one thread, several at a time
  // when the request has threads to spare.
  const int n_grids = static_cast<int>(ladder->size());
  const int threads = request.solve.threads;
  std::vector<std::shared_ptr<const RouteGrid>> grids(n_grids);
  std::vector<std::shared_ptr<const GridLand>> lands(n_grids);
  std::vector<double> land_ms(n_grids, 0.0);
  phase = Clock::now();
  std::atomic<bool> built{false};
  Status status = ParallelFor(threads, n_grids, [&](int g) -> Status {
    const GridSpec spec = SpecFor(request, (*ladder)[g]);
    {
      std::lock_guard lock(mu_);
      if (auto cached = grids_.Get(GridKey(spec))) {
        grids[g] = cached;
        return absl::OkStatus();
      }
    }
    auto grid = Grid(spec);
    if (!grid.ok()) return grid.status();
    grids[g] = *grid;
    built = true;
    return absl::OkStatus();
  });
  if (!status.ok()) return status;
  if (built) result.timings.grids_ms = MsSince(phase);
  if (mask) {
    phase = Clock::now();
    status = ParallelFor(threads, n_grids, [&](int g) -> Status {
      auto land = LandFor(GridKey(SpecFor(request, (*ladder)[g])), *grids[g], *mask, &land_ms[g]);
      if (!land.ok()) return land.status();
      lands[g] = *land;
      return absl::OkStatus();
    });
    if (!status.ok()) return status;
    for (double ms : land_ms) result.land->grid_land_ms += ms;
    if (result.land->grid_land_ms > 0) result.timings.grid_land_ms = MsSince(phase);
    result.land->land_nodes = lands[0]->land_node_count();
    result.land->blocked_arcs = lands[0]->blocked_arc_count();
  }
  phase = Clock::now();
  // With threads to spare the ladder's grids are solved side by side, one thread each (the fine
  // grid first, the others taken in turn): each grid's answer is the one its serial solve gives,
  // bit for bit, and this costs no barrier per rank. A single grid uses the threads within it.
  const bool by_grid = threads > 1 && n_grids > 1;
  SolveOptions options = request.solve;
  if (by_grid) options.threads = 1;
  std::vector<SolverScratch> scratch(by_grid ? size_t(n_grids) : 1);
  std::vector<std::optional<RouteSolution>> solutions(n_grids);
  std::atomic<bool> failed{false};
  status = ParallelFor(by_grid ? threads : 1, n_grids, [&](int g) -> Status {
    if (failed) return absl::OkStatus();  // an earlier grid's error is the answer
    SolverScratch& buf = scratch[by_grid ? size_t(g) : 0];
    auto solution = SolveOnGrid(*grids[g], polar, weather, request.departure_hours, options, cancel,
                                &buf, lands[g].get());
    if (!solution.ok()) {
      failed = true;
      return solution.status();
    }
    if (g == 0) {  // read the fine grid's labels before another grid reuses the scratch
      if (!solution->reachable) {
        // Diagnosed on the weather the solve saw (held beyond its end when asked).
        std::optional<HeldWeather> held;
        if (request.solve.hold_weather) held.emplace(weather);
        result.no_route = DiagnoseNoRoute(*grids[0], lands[0].get(), buf.earliest, polar,
                                          held ? static_cast<const WeatherSource&>(*held) : weather,
                                          request, *solution);
      }
      if (request.isochrone_every_hours > 0) {
        result.isochrones = TraceIsochrones(*grids[0], buf.earliest, request.departure_hours,
                                            request.isochrone_every_hours);
      }
    }
    solutions[g] = std::move(*solution);
    return absl::OkStatus();
  });
  if (!status.ok()) return status;
  std::vector<GridRun> runs;
  for (int g = 0; g < n_grids; ++g) {
    const RouteSolution& solution = *solutions[g];
    runs.push_back({(*ladder)[g], solution.reachable, solution.voyage_hours, solution.stats});
  }
  result.route = std::move(*solutions[0]);
  if (request.error_bars) {
    auto bar = EstimateErrorBar(runs, request.estimator);
    if (!bar.ok()) return bar.status();
    result.error_bar = std::move(*bar);
  }
  result.timings.solve_ms = MsSince(phase);
  result.total_ms = MsSince(started);
  return result;
}

}  // namespace wxroute
