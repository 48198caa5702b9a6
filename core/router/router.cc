#include "core/router/router.h"

#include <chrono>
#include <cmath>

#include "absl/strings/str_format.h"

namespace wxroute {
namespace {

std::string GridKey(const GridSpec& s) {
  return absl::StrFormat("%.17g,%.17g,%.17g,%.17g,%.17g,%s,%d", s.start.lat_deg, s.start.lon_deg,
                         s.finish.lat_deg, s.finish.lon_deg, s.dn_nm,
                         s.half_width_nm ? absl::StrFormat("%.17g", *s.half_width_nm) : "-",
                         s.max_arcs);
}

GridSpec SpecFor(const RouteRequest& r, double dn_nm) {
  GridSpec s;
  s.start = r.start;
  s.finish = r.finish;
  s.dn_nm = dn_nm;
  s.half_width_nm = r.half_width_nm;
  s.max_arcs = r.max_arcs;
  return s;
}

}  // namespace

Router::Router(size_t grid_cache_capacity) : capacity_(std::max<size_t>(1, grid_cache_capacity)) {}

size_t Router::cached_grids() const {
  std::lock_guard lock(mu_);
  return lru_.size();
}

StatusOr<std::shared_ptr<const RouteGrid>> Router::Grid(const GridSpec& spec) {
  const std::string key = GridKey(spec);
  {
    std::lock_guard lock(mu_);
    if (auto it = index_.find(key); it != index_.end()) {
      lru_.splice(lru_.begin(), lru_, it->second);
      return it->second->second;
    }
  }
  // Built outside the lock; two threads may build the same grid once each, which is harmless.
  auto grid = RouteGrid::Build(spec);
  if (!grid.ok()) return grid.status();
  std::lock_guard lock(mu_);
  if (auto it = index_.find(key); it != index_.end()) return it->second->second;
  lru_.emplace_front(key, *grid);
  index_[key] = lru_.begin();
  while (lru_.size() > capacity_) {
    index_.erase(lru_.back().first);
    lru_.pop_back();
  }
  return *grid;
}

StatusOr<std::vector<double>> Router::LadderFor(const RouteRequest& request) {
  if (!std::isfinite(request.dn_nm) || request.dn_nm <= 0) {
    return InvalidArgument("grid spacing d_n = %g nm is not allowed; it must be a number > 0 nm",
                           request.dn_nm);
  }
  std::vector<double> ladder = {request.dn_nm};
  if (!request.error_bars) return ladder;
  if (request.ladder_ratios.size() != 2) {
    return InvalidArgument(
        "the error-bar ladder needs exactly 2 coarser grids (ratios such as "
        "1.5,2), got %d",
        request.ladder_ratios.size());
  }
  double previous = 1.0;
  for (double r : request.ladder_ratios) {
    if (!std::isfinite(r) || r <= previous * 1.0001) {
      return InvalidArgument(
          "ladder ratio %g is not allowed; the ratios must be strictly "
          "increasing numbers above 1 (default 1.5, 2)",
          r);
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
    auto grid = Grid(SpecFor(request, dn));
    if (!grid.ok()) return grid.status();
    const BoundingBox b = (*grid)->bounding_box();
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

StatusOr<RouteResult> Router::Solve(const RouteRequest& request, const Polar& polar,
                                    const WeatherSource& weather, const CancelToken* cancel) {
  const auto started = std::chrono::steady_clock::now();
  auto ladder = LadderFor(request);
  if (!ladder.ok()) return ladder.status();
  // Build (or fetch) every grid first so that a budget error comes before any solving.
  std::vector<std::shared_ptr<const RouteGrid>> grids;
  for (double dn : *ladder) {
    auto grid = Grid(SpecFor(request, dn));
    if (!grid.ok()) return grid.status();
    grids.push_back(*grid);
  }
  RouteResult result;
  SolverScratch scratch;
  std::vector<GridRun> runs;
  for (size_t g = 0; g < grids.size(); ++g) {
    auto solution = SolveOnGrid(*grids[g], polar, weather, request.departure_hours, request.solve,
                                cancel, &scratch);
    if (!solution.ok()) return solution.status();
    runs.push_back({(*ladder)[g], solution->reachable, solution->voyage_hours, solution->stats});
    if (g == 0) result.route = std::move(*solution);
  }
  if (request.error_bars) {
    ErrorBar bar;
    bar.grids = runs;
    auto gci = AnalyzeGci({runs[0].dn_nm, runs[1].dn_nm, runs[2].dn_nm},
                          {runs[0].voyage_hours, runs[1].voyage_hours, runs[2].voyage_hours});
    if (!gci.ok()) return gci.status();
    bar.gci = *gci;
    bar.half_width_hours = gci->HalfWidth();
    result.error_bar = std::move(bar);
  }
  result.total_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - started).count();
  return result;
}

}  // namespace wxroute
