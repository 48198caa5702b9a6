// End-to-end figures for bench/RESULTS.md: Upolu -> Moorea on the synthetic field with the
// Boeck canoe. Prints a table; run by `make bench` (bench/run_benchmarks.sh).
//
//   route_bench                 all figures, both lattices
//   route_bench --lattice L     the figures of one lattice (paper or converging)
//   route_bench --quick [trapezoid|start] [currents]  d_n 10, wind and waves (and currents),
//                               converging lattice: the solve with error bars and the single
//                               grid, median and minimum of 41 (the minimum is steadier on a
//                               shared machine), this thread's CPU time too
//   route_bench --peak-memory DN L  (internal) one solve at d_n = DN on lattice L, prints peak
//                                   RSS in MB
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <string>
#include <vector>

#include "bench/bench_fixture.h"

namespace wxroute::bench {
namespace {

Lattice g_lattice = Lattice::kConverging;
ArcWeather g_arc_weather = ArcWeather::kTrapezoid;

RouteRequest Request(double dn, bool error_bars, int threads = 1) {
  RouteRequest r;
  r.lattice = g_lattice;
  r.solve.arc_weather = g_arc_weather;
  if (g_lattice == Lattice::kPaper) {  // the paper's method: its arcs and start-node weather
    r.solve.arc_model = ArcModel::kPaper;
    r.solve.arc_weather = ArcWeather::kStartNode;
  }
  r.start = kUpolu;
  r.finish = kMoorea;
  r.departure_hours = kDeparture1985;
  r.dn_nm = dn;
  r.error_bars = error_bars;
  r.solve.threads = threads;
  return r;
}

// Median wall time of `repeats` solves, geometry already built.
double TimeSolve(Router& router, const RouteRequest& r, const Polar& polar, const WeatherSource& w,
                 int repeats, RouteResult* last = nullptr) {
  std::vector<double> times;
  for (int i = 0; i < repeats; ++i) {
    const auto t0 = Clock::now();
    auto result = router.Solve(r, polar, w);
    const auto t1 = Clock::now();
    if (!result.ok()) {
      std::fprintf(stderr, "solve failed: %s\n", std::string(result.status().message()).c_str());
      std::exit(1);
    }
    times.push_back(Ms(t0, t1));
    if (last) *last = *result;
  }
  return Median(times);
}

// Where the first solve's time went (Router's SolveTimings).
void PrintFirstSolve(const RouteResult& r, double wall_ms) {
  const SolveTimings& t = r.timings;
  const double geometry = t.region_ms + t.land_mask_ms + t.grids_ms + t.grid_land_ms + t.hull_ms;
  std::printf(
      "    geometry %.2f ms: grid boxes %.2f, land raster %.2f, grid tables %.2f, land flags "
      "%.2f, hull %.2f; solve %.2f; other %.2f\n",
      geometry, t.region_ms, t.land_mask_ms, t.grids_ms, t.grid_land_ms, t.hull_ms, t.solve_ms,
      wall_ms - geometry - t.solve_ms);
}

double PeakRssMb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss / 1024.0;
}

int PeakMemory(double dn) {
  Router router;
  const Polar polar = LoadBoeck();
  auto weather = SyntheticFor(router, dn, true);
  const double before = PeakRssMb();
  auto r = router.Solve(Request(dn, false), polar, *weather);
  if (!r.ok()) return 1;
  std::printf("%.1f %.1f\n", PeakRssMb(), before);
  return 0;
}

int Quick(bool currents) {
  const Polar polar = LoadBoeck();
  Router router;
  auto weather = SyntheticFor(router, 10, currents);
  auto cpu_ms = [] {
    timespec ts{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return 1e3 * double(ts.tv_sec) + 1e-6 * double(ts.tv_nsec);
  };
  for (bool bars : {true, false}) {
    std::vector<double> times, cpu;
    RouteResult last;
    for (int i = 0; i < 41; ++i) {
      const double c0 = cpu_ms();
      times.push_back(TimeSolve(router, Request(10, bars), polar, *weather, 1, &last));
      cpu.push_back(cpu_ms() - c0);
    }
    const char* what = bars ? "with error bars" : "single grid";
    const char* fields = currents ? "wind, waves and currents" : "wind and waves";
    std::printf("%s, d_n 10, %s, %s: this thread's CPU time median %.2f ms, min %.2f ms\n",
                ArcWeatherName(g_arc_weather), fields, what, Median(cpu),
                *std::min_element(cpu.begin(), cpu.end()));
    // V_t to 17 digits, so that any change to the arithmetic shows.
    std::printf("%s, d_n 10, %s, %s: median %.2f ms, min %.2f ms, V_t %.17g h\n",
                ArcWeatherName(g_arc_weather), fields, what, Median(times),
                *std::min_element(times.begin(), times.end()), last.route.voyage_hours);
  }
  return 0;
}

int All(const char* self, Lattice lattice) {
  g_lattice = lattice;
  const Polar polar = LoadBoeck();
  std::printf(
      "wxroute route_bench: Upolu -> Moorea, Boeck canoe, synthetic seed 1985, "
      "departure 1985-01-01T00Z, %s lattice\n\n",
      LatticeName(lattice));
  for (bool currents : {false, true}) {
    Router router;
    auto weather = SyntheticFor(router, 10, currents);
    std::printf("== %s\n", currents ? "wind, waves and currents" : "wind and waves");
    // First solve with geometry: a fresh router builds the three grids.
    Router fresh;
    const auto t0 = Clock::now();
    auto first = fresh.Solve(Request(10, true), polar, *weather);
    const auto t1 = Clock::now();
    if (!first.ok()) return 1;
    RouteResult result;
    const double warm = TimeSolve(router, Request(10, true), polar, *weather, 21, &result);
    int64_t arcs = 0;
    for (const GridRun& g : result.error_bar->grids) arcs += g.stats.arcs_evaluated;
    std::printf("d_n 10 nm with error bars (10/12.5/15/17.5/20 nm): %.2f M arcs\n", arcs / 1e6);
    std::printf("  first solve, geometry built too : %8.2f ms\n", Ms(t0, t1));
    std::printf("  solve, geometry cached (median) : %8.2f ms   (%.2f ns per arc end to end)\n",
                warm, warm * 1e6 / double(arcs));
    PrintFirstSolve(*first, Ms(t0, t1));
    // The same with two threads (the geometry built two pieces at a time), a fresh router and
    // a fresh polar again.
    {
      const Polar polar2 = LoadBoeck();
      Router fresh2;
      const auto t2 = Clock::now();
      auto first2 = fresh2.Solve(Request(10, true, 2), polar2, *weather);
      const auto t3 = Clock::now();
      if (!first2.ok()) return 1;
      std::printf("  first solve, 2 threads           : %8.2f ms\n", Ms(t2, t3));
      PrintFirstSolve(*first2, Ms(t2, t3));
      RouteResult result2;
      const double warm2 = TimeSolve(router, Request(10, true, 2), polar, *weather, 21, &result2);
      std::printf("  solve, geometry cached, 2 threads (median): %8.2f ms, V_t %s\n", warm2,
                  result2.route.voyage_hours == result.route.voyage_hours
                      ? "bit for bit the 1-thread answer"
                      : "DIFFERS from the 1-thread answer");
    }
    std::printf("  V_t %.2f h +- %.2f h (%s), GCI %.3f %%\n", result.route.voyage_hours,
                result.error_bar->half_width_hours,
                std::string(ConvergenceCaseName(result.error_bar->gci.convergence)).c_str(),
                100 * result.error_bar->gci.gci_fine);

    std::printf(
        "  single-grid solve times:\n     d_n   ranks x nodes        arcs     ms    "
        "ns/arc   V_t (h)\n");
    std::vector<double> xs, ys;
    for (double dn : {40.0, 20.0, 15.0, 10.0, 5.0}) {
      RouteResult r;
      const int repeats = dn >= 10 ? 11 : 3;
      const double ms = TimeSolve(router, Request(dn, false), polar, *weather, repeats, &r);
      std::printf("  %6.1f   %5d x %-5d %11lld %7.2f %8.2f %9.2f\n", dn, r.route.stats.ranks,
                  r.route.stats.nodes_per_rank,
                  static_cast<long long>(r.route.stats.arcs_evaluated), ms,
                  ms * 1e6 / double(r.route.stats.arcs_evaluated), r.route.voyage_hours);
      xs.push_back(std::log(1.0 / dn));
      ys.push_back(std::log(ms));
    }
    // Least-squares slope of log(time) against log(1/d_n).
    const double n = double(xs.size());
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    for (size_t i = 0; i < xs.size(); ++i) {
      sx += xs[i];
      sy += ys[i];
      sxx += xs[i] * xs[i];
      sxy += xs[i] * ys[i];
    }
    std::printf("  fitted exponent of time against 1/d_n: %.2f (arcs grow as 1/d_n^3)\n",
                (n * sxy - sx * sy) / (n * sxx - sx * sx));

    std::printf("  threads within one solve (geometry cached, median):\n");
    for (double dn : {10.0, 5.0}) {
      const int repeats = dn >= 10 ? 11 : 3;
      const double one = TimeSolve(router, Request(dn, false, 1), polar, *weather, repeats);
      const double two = TimeSolve(router, Request(dn, false, 2), polar, *weather, repeats);
      std::printf("    d_n %4.1f nm: 1 thread %8.2f ms, 2 threads %8.2f ms, speed-up %.2fx\n", dn,
                  one, two, one / two);
    }
    std::printf("\n");
  }
  // Peak memory in a child process, so nothing else this run allocated counts.
  const std::string cmd = std::string(self) + " --peak-memory 5 " + LatticeName(lattice);
  if (FILE* p = popen(cmd.c_str(), "r")) {
    double peak = 0, before = 0;
    if (std::fscanf(p, "%lf %lf", &peak, &before) == 2) {
      std::printf(
          "peak memory, d_n 5 nm solve with currents: %.1f MB resident "
          "(%.1f MB before the solve: polar, weather, binary)\n\n",
          peak, before);
    }
    pclose(p);
  }
  return 0;
}

}  // namespace
}  // namespace wxroute::bench

