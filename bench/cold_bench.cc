// The first solve of a process (geometry not cached), the cold case: Upolu -> Moorea,
// Boeck canoe, synthetic seed 1985, d_n 10 with error bars (five grids), land at GSHHG i.
// One solve per process, so run it as a fresh process each time (old and new binaries
// alternating on a shared machine; bench/RESULTS.md, "the first solve").
//
//   cold_bench [THREADS [paper] [currents]]  (the paper's lattice and method; with currents)
//                          prints wall and CPU time (every thread of the process) of the first
//                          solve, its breakdown (RouteResult::timings), page faults, and every
//                          grid's V_t to 17 digits (to check answers bit for bit between builds)
//   cold_bench --coast-hash  a hash of the GSHHG coastlines c, l, i and h as loaded over three
//                          regions (vertices, edges, bins), to check a reader change byte for byte
#include <sys/resource.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "bench/bench_fixture.h"

namespace wxroute::bench {
namespace {

double CpuMs() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return (u.ru_utime.tv_sec + u.ru_stime.tv_sec) * 1e3 +
         (u.ru_utime.tv_usec + u.ru_stime.tv_usec) / 1e3;
}
long MinorFaults() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_minflt;
}

// FNV-1a over raw bytes.
struct Hash {
  uint64_t h = 1469598103934665603ull;
  void Add(const void* p, size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    for (size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 1099511628211ull;
  }
  template <typename T>
  void Add(const T& v) {
    Add(&v, sizeof(v));
  }
};

int CoastHash() {
  const BoundingBox regions[] = {{-25, -5, -180, -140}, {30, 60, -20, 40}, {-60, -30, 160, 200}};
  for (CoastResolution r : {CoastResolution::kCrude, CoastResolution::kLow,
                            CoastResolution::kIntermediate, CoastResolution::kHigh}) {
    for (const BoundingBox& box : regions) {
      auto c = Coastline::Load(r, box);
      if (!c.ok()) {
        std::printf("%s: %s\n", CoastResolutionLetter(r),
                    std::string(c.status().message()).c_str());
        continue;
      }
      Hash h;
      for (const CoastVertex& v : (*c)->vertices()) {
        h.Add(v.lon_deg), h.Add(v.lat_deg), h.Add(v.v);
      }
      for (const CoastEdge& e : (*c)->edges()) h.Add(e.a), h.Add(e.b), h.Add(e.level);
      for (const Coastline::Bin& b : (*c)->bins()) {
        h.Add(b.lon_w), h.Add(b.lat_s), h.Add(b.index), h.Add(b.corner), h.Add(b.edge_begin),
            h.Add(b.edge_end);
        for (const auto& w : b.west) h.Add(w.first), h.Add(w.second);
        for (uint32_t x : b.band_start) h.Add(x);
        for (uint32_t x : b.band_edges) h.Add(x);
      }
      std::printf("%s lat %g..%g lon %g..%g: %zu vertices, %zu edges, %zu bins, hash %016llx\n",
                  CoastResolutionLetter(r), box.lat_min_deg, box.lat_max_deg, box.lon_min_deg,
                  box.lon_max_deg, (*c)->vertices().size(), (*c)->edges().size(),
                  (*c)->bins().size(), static_cast<unsigned long long>(h.h));
    }
  }
  return 0;
}

int Run(int threads, bool paper, bool currents) {
  const Polar polar = LoadBoeck();
  std::shared_ptr<const GriddedWeather> weather;
  {
    Router scratch;
    weather = SyntheticFor(scratch, 10, currents);
  }
  RouteRequest r;
  r.start = kUpolu;
  r.finish = kMoorea;
  r.departure_hours = kDeparture1985;
  r.dn_nm = 10;
  r.error_bars = true;
  r.solve.threads = threads;
  if (paper) {  // the paper's lattice, arcs, start-node weather and three-grid GCI
    r.lattice = Lattice::kPaper;
    r.solve.arc_model = ArcModel::kPaper;
    r.solve.arc_weather = ArcWeather::kStartNode;
    r.estimator = ErrorEstimator::kCelikGci;
  }
  Router router;
  const long faults0 = MinorFaults();
  const double cpu0 = CpuMs();
  const auto t0 = Clock::now();
  auto result = router.Solve(r, polar, *weather);
  const auto t1 = Clock::now();
  const double cpu1 = CpuMs();
  const long faults1 = MinorFaults();
  if (!result.ok()) {
    std::fprintf(stderr, "solve failed: %s\n", std::string(result.status().message()).c_str());
    return 1;
  }
  const SolveTimings& t = result->timings;
  const double geometry = t.region_ms + t.land_mask_ms + t.grids_ms + t.grid_land_ms + t.hull_ms;
  std::printf(
      "threads %d: first solve wall %.2f ms, cpu %.2f ms, %ld minor faults; geometry %.2f ms "
      "(boxes %.2f, land raster %.2f, grid tables %.2f, land flags %.2f, hull %.2f), solve "
      "%.2f\n",
      threads, Ms(t0, t1), cpu1 - cpu0, faults1 - faults0, geometry, t.region_ms, t.land_mask_ms,
      t.grids_ms, t.grid_land_ms, t.hull_ms, t.solve_ms);
  std::printf("  V_t %.17g h, land nodes %lld, blocked arcs %lld, grids",
              result->route.voyage_hours, static_cast<long long>(result->land->land_nodes),
              static_cast<long long>(result->land->blocked_arcs));
  for (const GridRun& g : result->error_bar->grids) std::printf(" %.17g", g.voyage_hours);
  std::printf(", U %.17g h\n", result->error_bar->half_width_hours);
  // For reference: the same router's next solve (geometry cached), CPU and wall.
  const double cpu2 = CpuMs();
  const auto t2 = Clock::now();
  auto again = router.Solve(r, polar, *weather);
  const auto t3 = Clock::now();
  const double cpu3 = CpuMs();
  if (!again.ok() || again->route.voyage_hours != result->route.voyage_hours) return 1;
  std::printf("  next solve (geometry cached): wall %.2f ms, cpu %.2f ms\n", Ms(t2, t3),
              cpu3 - cpu2);
  return 0;
}

}  // namespace
}  // namespace wxroute::bench

int main(int argc, char** argv) {
  if (argc == 2 && std::strcmp(argv[1], "--coast-hash") == 0) return wxroute::bench::CoastHash();
  const int threads = argc >= 2 ? std::atoi(argv[1]) : 1;
  if (threads < 1 || threads > 64) {
    std::fprintf(stderr, "threads %s is not allowed; use 1 to 64\n", argv[1]);
    return 2;
  }
  bool paper = false, currents = false;
  for (int i = 2; i < argc; ++i) {
    if (std::strcmp(argv[i], "paper") == 0) {
      paper = true;
    } else if (std::strcmp(argv[i], "currents") == 0) {
      currents = true;
    } else {
      std::fprintf(stderr, "unknown option %s; use paper and/or currents\n", argv[i]);
      return 2;
    }
  }
  return wxroute::bench::Run(threads, paper, currents);
}
