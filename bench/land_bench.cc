// Land avoidance figures: GSHHG loading, LandMask build, ArcIsClear and GridLand::Build on the
// Upolu -> Moorea case (the grid's own bounding box, which the half-width of ~640 nm at
// d_n = 10 pads around the track). Plain main(); prints a table. Needs gmt-gshhg-low.
//
//   land_bench [repeats]      (default 7; timings are medians)
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include "core/geodesy/great_circle.h"
#include "core/grid/route_grid.h"
#include "core/land/coastline.h"
#include "core/land/grid_land.h"
#include "core/land/land_mask.h"

namespace wxroute {
namespace {

using Clock = std::chrono::steady_clock;

const LatLon kUpolu{-13.917, -171.750};
const LatLon kMoorea{-17.530, -149.830};

double Ms(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

template <typename T>
T Check(StatusOr<T> v, const char* what) {
  if (!v.ok()) {
    std::fprintf(stderr, "%s: %s\n", what, std::string(v.status().message()).c_str());
    std::exit(1);
  }
  return *std::move(v);
}

std::shared_ptr<const RouteGrid> Grid(double dn) {
  GridSpec s;
  s.start = kUpolu;
  s.finish = kMoorea;
  s.dn_nm = dn;
  s.lattice = Lattice::kPaper;  // the figures in bench/RESULTS.md are the paper lattice's
  return Check(RouteGrid::Build(s), "grid");
}

int Main(int argc, char** argv) {
  const int repeats = argc > 1 ? std::max(1, std::atoi(argv[1])) : 7;
  const auto grid10 = Grid(10);
  const BoundingBox box = grid10->bounding_box();
  std::printf("Upolu -> Moorea, region = the d_n 10 grid's box: lat %.2f..%.2f, lon %.2f..%.2f\n",
              box.lat_min_deg, box.lat_max_deg, box.lon_min_deg, box.lon_max_deg);
  std::printf("\n%-4s %10s %10s %12s %14s %10s %10s\n", "res", "load ms", "mask ms", "total ms",
              "cells", "cell nm", "coast");
  std::shared_ptr<const LandMask> mask_i;
  for (CoastResolution r :
       {CoastResolution::kCrude, CoastResolution::kLow, CoastResolution::kIntermediate}) {
    std::vector<double> load, build, total;
    std::shared_ptr<const LandMask> mask;
    for (int k = 0; k < repeats; ++k) {
      // Wall time of the public path (load the padded region's bins, then raster and distance
      // field); the mask reports the second part itself.
      const auto t1 = Clock::now();
      mask = Check(LandMask::Build(r, box), "mask");
      const auto t2 = Clock::now();
      build.push_back(mask->build_ms());
      total.push_back(Ms(t1, t2));
      load.push_back(Ms(t1, t2) - mask->build_ms());
    }
    std::printf("%-4s %10.1f %10.1f %12.1f %7d x %-5d %10.2f %10lld\n", CoastResolutionLetter(r),
                Median(load), Median(build), Median(total), mask->rows(), mask->cols(),
                mask->cell_nm(), static_cast<long long>(mask->coast_cells()));
    if (r == CoastResolution::kIntermediate) mask_i = mask;
  }
  const LandMask& m = *mask_i;
  {
    // The water graph (LandMask::WaterComponent, SnapToConnectedSea), built on first use: a
    // fresh mask per repeat.
    for (CoastResolution r : {CoastResolution::kIntermediate, CoastResolution::kHigh}) {
      if (!FindGshhgFile(r).ok()) continue;
      std::vector<double> first, water, mask_ms;
      std::shared_ptr<const LandMask> fresh;
      for (int k = 0; k < std::max(3, repeats / 2); ++k) {
        fresh = Check(LandMask::Build(r, box), "mask");
        mask_ms.push_back(fresh->build_ms());
        (void)fresh->InOpenSeaCell({-16.0, -160.0});  // open sea: the first stage only
        first.push_back(fresh->water_build_ms());
        (void)fresh->WaterComponent(kMoorea);  // on land: both stages
        water.push_back(fresh->water_build_ms());
      }
      std::printf(
          "water graph (%s): first stage (sea cells) %.1f ms, both stages %.1f ms (mask %.1f "
          "ms), %d x %d sub-cells per coast cell\n",
          CoastResolutionLetter(r), Median(first), Median(water), Median(mask_ms),
          fresh->water_subcells(), fresh->water_subcells());
    }
  }

  // ArcIsClear: (1) short arcs (<= 10 nm) at random points of the region; (2) every arc of the
  // d_n = 10 grid, as GridLand would otherwise have to do one by one.
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> lat(box.lat_min_deg, box.lat_max_deg),
      lon(box.lon_min_deg, box.lon_max_deg), brg(0, 360), len(1, 10);
  struct Arc {
    LatLon a, b;
    double nm;
  };
  std::vector<Arc> shorts;
  for (int k = 0; k < 1'000'000; ++k) {
    const LatLon a{lat(rng), lon(rng)};
    const double d = len(rng);
    shorts.push_back({a, DestinationPoint(a, brg(rng), d), d + 1e-9});
  }
  auto time_arcs = [&](const std::vector<Arc>& arcs, int64_t* clear) {
    std::vector<double> ns;
    for (int k = 0; k < std::max(3, repeats / 2); ++k) {
      int64_t c = 0;
      const auto t0 = Clock::now();
      for (const Arc& a : arcs) c += m.ArcIsClear(a.a, a.b, a.nm);
      const auto t1 = Clock::now();
      ns.push_back(Ms(t0, t1) * 1e6 / static_cast<double>(arcs.size()));
      *clear = c;
    }
    return Median(ns);
  };
  int64_t clear = 0;
  const double ns_short = time_arcs(shorts, &clear);
  std::printf("\nArcIsClear, 1 M random arcs of 1-10 nm: %.1f ns per arc (%.2f %% clear)\n",
              ns_short, 100.0 * clear / static_cast<double>(shorts.size()));
  std::vector<Arc> fast;
  for (const Arc& a : shorts) {
    if (m.ClearanceNm(a.a) >= a.nm) fast.push_back(a);
  }
  const double ns_fast = time_arcs(fast, &clear);
  std::printf(
      "  of which the %.2f %% decided by the clearance alone: %.1f ns per arc (random "
      "order: a cache miss each)\n",
      100.0 * fast.size() / static_cast<double>(shorts.size()), ns_fast);
  std::sort(fast.begin(), fast.end(), [](const Arc& x, const Arc& y) {
    return std::make_pair(std::floor(x.a.lat_deg * 4), x.a.lon_deg) <
           std::make_pair(std::floor(y.a.lat_deg * 4), y.a.lon_deg);
  });
  std::printf("  the same arcs in raster order: %.1f ns per arc\n", time_arcs(fast, &clear));
  std::vector<Arc> slow;
  for (const Arc& a : shorts) {
    if (m.ClearanceNm(a.a) < a.nm) slow.push_back(a);
  }
  const double ns_slow = time_arcs(slow, &clear);
  std::printf("  and the other %.2f %% (near land: sphere tracing, exact tests): %.0f ns per arc\n",
              100.0 * slow.size() / static_cast<double>(shorts.size()), ns_slow);
  std::vector<Arc> grid_arcs;
  {
    const RouteGrid& g = *grid10;
    const int n = g.ranks(), mm = g.nodes_per_rank();
    for (int k = 0; k + 1 < n; ++k) {
      for (int i = 0; i < mm; ++i) {
        const double* d = g.arc_distance_nm(i);
        for (int j = 0; j < mm; ++j)
          grid_arcs.push_back({g.node(k, i), g.node(k + 1, j), d[j] + 1e-9});
      }
    }
  }
  const double ns_grid = time_arcs(grid_arcs, &clear);
  std::printf(
      "ArcIsClear, all %zu rank-to-rank arcs of the d_n 10 grid (median %.0f nm): %.1f ns "
      "per arc (%.2f %% clear)\n",
      grid_arcs.size(),
      [&] {
        std::vector<double> l;
        for (size_t k = 0; k < grid_arcs.size(); k += 97) l.push_back(grid_arcs[k].nm);
        return Median(l);
      }(),
      ns_grid, 100.0 * clear / static_cast<double>(grid_arcs.size()));

  std::printf("\n%-6s %14s %12s %12s %14s %12s %10s\n", "d_n", "ranks x nodes", "arcs",
              "GridLand ms", "blocked arcs", "tested", "MB");
  for (double dn : {40.0, 20.0, 15.0, 10.0, 5.0}) {
    const auto g = Grid(dn);
    std::vector<double> ms;
    std::shared_ptr<const GridLand> land;
    for (int k = 0; k < repeats; ++k) {
      land = Check(GridLand::Build(*g, m), "grid land");
      ms.push_back(land->build_ms());
    }
    std::printf("%-6.0f %6d x %-6d %12lld %12.2f %14lld %12lld %10.2f\n", dn, g->ranks(),
                g->nodes_per_rank(), static_cast<long long>(g->arc_count()), Median(ms),
                static_cast<long long>(land->blocked_arc_count()),
                static_cast<long long>(land->arcs_tested()), land->MemoryBytes() / 1e6);
  }
  return 0;
}

}  // namespace
}  // namespace wxroute

int main(int argc, char** argv) { return wxroute::Main(argc, argv); }
