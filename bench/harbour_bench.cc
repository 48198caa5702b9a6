// Harbour to harbour (issue 12): for each pair of tests/data/harbours/pairs.csv at d_n 10 and 20
// (GSHHG i, Boeck canoe, a steady 12-kn wind on the beam of the straight line, as
// tests/harbour_pairs_test.cc routes them), the first solve's wall time (a fresh router: land
// raster, grids and legs built too), the median of 5 solves with the geometry cached, and the
// voyage time with its error bar, or why there is no route; the cached solves' CPU time too (the
// machine may be loaded) and each ladder grid's outcome. Then the open-ocean case of
// bench/route_bench.cc (Upolu -> Moorea, d_n 10 with error bars, synthetic seed 1985), whose
// cached solve time must not grow by more than 25 % with the passage code (issue 12): run this
// program on main and on the branch and compare the last lines.
//
// Each pair is also solved at d_n 2.5 without error bars (or at 5 when 2.5 finds no route): the
// finer answer. The coverage lines count how often it lies inside the d_n 10 and d_n 20 bars
// (|V_fine - V_t| <= U), over all pair-grids with a finite bar and over those through a spine
// ("s" after the finer answer's d_n: it goes through a spine too; "in" or "out": inside the
// bar or not).
//
//   harbour_bench [PAIR_ID ...]     (default: every pair)
//   harbour_bench --open-ocean      the open-ocean case only
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <map>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "bench/bench_fixture.h"
#include "core/common/units.h"
#include "core/geodesy/great_circle.h"
#include "core/weather/gridded_weather.h"
#include "tests/harbour_pairs.h"