int main(int argc, char** argv) {
  using wxroute::Lattice;
  auto parse = [](const char* name, Lattice* out) {
    if (std::strcmp(name, "paper") == 0) {
      *out = Lattice::kPaper;
    } else if (std::strcmp(name, "converging") == 0) {
      *out = Lattice::kConverging;
    } else {
      std::fprintf(stderr, "unknown lattice '%s'; use paper or converging\n", name);
      return false;
    }
    return true;
  };
  if (argc >= 2 && std::strcmp(argv[1], "--quick") == 0) {
    bool currents = false;
    for (int a = 2; a < argc; ++a) {
      if (std::strcmp(argv[a], "start") == 0) {
        wxroute::bench::g_arc_weather = wxroute::ArcWeather::kStartNode;
      } else if (std::strcmp(argv[a], "currents") == 0) {
        currents = true;
      } else if (std::strcmp(argv[a], "trapezoid") != 0) {
        std::fprintf(stderr, "usage: route_bench --quick [trapezoid|start] [currents]\n");
        return 2;
      }
    }
    return wxroute::bench::Quick(currents);
  }
  if (argc == 4 && std::strcmp(argv[1], "--peak-memory") == 0) {
    if (!parse(argv[3], &wxroute::bench::g_lattice)) return 2;
    return wxroute::bench::PeakMemory(std::atof(argv[2]));
  }
  char self[4096] = {};
  const ssize_t len = readlink("/proc/self/exe", self, sizeof(self) - 1);
  const char* me = len > 0 ? self : argv[0];
  if (argc == 3 && std::strcmp(argv[1], "--lattice") == 0) {
    Lattice l;
    if (!parse(argv[2], &l)) return 2;
    return wxroute::bench::All(me, l);
  }
  if (argc != 1) {
    std::fprintf(stderr, "usage: route_bench [--lattice paper|converging]\n");
    return 2;
  }
  for (Lattice l : {Lattice::kConverging, Lattice::kPaper}) {
    if (int rc = wxroute::bench::All(me, l); rc != 0) return rc;
  }
  return 0;
}