namespace wxroute::bench {
namespace {

using Pair = testing_coast::HarbourPair;

// The process's CPU time in ms (the machine may be loaded: wall times vary with the load, the
// CPU time of a single-threaded solve much less).
double CpuMs() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

StatusOr<RouteResult> SolveTimed(Router& router, const RouteRequest& r, const Polar& polar,
                                 const WeatherSource& w, double* ms, double* cpu_ms = nullptr) {
  const auto t0 = Clock::now();
  const double c0 = CpuMs();
  auto result = router.Solve(r, polar, w);
  *ms = Ms(t0, Clock::now());
  if (cpu_ms) *cpu_ms = CpuMs() - c0;
  return result;
}

// The ladder's grids as "20+ 25+ 30-": d_n, and + for a route, - for none.
std::string Ladder(const RouteResult& res) {
  std::string out;
  if (!res.error_bar) return out;
  for (const GridRun& g : res.error_bar->grids) {
    absl::StrAppendFormat(&out, "%s%.4g%s", out.empty() ? "" : " ", g.dn_nm,
                          g.reachable ? "+" : "-");
  }
  return out;
}

// The finer answer a pair-grid's bar is checked against: the pair at d_n 2.5 without error bars,
// or at 5 when 2.5 finds no route (d_n 0 and NaN hours when neither routes).
struct Fine {
  double dn_nm = 0;
  double hours = std::nan("");
  size_t spine = 0;
};

Fine FineAnswer(const Pair& p, const Polar& polar, const WeatherSource& wind) {
  for (double dn : {2.5, 5.0}) {
    RouteRequest r;
    r.start = p.from;
    r.finish = p.to;
    r.dn_nm = dn;
    r.error_bars = false;
    r.land = CoastResolution::kIntermediate;
    Router router;
    auto res = router.Solve(r, polar, wind);
    if (res.ok() && res->route.reachable)
      return {dn, res->route.voyage_hours, res->passage.spine.size()};
  }
  return {};
}

// How often the finer answer lies inside the bars of one d_n.
struct Coverage {
  int inside = 0, barred = 0, zero = 0;
  int spine_inside = 0, spine_barred = 0, spine_zero = 0;
};

void Pairs(const std::vector<Pair>& pairs, const Polar& polar) {
  std::printf("%-26s %5s %10s %10s %10s %18s %8s %18s  %s\n", "pair", "d_n", "first ms",
              "cached ms", "cached cpu", "V_t +- U, h", "nm", "fine (d_n) h",
              "legs / why no route; ladder");
  int routed = 0, barred = 0, total = 0;
  double cpu_sum = 0;
  std::map<double, Coverage> coverage;
  for (const Pair& p : pairs) {
    const UniformWeather wind(12, Wrap360(InitialBearingDeg(p.from, p.to) + 90), std::nullopt, 0,
                              0);
    const Fine fine = FineAnswer(p, polar, wind);
    for (double dn : {10.0, 20.0}) {
      ++total;
      RouteRequest r;
      r.start = p.from;
      r.finish = p.to;
      r.dn_nm = dn;
      r.land = CoastResolution::kIntermediate;
      Router router;
      double first_ms = 0;
      auto first = SolveTimed(router, r, polar, wind, &first_ms);
      if (!first.ok()) {
        std::printf("%-26s %5.0f  error: %s\n", p.id.c_str(), dn,
                    std::string(first.status().message()).c_str());
        continue;
      }
      std::vector<double> times, cpu;
      for (int i = 0; i < 5; ++i) {
        double ms = 0, cpu_ms = 0;
        auto again = SolveTimed(router, r, polar, wind, &ms, &cpu_ms);
        if (!again.ok()) break;
        times.push_back(ms);
        cpu.push_back(cpu_ms);
      }
      if (!cpu.empty()) cpu_sum += Median(cpu);
      const RouteResult& res = *first;
      char vt[64] = "no route";
      const double u = res.error_bar ? res.error_bar->half_width_hours : std::nan("");
      const char* covers = "";  // whether the bar covers the finer answer
      if (res.route.reachable) {
        ++routed;
        barred += std::isfinite(u);
        std::snprintf(vt, sizeof vt, "%.2f +- %.3g", res.route.voyage_hours, u);
        if (std::isfinite(u) && std::isfinite(fine.hours)) {
          Coverage& c = coverage[dn];
          const bool spine = !res.passage.spine.empty();
          const bool inside = std::abs(fine.hours - res.route.voyage_hours) <= u;
          c.barred += 1;
          c.inside += inside;
          covers = inside ? " in" : " out";
          const bool tiny = u < 1e-4 * res.route.voyage_hours;
          c.zero += tiny;
          c.spine_barred += spine;
          c.spine_inside += spine && inside;
          c.spine_zero += spine && tiny;
        }
      }
      char fine_text[48] = "none";
      if (std::isfinite(fine.hours)) {
        std::snprintf(fine_text, sizeof fine_text, "%.2f (%.3g%s)%s", fine.hours, fine.dn_nm,
                      fine.spine > 0 ? " s" : "", covers);
      }
      std::string note;
      if (!res.route.reachable && res.no_route) {
        note = std::string(NoRouteCauseName(res.no_route->cause));
      } else if (res.route.reachable) {
        const Passage& pa = res.passage;
        note = absl::StrFormat("legs out %.1f nm / %.2f h, in %.1f nm / %.2f h, spine %d",
                               pa.departure_leg ? pa.departure_leg->distance_nm : 0.0,
                               pa.departure_leg ? pa.departure_leg->hours : 0.0,
                               pa.arrival_leg ? pa.arrival_leg->distance_nm : 0.0,
                               pa.arrival_leg ? pa.arrival_leg->hours : 0.0,
                               static_cast<int>(pa.spine.size()));
      }
      std::printf("%-26s %5.0f %10.1f %10.1f %10.1f %18s %8.1f %18s  %s; %s\n", p.id.c_str(), dn,
                  first_ms, times.empty() ? std::nan("") : Median(times),
                  cpu.empty() ? std::nan("") : Median(cpu), vt, res.route.distance_nm, fine_text,
                  note.c_str(), Ladder(res).c_str());
    }
  }
  std::printf(
      "routed %d of %d pair-grids, %d with a finite error bar; cached solves' CPU time (sum of "
      "the medians) %.0f ms\n",
      routed, total, barred, cpu_sum);
  for (const auto& [dn, c] : coverage) {
    std::printf(
        "coverage at d_n %.0f: the finer answer lies inside the bar in %d of %d pair-grids (%d "
        "bars under 0.01 %% of V_t); through a spine %d of %d (%d under 0.01 %%)\n",
        dn, c.inside, c.barred, c.zero, c.spine_inside, c.spine_barred, c.spine_zero);
  }
  std::printf("\n");
}

void OpenOcean(const Polar& polar) {
  Router router;
  auto weather = SyntheticFor(router, 10, false);
  RouteRequest r;
  r.start = kUpolu;
  r.finish = kMoorea;
  r.departure_hours = kDeparture1985;
  r.dn_nm = 10;
  Router fresh;
  double first_ms = 0;
  auto first = SolveTimed(fresh, r, polar, *weather, &first_ms);
  if (!first.ok()) {
    std::fprintf(stderr, "open ocean: %s\n", std::string(first.status().message()).c_str());
    std::exit(1);
  }
  std::vector<double> times, cpu;
  RouteResult last;
  for (int i = 0; i < 21; ++i) {
    double ms = 0, cpu_ms = 0;
    auto again = SolveTimed(router, r, polar, *weather, &ms, &cpu_ms);
    if (!again.ok()) std::exit(1);
    times.push_back(ms);
    cpu.push_back(cpu_ms);
    last = *again;
  }
  std::printf(
      "open ocean: Upolu -> Moorea, d_n 10 with error bars, synthetic seed 1985, GSHHG i\n"
      "  first solve, geometry built too : %8.2f ms\n"
      "  solve, geometry cached (median of 21): %8.2f ms (min %.2f ms), CPU %.2f ms\n"
      "  V_t %.17g h +- %.17g h\n",
      first_ms, Median(times), *std::min_element(times.begin(), times.end()), Median(cpu),
      last.route.voyage_hours, last.error_bar ? last.error_bar->half_width_hours : std::nan(""));
}

}  // namespace
}  // namespace wxroute::bench

int main(int argc, char** argv) {
  using namespace wxroute;
  using namespace wxroute::bench;
  if (!FindGshhgFile(CoastResolution::kIntermediate).ok()) {
    std::fprintf(stderr, "GSHHG i is not installed (gmt-gshhg-low, scripts/setup.sh)\n");
    return 1;
  }
  const std::string file = testing_coast::HarbourPairsFile(WXROUTE_TEST_DATA_DIR);
  std::vector<Pair> pairs = testing_coast::LoadHarbourPairs(file);
  for (const Pair& p : pairs) {
    if (p.region.empty()) {
      std::fprintf(stderr, "%s: malformed line for '%s'\n", file.c_str(), p.id.c_str());
      return 1;
    }
  }
  if (pairs.empty()) {
    std::fprintf(stderr, "%s: no pairs\n", file.c_str());
    return 1;
  }
  const Polar polar = LoadBoeck();
  if (argc == 2 && std::string(argv[1]) == "--open-ocean") {
    OpenOcean(polar);
    return 0;
  }
  if (argc > 1) {
    std::vector<Pair> chosen;
    for (int i = 1; i < argc; ++i) {
      auto it =
          std::find_if(pairs.begin(), pairs.end(), [&](const Pair& p) { return p.id == argv[i]; });
      if (it == pairs.end()) {
        std::fprintf(stderr, "no pair '%s' in tests/data/harbours/pairs.csv\n", argv[i]);
        return 2;
      }
      chosen.push_back(*it);
    }
    pairs = chosen;
  }
  std::printf(
      "wxroute harbour_bench: %zu harbour pairs, GSHHG i, Boeck canoe, 12 kn on the beam\n\n",
      pairs.size());
  Pairs(pairs, polar);
  OpenOcean(polar);
  return 0;
}
